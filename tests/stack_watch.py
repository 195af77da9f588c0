"""``python -m tests.stack_watch PID``: stop the stack of ``$SPECREPAIR_HOME`` once process PID
(a test's) is gone without stopping it itself, as when the test run was killed: nothing of a
test's stack outlives its test run. ``tests.stacks.detached_stack`` starts one per stack and
ends it when it stops the stack itself."""

from __future__ import annotations

import os
import subprocess
import sys
import time


def main(pid: int) -> int:
    while True:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            break
        except PermissionError:  # (another user's: it still runs)
            pass
        time.sleep(1.0)
    return subprocess.run([sys.executable, "-m", "services.cli", "down"], capture_output=True,
                          timeout=300).returncode


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1])))
