"""Two people at once in the real browser on a stack of two robots (``specrepair web --local
--cells 2``): each tab gets a robot of its own at once, watches only its own run (the live view
subscribes the session's own cell) and finishes its task. (One robot, the second in line:
``test_web_browser``.)"""

from __future__ import annotations

import os

import pytest

from tests.test_web_browser import CHROMIUM, HAVE_CHROMIUM, PHONE, REQUIRED, shot

pytestmark = pytest.mark.skipif(not HAVE_CHROMIUM and not REQUIRED,
                                reason="chromium is not installed (CI installs it)")


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """``specrepair web --local --cells 2``, the dialog silent."""
    from services.web.serve import free_port, serving
    from services.web.settings import WebSettings

    home = tmp_path_factory.mktemp("home")
    settings = WebSettings(port=free_port(), local=True, cells=2, environ=dict(
        os.environ, SPECREPAIR_HOME=str(home), SPECREPAIR_DIALOG_SPEECH="0"))
    with serving(settings) as url:
        yield url


@pytest.fixture(scope="module")
def browser():
    assert HAVE_CHROMIUM, f"{CHROMIUM} is required here (SPECREPAIR_REQUIRE_BROWSER)"
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield chromium
        chromium.close()


def test_two_tabs_on_two_robots_each_watch_their_own_run_and_finish_their_task(served,
                                                                              browser):
    from playwright.sync_api import expect

    people = [browser.new_context(viewport=PHONE) for _ in range(2)]
    pages = [person.new_page() for person in people]
    for page, instruction in zip(pages, ["put the red cube in the left bin",
                                         "put the blue cube in the right bin"]):
        page.goto(served + "?scene=sorting-02")
        page.get_by_label("run it on the robot").check()
        words = page.get_by_label("Your words")
        words.fill(instruction)
        words.press("Enter")
    for page in pages:  # both asked at once: nobody waits in line
        expect(page.get_by_role("button", name="Yes")).to_be_visible(timeout=60_000)
    for page in pages:
        page.get_by_role("button", name="Yes").click()
    for page in pages:
        expect(page.locator("#live")).to_be_visible(timeout=60_000)
    shot(pages[1], "two-robots", focus="#log")
    for page in pages:
        expect(page.locator("#log li.done")).to_contain_text("Done", timeout=240_000)
    for page in pages:
        log = " ".join(page.locator("#log li").all_text_contents())
        assert "in line" not in log, log
        seen = page.evaluate("window.specrepairLive")
        # its own run's frames only: one run's numbering, never another's in between
        assert seen["frames"] >= 5 and seen["backwards"] == 0, seen
    for person in people:
        person.close()
