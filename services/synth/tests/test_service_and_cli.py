"""The service's pure answer function and ``specrepair synth``, without a bus."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from common.messages import SynthRequest
from common.runner import ServiceError
from common.slugs_files import read_spec
from common.spec import Conjunct
from services.cli import main
from services.synth.service import answer

SPECS = Path(__file__).parent / "specs"


def test_answer_mines_and_names_the_core():
    spec = read_spec(SPECS / "sort_pickup_blue.structuredslugs")
    reply = answer(SynthRequest(spec=spec, want_counterstrategy=True))
    assert reply.verdict == "unrealizable"
    assert reply.candidates[0].formula == "observed_cube_blue"
    assert reply.counterstrategy is not None and reply.core


def test_answer_gives_a_controller_once_assumed():
    spec = read_spec(SPECS / "sort_pickup_blue.structuredslugs")
    spec = spec.with_conjuncts([Conjunct(section="env_liveness", formula="observed_cube_blue")])
    reply = answer(SynthRequest(spec=spec))
    assert reply.verdict == "realizable" and reply.controller.states


def test_answer_turns_bad_input_into_typed_errors():
    spec = read_spec(SPECS / "sort_pickup_blue.structuredslugs")
    bad = spec.with_conjuncts([Conjunct(section="sys_trans", formula="nonsense'")])
    with pytest.raises(ServiceError) as error:
        answer(SynthRequest(spec=bad))
    assert error.value.code == "bad_request" and "nonsense" in error.value.message
    with pytest.raises(ServiceError) as error:
        answer(SynthRequest(spec=spec, init_state={"pickup_right": True}))
    assert error.value.code == "bad_request"


def test_cli_json_and_repair(capsys, tmp_path):
    strategy = tmp_path / "controller.json"
    status = main(["synth", str(SPECS / "stack_take_red.structuredslugs"), "--json", "--repair",
                   "--strategy", str(strategy)])
    assert status == 0
    document = json.loads(capsys.readouterr().out)
    assert document["verdict"] == "unrealizable"
    assert document["repaired_verdict"] == "realizable"
    assert document["assumptions"] == [{"formula": "observed_cube_red & !understack_cube_red",
                                        "literals": {"observed_cube_red": True,
                                                     "understack_cube_red": False}}]
    assert isinstance(document["seconds"], float)
    assert json.loads(strategy.read_text())["states"]


def test_cli_bad_file_exits_2_with_one_line(capsys, tmp_path):
    bad = tmp_path / "bad.structuredslugs"
    bad.write_text("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n(b &\n")
    assert main(["synth", str(bad), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and "line 6" in captured.err


def test_cli_gives_the_verdict_first_and_the_core_when_asked(capsys):
    spec = str(SPECS / "sort_pickup_blue.structuredslugs")
    assert main(["synth", spec, "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert plain["verdict"] == "unrealizable" and "core" not in plain
    assert main(["synth", spec, "--json", "--core"]) == 0
    with_core = json.loads(capsys.readouterr().out)
    assert with_core["verdict"] == "unrealizable" and with_core["core"]
    assert with_core["core_minimal"] is True
    assert all(c["source"] for c in with_core["core"])


@pytest.mark.parametrize("flags", [[], ["--core"], ["--repair"]])
def test_cli_one_job_or_two_give_the_same_answer(capsys, flags):
    documents = []
    for spec in ("sort_pickup_blue.structuredslugs", "stack_take_red.structuredslugs"):
        for jobs in ("1", "2"):
            assert main(["synth", str(SPECS / spec), "--json", "--jobs", jobs, *flags]) == 0
            document = json.loads(capsys.readouterr().out)
            del document["seconds"]
            documents.append(document)
    assert documents[0] == documents[1] and documents[2] == documents[3]


@pytest.mark.parametrize("jobs", ["0", "3", "-1"])
def test_cli_jobs_other_than_one_or_two_are_refused_in_one_line(capsys, jobs):
    assert main(["synth", str(SPECS / "sort_pickup_blue.structuredslugs"), "--jobs", jobs]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == f"specrepair synth: --jobs must be 1 or 2, not {jobs}\n"
