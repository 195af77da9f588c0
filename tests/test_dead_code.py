"""No dead code: vulture finds nothing that nothing uses under services/ and common/ (at 80 %
confidence: unused imports, variables, arguments, unreachable code)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_vulture_finds_no_dead_code():
    run = subprocess.run([sys.executable, "-m", "vulture", "services", "common",
                          "--min-confidence", "80"], cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0 and run.stdout == "", (
        "remove what nothing uses (or, when it is used in a way vulture cannot see, name it in "
        "a whitelist passed to vulture here, with the reason):\n" + run.stdout + run.stderr)


def test_vulture_would_find_dead_code(tmp_path):
    (tmp_path / "dead.py").write_text("import os\n\n\ndef f():\n    return 1\n    print('never')\n")
    run = subprocess.run([sys.executable, "-m", "vulture", str(tmp_path), "--min-confidence",
                          "80"], capture_output=True, text=True, timeout=60)
    assert run.returncode != 0 and "unused import 'os'" in run.stdout
    assert "unreachable code" in run.stdout
