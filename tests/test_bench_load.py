"""``specrepair bench load``'s small case, in the test command: 4 scripted people, each a client
of their own, on a local stack of 2 real cells (planning only): every one completes, none is
given another's result, scene or world, only the stack's cells are used, and every one who
waited was told their place. What it measures (times, throughput) is the bench's; here: what
happened."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_four_people_on_two_cells_all_complete_and_none_crosses(tmp_path):
    run = subprocess.run(
        [sys.executable, "-m", "services.cli", "bench", "load", "--users", "4", "--cells", "2",
         "--no-execute", "--json"], cwd=ROOT, text=True, capture_output=True, timeout=600,
        env={**os.environ, "SPECREPAIR_HOME": str(tmp_path)})
    assert run.returncode == 0, run.stderr[-2000:]
    load = json.loads(run.stdout)["load"]
    assert (load["completed"], load["crossed"], load["failures"]) == (4, 0, []), load
    # which cells: as the people overlap (they arrive 0.75 s apart; a planning-only session
    # takes 0.3-1.5 s with the load): two at once on two cells is the dialog's test's
    # (services/dialog/tests/test_cells.py) and test_flood's with a real stack
    assert load["cells_used"] and set(load["cells_used"]) <= {"c1", "c2"}, load
    assert load["told_their_place"] == load["waited"]


def test_bench_load_refuses_cells_it_cannot_start():
    run = subprocess.run([sys.executable, "-m", "services.cli", "bench", "load", "--cells", "9"],
                         cwd=ROOT, text=True, capture_output=True, timeout=60)
    assert run.returncode == 2 and "--cells 1 to 8" in run.stderr, run.stderr
