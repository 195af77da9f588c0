"""A dialog or router that goes away in the middle of a session: the command says so at once
and exits 1, instead of waiting out its ``--timeout``. (The dialog's own watch of the other
services is tested in services/dialog/tests/test_service.py.)"""

from __future__ import annotations

import re
import threading

import zenoh

from common import keys
from common.config import router_config
from common.runner import Service, ServiceError
from services.cli import main
from services.dialog.service import build
from services.dialog.tests.test_loop import sorting_case
from services.dialog.tests.test_service import fake_services
from common.stack import free_endpoint
from tests.conftest import RunningService


def _stuck_planner() -> tuple[Service, threading.Event, threading.Event]:
    planning, release = threading.Event(), threading.Event()

    def stuck(request):
        planning.set()
        release.wait(30)
        # Answered as a service's refusal, not a crash: a crash's traceback, logged on
        # Zenoh's thread after the test, was most likely being formatted (Python 3.11 parses
        # the source line for its carets) while the next test file parsed source in the same
        # process, and 3.11's ast is not thread-safe: "AST constructor recursion depth
        # mismatch" in tests/test_perception_robot_boundary.py on CI.
        raise ServiceError("timeout", "too late")
    synth = Service("synth")
    synth.queryable(keys.SYNTHESIZE)(stuck)
    return synth, planning, release


def _run_session(endpoint: str, capsys, while_planning) -> tuple[int, str]:
    """``specrepair session`` against ``endpoint``; ``while_planning()`` is called once the
    planner holds the request (which it never answers)."""
    _, fake = sorting_case()
    synth, planning, release = _stuck_planner()
    dialog = build(speech=False, store=None)
    services = fake_services(fake)
    argv = ["session", "--scene", "sorting-01", "--instruction",
            "Pick up the blue block with your right hand", "--answer", "yes",
            "--timeout", "120", "--connect", endpoint]
    try:
        with RunningService(services["grounder"], endpoint), \
                RunningService(services["perception"], endpoint), \
                RunningService(services["robot"], endpoint), RunningService(synth, endpoint):
            dialog_run = RunningService(dialog, endpoint)
            dialog_run.__enter__()

            def cut() -> None:
                if planning.wait(60):
                    while_planning(dialog)
            cutter = threading.Thread(target=cut, daemon=True)
            cutter.start()
            try:
                status = main(argv)  # --timeout is 120 s: it must not come to that
            finally:
                dialog.stop()
                dialog_run.thread.join(timeout=10)
    finally:
        release.set()
    return status, capsys.readouterr().err


def test_a_dialog_that_dies_mid_session_is_said_and_the_session_exits_1(capsys):
    endpoint = free_endpoint()
    with zenoh.open(router_config([endpoint])):
        status, err = _run_session(endpoint, capsys, lambda dialog: dialog.stop())
    assert status == 1
    assert err.strip().splitlines()[-1] == "specrepair session: I lost the dialog: it stopped responding"


def test_a_router_that_dies_mid_session_is_said_and_the_session_exits_1(capsys):
    endpoint = free_endpoint()
    router = zenoh.open(router_config([endpoint]))
    status, err = _run_session(endpoint, capsys, lambda dialog: router.close())
    assert status == 1
    # A router that closes first drops every token it carried: the dialog may hear the planner
    # go and say so through the last of the link before the command sees the link go itself.
    # Both are the truth, and neither waits out the timeout.
    assert re.fullmatch(r"specrepair session: (I lost the router: the bus stopped responding"
                        r"|the session failed: I lost the \w+: it stopped responding\.)",
                        err.strip().splitlines()[-1]), err
