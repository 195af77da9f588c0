"""``specrepair bench bus`` runs both paths end to end and reports what it measured (not how fast)."""

from __future__ import annotations

from services.cli.bench_bus import GOAL_RATIO, run_bench


def test_the_bus_benchmark_times_both_paths_and_reports_the_ratio():
    lines: list[str] = []
    result = run_bench(rounds=2, per_round=10, warmup_s=0.1, out=lines.append)
    assert result["samples"] == 20 and result["payload_bytes"] > 500
    assert result["raw_median_ms"] > 0 and result["runner_median_ms"] > 0
    assert abs(result["ratio"] - result["runner_median_ms"] / result["raw_median_ms"]) < 0.01
    low, high = result["round_ratios"]
    assert 0 < low <= high and result["goal_ratio"] == GOAL_RATIO
    assert [line for line in lines if line.startswith("  round")][-1].startswith("  round 2/2")
    assert lines[-1].startswith("bus: raw get")
