"""The session store: written as things happen, readable after a crash of the writer."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

from services.dialog.actions import Record
from services.dialog.store import SessionStore
from services.dialog.tests.test_loop import sorting_case


def test_a_whole_session_is_stored_and_listed(tmp_path):
    store = SessionStore(tmp_path / "sessions.sqlite")
    session, stack = sorting_case()
    out = stack.run(session, session.on_utterance("Pick up the blue block with your right hand",
                                                  scene="sorting-01"))
    out += stack.run(session, session.on_utterance("yes"))
    for action in out:
        if isinstance(action, Record):
            store.write(session.id, action.kind, action.data)
    (listed,) = store.sessions()
    assert listed["id"] == "s1" and listed["scene"] == "sorting-01"
    assert listed["state"] == "done" and listed["verdict"] == "realizable"
    assert listed["task_complete"] and listed["answers"] == 1
    stored = store.session("s1")
    assert stored["transcript"] == [{"speaker": l.speaker, "text": l.text}
                                    for l in session.result.transcript]
    assert [a["answer"] for a in stored["assumptions"]] == ["pending", "yes"]
    assert [s["reason"] for s in stored["specs"]][-1].startswith("assumption accepted")
    assert len(stored["controllers"]) == 1
    assert stored["result"]["task_complete"] is True
    assert store.session("nope") is None


def test_what_was_written_survives_a_crash_of_the_writer(tmp_path):
    path = tmp_path / "sessions.sqlite"
    writer = textwrap.dedent(f"""
        import os
        from services.dialog.store import SessionStore
        store = SessionStore({str(path)!r})
        store.write("crash-1", "started", {{"instruction": "take the red cube", "scene": None}})
        store.write("crash-1", "line", {{"speaker": "user", "text": "take the red cube"}})
        store.write("crash-1", "spec", {{"reason": "grounded", "text": "[INPUT]"}})
        store.write("crash-1", "assumption", {{"formula": "observed_cube_red",
            "literals": {{"observed_cube_red": True}}, "question": "Will it?", "answer": "pending"}})
        os._exit(9)  # no close, no checkpoint: as if the process were killed
    """)
    done = subprocess.run([sys.executable, "-c", writer], cwd=os.getcwd(), timeout=60)
    assert done.returncode == 9
    stored = SessionStore(path).session("crash-1")
    assert stored["instruction"] == "take the red cube"
    assert stored["transcript"] == [{"speaker": "user", "text": "take the red cube"}]
    assert stored["specs"] == [{"reason": "grounded", "text": "[INPUT]"}]
    assert stored["assumptions"][0]["literals"] == {"observed_cube_red": True}
