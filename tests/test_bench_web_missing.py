"""`bench web` without Playwright (or without Debian's chromium) ends in one line, status 2,
not a traceback (found with a venv made before Playwright joined the dev extra)."""

from __future__ import annotations

import sys

from services.cli import main


def test_bench_web_without_playwright_says_so_in_one_line(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "playwright", None)   # (importing it fails)
    monkeypatch.setitem(sys.modules, "playwright.sync_api", None)
    status = main(["bench", "web"])
    err = capsys.readouterr().err.strip()
    # (after the bench's heading) one line that says why, no traceback
    assert status == 2 and "Traceback" not in err, err
    assert "needs Playwright" in err.splitlines()[-1] and "scripts/setup" in err


def test_bench_web_without_chromium_says_so_in_one_line(capsys, monkeypatch):
    from services.cli import bench_web
    monkeypatch.setattr(bench_web, "CHROMIUM", "/nonexistent/chromium")
    status = main(["bench", "web"])
    err = capsys.readouterr().err.strip()
    assert status == 2 and "Traceback" not in err and "chromium" in err.splitlines()[-1], err
