"""A session the dialog cannot store says so (issue 29, finding 9): with the session store's
disk full, ``specrepair session`` ends with "not saved: ..." on stderr and status 1, where it
said nothing and exited 0. The store is a real SQLite file held at its size (SQLite's own
"database or disk is full"), under the real dialog service on a real router."""

from __future__ import annotations

import json

from services.cli import main
from services.dialog.service import build
from services.dialog.store import SessionStore
from services.dialog.tests.test_clarify import PICK, blue_cubes, case, picked
from services.dialog.tests.test_service import fake_services
from tests.conftest import dialog_on_fake_stack


def test_a_session_that_cannot_be_stored_says_not_saved_and_exits_1(tmp_path, capsys):
    _, fake, _ = case([blue_cubes(2, 5)], picked((2, 5)))
    store = SessionStore(tmp_path / "sessions.sqlite")
    # an earlier session fills the sessions table's page; then the disk is full. SQLite's own
    # page limit is set on the store's connection (a private name, on purpose: a full disk cannot
    # be made here without mounting a file system, and max_page_count is per connection)
    store.write("earlier", "started", {"instruction": "put " * 990, "scene": "sorting-01"})
    pages = store._db.execute("PRAGMA page_count").fetchone()[0]
    store._db.execute(f"PRAGMA max_page_count = {pages}")
    dialog = build(speech=False, store=store)
    with dialog_on_fake_stack(dialog, fake_services(fake)) as endpoint:
        status = main(["session", "--scene", "sorting-03", "--instruction", PICK,
                       "--no-execute", "--answer", "the one on your left", "--answer", "yes", "--json",
                       "--connect", endpoint])
    out, err = capsys.readouterr()
    document = json.loads(out)
    assert status == 1, err
    assert "specrepair session: not saved: the session store" in err, err
    assert "full" in document["not_saved"], document["not_saved"]
    assert document["verdict"] == "realizable"  # the session itself went as it would
    assert store.session("earlier")["instruction"].startswith("put put")  # kept intact
