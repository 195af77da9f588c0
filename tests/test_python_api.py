"""docs/python-api.md as written: its examples run against a local stack and print what the
page says they print."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

PAGE = Path(__file__).resolve().parents[1] / "docs" / "python-api.md"


def blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", PAGE.read_text(), re.S)


@pytest.fixture
def quiet_home(tmp_path, monkeypatch):
    """The local stacks the examples start: a home of their own, the dialog silent."""
    monkeypatch.setenv("SPECREPAIR_HOME", str(tmp_path))
    monkeypatch.setenv("SPECREPAIR_DIALOG_SPEECH", "0")
    monkeypatch.delenv("SPECREPAIR_ZENOH_CONNECT", raising=False)


def run(code: str) -> str:
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(code, str(PAGE), "exec"), {"__name__": "example"})
    return printed.getvalue()


def test_the_first_example_prints_what_the_page_shows(quiet_home):
    example, shown = blocks("python")[0], blocks("text")[0]
    assert run(example) == shown


def test_the_asyncio_example_gets_its_answer_without_blocking_the_loop(quiet_home):
    assert run(blocks("python")[1]) == "realizable\n"
