"""The web page in a real browser: Debian's chromium driven by Playwright for Python (never
``playwright install``), the server on a free loopback port over a stack of its own. A person
picks sorting-02, types an instruction, taps Yes and reads the robot's "Done"; what they type
that looks like HTML is shown as text and runs nothing."""

from __future__ import annotations

import os
import socket
import threading
import time
from pathlib import Path

import pytest

from common.scenes import builtin_scene_names
from services.web.app import create_app
from services.web.settings import WebSettings

CHROMIUM = "/usr/lib/chromium/chromium"
HAVE_CHROMIUM = Path(CHROMIUM).exists()
REQUIRED = bool(os.environ.get("SPECREPAIR_REQUIRE_BROWSER"))
SCREENSHOT = os.environ.get("SPECREPAIR_WEB_SCREENSHOT")  # where to keep the page's picture
PHONE = {"width": 390, "height": 844}
INJECTION = '"><img src=x onerror="window.pwned=1"><script>window.pwned=2</script>'

pytestmark = pytest.mark.skipif(not HAVE_CHROMIUM and not REQUIRED,
                                reason="chromium is not installed (CI installs it)")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """``specrepair web --local`` as the command runs it (uvicorn over the app), in a thread."""
    import uvicorn

    home = tmp_path_factory.mktemp("home")
    settings = WebSettings(port=free_port(), local=True,
                           environ=dict(os.environ, SPECREPAIR_HOME=str(home),
                                        SPECREPAIR_DIALOG_SPEECH="0"))
    server = uvicorn.Server(uvicorn.Config(create_app(settings), host=settings.host,
                                           port=settings.port, log_level="warning",
                                           ws="websockets-sansio"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 120
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "the server did not start"
        time.sleep(0.1)
    yield settings.url
    server.should_exit = True
    thread.join(timeout=60)


@pytest.fixture(scope="module")
def browser():
    assert HAVE_CHROMIUM, f"{CHROMIUM} is required here (SPECREPAIR_REQUIRE_BROWSER)"
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield chromium
        chromium.close()


def test_a_person_picks_a_table_types_taps_yes_and_reads_done(served, browser):
    from playwright.sync_api import expect

    page = browser.new_page(viewport=PHONE)
    problems: list[str] = []
    page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(str(e)))
    page.goto(served)
    page.get_by_role("radio", name="sorting-02").check()  # by keyboard: focus, Space
    words = page.get_by_label("Your words")
    words.fill("put the red cube in the left bin")
    words.press("Enter")
    log = page.locator("#log")
    expect(log.locator("li.user")).to_have_text(["put the red cube in the left bin"])
    yes = page.get_by_role("button", name="Yes")
    expect(yes).to_be_visible(timeout=30_000)
    expect(log.locator("li.robot").first).to_contain_text("?")
    yes.click()
    expect(log.locator("li.done")).to_contain_text("Done.", timeout=30_000)
    assert page.locator("#choices button").count() == 0, "the answer buttons are gone"
    # Every picture of the catalogue arrives when scrolled to (they load lazily), and the page
    # fits a phone's width.
    pictures = page.locator(".scene img")
    assert pictures.count() == len(builtin_scene_names())
    deadline = time.monotonic() + 60  # (wait_for_function evaluates a string: the CSP refuses)
    for i in range(pictures.count()):
        pictures.nth(i).scroll_into_view_if_needed()
        while not pictures.nth(i).evaluate("i => i.complete && i.naturalWidth > 0"):
            assert time.monotonic() < deadline, f"picture {i} did not arrive"
            time.sleep(0.1)
    assert page.evaluate("document.documentElement.scrollWidth") <= PHONE["width"]
    if SCREENSHOT:  # at a laptop's size, the catalogue beside the conversation
        page.set_viewport_size({"width": 1100, "height": 640})
        page.locator("#scenes-area").evaluate("area => area.scrollTo(0, 0)")
        page.screenshot(path=SCREENSHOT)
        page.set_viewport_size(PHONE)

    # What the person types is text, whatever it looks like.
    words.fill(INJECTION)
    words.press("Enter")
    expect(log.locator("li.user").last).to_have_text(INJECTION)
    expect(log.locator("li").last).not_to_have_class("user", timeout=30_000)  # the robot's turn
    assert page.evaluate("window.pwned") is None
    assert log.locator("img, script").count() == 0
    assert problems == []
