"""``specrepair perceive`` and ``specrepair bench perceive`` (both render with the robot's camera)."""

from __future__ import annotations

import json

from common.scenes import decode_scene, load_scene
from common.propositions import sensor_valuation
from services.cli import main


def test_perceive_json_is_the_scene_format_plus_sensors(capsys):
    assert main(["perceive", "--scene", "sorting-05", "--json"]) == 0
    out = capsys.readouterr().out
    document = json.loads(out)
    world = decode_scene(out)                 # the scene format (sensors is an extra key)
    truth = load_scene("sorting-05")
    assert [o.id for o in world.objects] == [o.id for o in truth.objects]
    assert document["sensors"] == sensor_valuation(truth)
    assert document["sensors"]["right_bin_clear"] is False


def test_perceive_summary_and_bad_scene(capsys):
    assert main(["perceive", "--scene", "stacking-03", "--prior", "none"]) == 0
    out = capsys.readouterr().out
    assert "blue cube on cube_red_1" in out and "understack_cube_red" in out
    assert main(["perceive", "--scene", "no-such-scene", "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and "no-such-scene" in captured.err
    assert len(captured.err.strip().splitlines()) == 1


def test_bench_reports_ratios():
    from services.cli.bench_perceive import run_bench

    result = run_bench(rounds=1, out=lambda line: None)
    assert result["frames"] == 6 and result["median_ms"] > 0
    assert result["ratio_to_goal"] == round(result["median_ms"] / result["goal_ms"], 3)
    assert result["reference_median_ms"] > 0
