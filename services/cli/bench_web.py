"""``specrepair bench web``: the web page in a real browser (Debian's Chromium through
Playwright), over a local stack of its own.

- *page load*: from navigation to the load event (``PerformanceNavigationTiming``), the median
  of ``LOADS`` loads after a first one; target <= 300 ms. Beside it, until the catalogue's
  pictures in view have arrived (the first load renders them: not counted in the median).
- *first live frame*: from the tap on "Yes" (sorting-02, "put the red cube in the left bin",
  run on the robot) to the first frame of the live view in the page; target <= 1 s. Beside it,
  the frames a second the page received while the arm moved.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from collections.abc import Callable

CHROMIUM = "/usr/lib/chromium/chromium"
LOADS = 5
LOAD_TARGET_MS = 300.0
FRAME_TARGET_S = 1.0
INSTRUCTION = "put the red cube in the left bin"

_NAVIGATION = ("() => { const n = performance.getEntriesByType('navigation')[0];"
               " return n.loadEventEnd - n.startTime; }")


def _pictures_in_view(page, deadline: float) -> None:
    pictures = page.locator(".scene img")
    while pictures.count() == 0 or not page.evaluate(
            "() => [...document.querySelectorAll('.scene img')].filter(i => "
            "i.getBoundingClientRect().top < innerHeight).every(i => i.complete)"):
        if time.monotonic() > deadline:
            raise RuntimeError("the catalogue's pictures did not arrive")
        time.sleep(0.01)


def _loads(browser, url: str) -> dict:
    times, catalogue = [], []
    for i in range(LOADS + 1):
        page = browser.new_page(viewport={"width": 1100, "height": 700})
        started = time.perf_counter()
        page.goto(url, wait_until="load")
        _pictures_in_view(page, time.monotonic() + 120)
        shown = (time.perf_counter() - started) * 1000
        if i:  # the first load renders the pictures once for the server's life
            times.append(page.evaluate(_NAVIGATION))
            catalogue.append(shown)
        page.close()
    return {"page_load_ms": round(statistics.median(times), 1),
            "page_load_all_ms": [round(t, 1) for t in times],
            "catalogue_shown_ms": round(statistics.median(catalogue), 1)}


def _first_frame(browser, url: str) -> dict:
    page = browser.new_page(viewport={"width": 1100, "height": 700})
    page.goto(url)
    page.get_by_role("radio", name="sorting-02").check()
    page.get_by_label("run it on the robot").check()
    words = page.get_by_label("Your words")
    words.fill(INSTRUCTION)
    words.press("Enter")
    yes = page.get_by_role("button", name="Yes")
    yes.wait_for(timeout=120_000)
    yes.click()
    page.locator("#log li.done").wait_for(timeout=300_000)
    seen = page.evaluate("window.specrepairLive")
    page.close()
    if not seen["frames"] or seen["answered"] is None:
        raise RuntimeError(f"the live view showed nothing: {seen}")
    seconds = (seen["last"] - seen["first"]) / 1000
    return {"first_frame_s": round((seen["first"] - seen["answered"]) / 1000, 3),
            "live_frames": seen["frames"],
            "live_fps": round(seen["frames"] / seconds, 1) if seconds > 0 else None,
            "sim_speed": round((seen["simLast"] - seen["simFirst"]) / seconds, 2)
            if seconds > 0 else None}


def run_bench(out: Callable[[str], None] = print) -> dict:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise RuntimeError("bench web needs Playwright for Python (scripts/setup installs it "
                           "with the dev extra)") from None

    from services.web.serve import free_port, serving
    from services.web.settings import WebSettings

    if not os.path.exists(CHROMIUM):
        raise RuntimeError(f"bench web needs Debian's chromium at {CHROMIUM}")
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="specrepair-bench-web-") as home:
        settings = WebSettings(port=free_port(), local=True,
                               environ=dict(os.environ, SPECREPAIR_HOME=home,
                                            SPECREPAIR_DIALOG_SPEECH="0"))
        with serving(settings) as url, sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=CHROMIUM,
                                                 args=["--no-sandbox"])
            try:
                result = _loads(browser, url)
                result.update(_first_frame(browser, url))
            finally:
                browser.close()
    result.update(load_average=round(load_before, 1), page_load_target_ms=LOAD_TARGET_MS,
                  first_frame_target_s=FRAME_TARGET_S,
                  meets_target=result["page_load_ms"] <= LOAD_TARGET_MS
                  and result["first_frame_s"] <= FRAME_TARGET_S)
    out(f"web: page load {result['page_load_ms']} ms (median of {LOADS}; target "
        f"{LOAD_TARGET_MS:g} ms), catalogue in view {result['catalogue_shown_ms']} ms")
    out(f"web: first live frame {result['first_frame_s']} s after Yes (target "
        f"{FRAME_TARGET_S:g} s); {result['live_frames']} frames at {result['live_fps']} a second "
        f"(simulation at {result['sim_speed']}x real time), load average {result['load_average']}")
    return result
