"""The two ways the BDD variables are reordered, and the race of one process per way.

Which ordering answers first must not change any answer: each is checked against the same
verdicts, and the race against children that answer, fail, die or hang.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from common.slugs_files import parse_structuredslugs
from common.spec import SpecError
from services.synth import cudd
from services.synth.bdd_game import encode
from services.synth.core import synthesize
from services.synth.deadline import Deadline
from services.synth.errors import SolveTimeout
from services.synth.tests.checks import check_controller, check_counterstrategy
from services.synth.tests.test_hand_worked import CASES
from services.synth.worker import WorkerDied, run_in_child

SPECS = Path(__file__).parent / "specs"
# a counter whose building needs many reorderings
WIDE = "[INPUT]\n" + "".join(f"a{k}\n" for k in range(8)) + "[OUTPUT]\n" + \
    "".join(f"b{k}\n" for k in range(8)) + "[SYS_TRANS]\n" + \
    "".join(f"b{k}' <-> (a{k} ^ a{(k + 3) % 8}')\n" for k in range(8)) + \
    "[SYS_LIVENESS]\n" + "".join(f"b{k}\n" for k in range(8))


@pytest.fixture(params=cudd.ORDERINGS)
def ordering(request):
    before = cudd.ordering()
    cudd.use_ordering(request.param)
    yield request.param
    cudd.use_ordering(before)


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_ordering_gives_the_same_verdicts(ordering, name):
    text, verdict = CASES[name]
    spec = parse_structuredslugs(text, name="hand")
    outcome = synthesize(spec, want_strategy=True, want_counterstrategy=True)
    assert outcome.verdict == verdict
    if verdict == "realizable":
        check_controller(spec, outcome.controller)
    elif verdict == "unrealizable":
        check_counterstrategy(spec, outcome.counterstrategy)


def test_paired_sifting_moves_each_bit_with_its_next_copy(ordering):
    game = encode(parse_structuredslugs(WIDE, name="wide"))
    cudd.cudd.reorder(game.bdd)  # one more reordering, after those while building
    assert game.bdd.statistics()["n_reorderings"] >= 1
    expected = 4 if ordering == cudd.PAIRED else 14  # CUDD's plain sifting; dd's group sifting
    assert cudd.reordering_method(game.bdd) == expected
    if ordering == cudd.PAIRED:
        levels = {name: game.bdd.level_of_var(name) for name in game.bdd.vars}
        assert all(abs(levels[b] - levels[b + "'"]) == 1 for b in game.inputs + game.outputs)
    assert len(game.sys_trans) > 1 and game.sys_liveness


def test_two_jobs_race_every_ordering():
    from services.cli.synth_cmd import ORDERINGS_BY_JOBS  # (it names them without CUDD)
    assert ORDERINGS_BY_JOBS[2] == cudd.ORDERINGS and ORDERINGS_BY_JOBS[1] == ()


def test_an_unknown_ordering_is_refused():
    with pytest.raises(ValueError, match="no variable ordering 'fastest'"):
        cudd.use_ordering("fastest")


def test_where_dd_differs_paired_sifting_falls_back_to_group_sifting(monkeypatch, ordering):
    monkeypatch.setattr(cudd.dd, "__version__", "0.7.0")  # a layout not checked
    game = encode(parse_structuredslugs(WIDE, name="wide"))
    assert cudd.reordering_method(game.bdd) is None  # not read either
    assert synthesize(parse_structuredslugs(WIDE, name="wide")).verdict == "unrealizable"
    monkeypatch.undo()
    assert cudd.reordering_method(game.bdd) == 14  # dd's group sifting stayed


# --- the race ---------------------------------------------------------------------------------

def _answer_by_ordering(slow: str, seconds: float) -> str:
    if cudd.ordering() == slow:
        time.sleep(seconds)
    return cudd.ordering()


def _die_unless(ordering: str) -> str:
    if cudd.ordering() != ordering:
        os._exit(5)
    time.sleep(0.3)  # the other one has died by now
    return ordering


def _fail_in_every_ordering() -> None:
    raise SpecError(f"bad in {cudd.ordering()}", 3, "phrase")


def _record_pid_and_hang(folder: str) -> None:
    Path(folder, str(os.getpid())).write_text("")
    while True:
        time.sleep(1)


def test_the_first_ordering_to_answer_is_taken():
    for slow, fast in ((cudd.GROUP, cudd.PAIRED), (cudd.PAIRED, cudd.GROUP)):
        assert run_in_child(_answer_by_ordering, slow, 30, limit_s=60,
                            orderings=cudd.ORDERINGS) == fast


def test_an_error_is_an_answer_too():
    with pytest.raises(SpecError, match="bad in"):
        run_in_child(_fail_in_every_ordering, limit_s=30, orderings=cudd.ORDERINGS)


def test_a_child_that_dies_leaves_the_answer_to_the_other():
    for survivor in cudd.ORDERINGS:
        assert run_in_child(_die_unless, survivor, limit_s=30,
                            orderings=cudd.ORDERINGS) == survivor
    with pytest.raises(WorkerDied, match="status 5"):
        run_in_child(_die_unless, "neither", limit_s=30, orderings=cudd.ORDERINGS)


def test_at_the_deadline_every_child_is_killed(tmp_path):
    with pytest.raises(SolveTimeout, match="killed"):
        run_in_child(_record_pid_and_hang, str(tmp_path), limit_s=0.3, grace_s=0.1,
                     orderings=cudd.ORDERINGS)
    pids = [int(p.name) for p in tmp_path.iterdir()]
    assert len(pids) == 2
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)  # gone, and reaped


def _record_pid_and_answer(folder: str) -> str:
    Path(folder, str(os.getpid())).write_text("")
    end = time.monotonic() + 30
    while len(list(Path(folder).iterdir())) < 2 and time.monotonic() < end:
        time.sleep(0.01)  # both children are running
    return _answer_by_ordering(cudd.PAIRED, 30)


def test_once_the_answer_is_in_every_child_is_gone(tmp_path):
    assert run_in_child(_record_pid_and_answer, str(tmp_path), limit_s=60,
                        orderings=cudd.ORDERINGS) == cudd.GROUP
    pids = [int(p.name) for p in tmp_path.iterdir()]
    assert len(pids) == 2
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)  # the slow one killed, both reaped (a zombie would still be here)


def test_the_deadline_of_a_solve_in_either_ordering(ordering):
    slow = (SPECS / "slow_counter.structuredslugs")
    if not slow.exists():
        pytest.skip("no slow spec")
    from common.slugs_files import read_spec
    with pytest.raises(SolveTimeout):
        synthesize(read_spec(slow), deadline=Deadline(0.2))
