"""A stand-in synth worker as a process of its own (``python -m tests.stand_in_synth --worker
ID --connect ENDPOINT --marks DIR``), answering as the dialog tests' fake planner of
``sorting_case``. The first query any of them receives is held for good, and the worker says
so by making ``DIR/held`` with its id in it (the test then kills it); every query it answers
adds a line with its id to ``DIR/answered``."""

from __future__ import annotations

import argparse
import os
import sys
import threading
from pathlib import Path

from common import keys
from common.runner import Service


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--marks", required=True)
    ours, rest = parser.parse_known_args(argv)
    marks = Path(ours.marks)
    from services.dialog.tests.test_loop import sorting_case
    _, fake = sorting_case()
    synth = Service("synth")

    @synth.queryable(keys.SYNTHESIZE)
    def on_synthesize(request):
        try:  # the first of all workers to get a query holds it
            fd = os.open(marks / "held", os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:
            with open(marks / "answered", "a") as answered:
                answered.write(f"{synth.instance}\n")
            return fake.synth(request)
        os.write(fd, synth.instance.encode())
        os.close(fd)
        threading.Event().wait()  # until killed

    return synth.run(rest)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
