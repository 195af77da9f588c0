"""The web page in a real browser: Debian's chromium driven by Playwright for Python (never
``playwright install``), the server on a free loopback port over a stack of its own. A person
picks sorting-02, types an instruction, taps Yes and reads the robot's "Done"; what they type
that looks like HTML is shown as text and runs nothing."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from common.scenes import builtin_scene_names
from services.web.app import create_app
from services.web.settings import WebSettings

CHROMIUM = "/usr/lib/chromium/chromium"
HAVE_CHROMIUM = Path(CHROMIUM).exists()
REQUIRED = bool(os.environ.get("SPECREPAIR_REQUIRE_BROWSER"))
SCREENSHOTS = os.environ.get("SPECREPAIR_WEB_SCREENSHOTS")  # a folder for the page's pictures
LAPTOP = {"width": 1100, "height": 760}


def shot(page, name: str, *, laptop: bool = True, focus: str | None = None) -> None:
    """With SPECREPAIR_WEB_SCREENSHOTS, the page as it is now as ``<name>.png`` there: at a
    laptop's size (the catalogue beside the conversation) or at the phone's, scrolled to
    ``focus`` (a selector)."""
    if not SCREENSHOTS:
        return
    if laptop:
        page.set_viewport_size(LAPTOP)
    if focus:
        page.locator(focus).evaluate("e => e.scrollIntoView({block: 'start'})")
    page.screenshot(path=str(Path(SCREENSHOTS) / f"{name}.png"))
    page.set_viewport_size(PHONE)
PHONE = {"width": 375, "height": 812}
INJECTION = '"><img src=x onerror="window.pwned=1"><script>window.pwned=2</script>'
RTL = "put the \u202ered cube\u202c in the left bin \u2067\u05d0\u2069"
ANSI = "put the red cube \x1b[2J\x1b[31min the left bin\x1b[0m"

pytestmark = pytest.mark.skipif(not HAVE_CHROMIUM and not REQUIRED,
                                reason="chromium is not installed (CI installs it)")


SPOKEN = "put the red cube in the left bin"


def spoken_wav(path: Path) -> Path:
    """SPOKEN said by espeak-ng, 1 s of silence before it and 3 s after (Chromium's fake
    microphone plays the file over and over from when the page opens it)."""
    import subprocess
    import wave

    said = path.with_suffix(".said.wav")
    subprocess.run(["espeak-ng", "-v", "en-us", "-w", str(said), SPOKEN], check=True,
                   capture_output=True, timeout=60)
    with wave.open(str(said)) as w:
        params, frames = w.getparams(), w.readframes(w.getnframes())
    silence = b"\0" * params.sampwidth * params.nchannels * params.framerate
    with wave.open(str(path), "wb") as w:
        w.setparams(params)
        w.writeframes(silence + frames + 3 * silence)
    return path


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """``specrepair web --local`` as the command runs it (uvicorn over the app), in a thread;
    the dialog speaks and hears (its say WAVs go to the page, a recording is transcribed)."""
    from services.web.serve import free_port, serving

    home = tmp_path_factory.mktemp("home")
    settings = WebSettings(port=free_port(), local=True,
                           environ=dict(os.environ, SPECREPAIR_HOME=str(home)))
    with serving(settings) as url:
        yield url


@pytest.fixture(scope="module")
def playwright():
    """Playwright for Python (one per module: its sync API runs one at a time)."""
    assert HAVE_CHROMIUM, f"{CHROMIUM} is required here (SPECREPAIR_REQUIRE_BROWSER)"
    from playwright.sync_api import sync_playwright

    with sync_playwright() as running:
        yield running


def chromium_hearing(playwright, wav: Path):
    """Chromium with a fake microphone that plays ``wav``."""
    return playwright.chromium.launch(executable_path=CHROMIUM, args=[
        "--no-sandbox", "--use-fake-ui-for-media-stream", "--use-fake-device-for-media-stream",
        f"--use-file-for-fake-audio-capture={wav}", "--autoplay-policy=no-user-gesture-required"])


@pytest.fixture(scope="module")
def browser(playwright, tmp_path_factory):
    """Chromium with a fake microphone that says SPOKEN."""
    wav = spoken_wav(tmp_path_factory.mktemp("mic") / "spoken.wav")
    chromium = chromium_hearing(playwright, wav)
    chromium.spoken_seconds = os.path.getsize(wav) / (2 * 22_050)
    yield chromium
    chromium.close()


def test_a_person_picks_a_table_types_taps_yes_and_reads_done(served, browser):
    from playwright.sync_api import expect

    context = browser.new_context(viewport=PHONE)
    page = context.new_page()
    problems: list[str] = []
    page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(str(e)))
    page.goto(served)
    page.get_by_role("radio", name="sorting-02").check()  # by keyboard: focus, Space
    shot(page, "catalogue")
    page.get_by_label("run it on the robot").check()
    words = page.get_by_label("Your words")
    words.fill("put the red cube in the left bin")
    words.press("Enter")
    log = page.locator("#log")
    expect(log.locator("li.user")).to_have_text(["put the red cube in the left bin"])
    yes = page.get_by_role("button", name="Yes")
    expect(yes).to_be_visible(timeout=30_000)
    expect(log.locator("li.robot").first).to_contain_text("?")
    shot(page, "question")
    yes.click()
    # The arm works in the live view: frames at >= 5 a second, measured in the page, with the
    # step it is doing and its progress.
    expect(page.locator("#live")).to_be_visible(timeout=60_000)
    expect(page.locator("#progress")).to_contain_text("step", timeout=10_000)
    shot(page, "live-view", focus="#log")
    expect(log.locator("li.done")).to_contain_text("Done", timeout=120_000)
    assert page.locator("#choices button").count() == 0, "the answer buttons are gone"
    seen = page.evaluate("window.specrepairLive")
    seconds = (seen["last"] - seen["first"]) / 1000
    rate, sim_speed = seen["frames"] / seconds, (seen["simLast"] - seen["simFirst"]) / seconds
    assert seen["frames"] >= 20 and seen["frames"] >= 0.8 * (seen["seq"] + 1), seen  # few lost
    # The robot makes 10 frames a simulated second: >= 5 a second whenever the simulation runs
    # at half real time or faster (under a heavy load it runs slower; bench web measures).
    assert rate >= 5 or sim_speed < 0.5, (rate, sim_speed, seen)
    assert "goals met" in page.locator("#progress").text_content()
    # After the run: the video plays, the report shows the specification, the files download.
    after = page.locator("#after")
    expect(after).to_be_visible(timeout=60_000)
    state = plays(page, page.locator("#video"))
    assert state["error"] is None and state["ready"] >= 3 and state["duration"] > 3, state
    report = page.frame_locator("#report")
    expect(report.locator("h2#spec")).to_be_visible(timeout=10_000)
    expect(report.locator("body")).to_contain_text("left bin")
    shot(page, "after-the-run", focus="#after")
    names = page.locator("#downloads a").all_text_contents()
    assert {"report.html", "transcript.json", "spec.structuredslugs"} <= set(names), names
    assert any(n.endswith(".webm") for n in names) and any(n.endswith(".png") for n in names)
    # ... and it is one of this browser's past sessions, in this tab and in a new one.
    expect(page.locator("#past li")).to_have_count(1)
    expect(page.locator("#past li")).to_contain_text("put the red cube in the left bin")
    again = context.new_page()
    again.goto(served + "?scene=sorting-03")  # a study's fixed table: only that one
    expect(again.locator("#past li")).to_have_count(1)
    expect(again.get_by_role("radio")).to_have_count(1)
    expect(again.get_by_role("radio", name="sorting-03")).to_be_checked()
    again.close()
    stranger = browser.new_context().new_page()  # another browser has no past of ours
    stranger.goto(served)
    expect(stranger.get_by_role("radio")).to_have_count(len(builtin_scene_names()))
    assert stranger.locator("#past li").count() == 0
    href = page.locator("#downloads a").first.get_attribute("href")
    assert page.request.get(served + href).status == 200
    assert stranger.request.get(served + href).status == 404
    stranger.close()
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
    shot(page, "phone-after-the-run", laptop=False, focus="#log")

    # What the person types is text, whatever it looks like: markup, a right-to-left override
    # (shown in its own direction, the line's layout kept), an ANSI escape (refused in one
    # line: control characters are not words).
    for typed in (INJECTION, RTL, ANSI):
        words.fill(typed)
        words.press("Enter")
        expect(log.locator("li.user").last).to_have_text(typed)
        expect(log.locator("li").last).not_to_have_class("user", timeout=30_000)  # its turn
    expect(log.locator("li.error").last).to_contain_text("control characters")
    assert page.evaluate("window.pwned") is None
    assert log.locator("img, script").count() == 0
    assert page.evaluate("document.documentElement.scrollWidth") <= PHONE["width"]
    assert all(b.bounding_box()["width"] <= PHONE["width"]
               for b in log.locator("li").all()), "a line wider than the phone"
    # Stop while the arm moves, by keyboard (Esc; the button says so): the robot stops, the
    # page says "Stopped." and never "Done", and the Stop button goes.
    words.fill("put the blue cube in the right bin")
    words.press("Enter")
    stop = page.get_by_role("button", name="Stop the robot")
    deadline = time.monotonic() + 120
    while not stop.is_visible():  # yes to each question, until the arm moves
        assert time.monotonic() < deadline, log.all_text_contents()
        if yes.is_visible():
            yes.press("Enter")
        time.sleep(0.1)
    done_lines = log.locator("li.done").count()
    page.keyboard.press("Escape")
    expect(log.locator("li.stopped")).to_contain_text("Stopped.", timeout=60_000)
    expect(stop).to_be_hidden()
    assert log.locator("li.done").count() == done_lines, "a stopped run said Done"
    # A scene file of one's own, its name hostile: offered and chosen, its name shown as text.
    import json as json_module

    from common.scenes import encode_scene, load_scene
    hostile = INJECTION
    scene = dict(json_module.loads(encode_scene(load_scene("sorting-02"))), name=hostile)
    page.locator("#upload").set_input_files(files=[{
        "name": "mine.json", "mimeType": "application/json",
        "buffer": json_module.dumps(scene).encode()}])
    own = page.locator(".scene").first
    expect(own.locator(".name")).to_have_text(hostile)
    expect(own.locator("input")).to_be_checked()
    page.locator("#upload").set_input_files(files=[{
        "name": "bad.json", "mimeType": "application/json", "buffer": b"{not json"}])
    expect(page.locator("#status")).to_contain_text("not valid scene JSON")
    problems[:] = [p for p in problems if "status of 400" not in p]  # that refusal's
    assert page.evaluate("window.pwned") is None and log.locator("img, script").count() == 0
    assert problems == []
    context.close()  # the person leaves: their tab's conversation lets the robot go


def plays(page, video) -> dict:
    """Start ``video`` (a locator) muted and say how it went: its readyState, duration and
    currentTime a moment later, and any error."""
    video.evaluate("v => { v.muted = true; return v.play(); }")
    deadline = time.monotonic() + 20
    while True:
        state = video.evaluate("v => ({ready: v.readyState, duration: v.duration, "
                               "time: v.currentTime, error: v.error && v.error.message})")
        if state["error"] or state["time"] > 0.5 or time.monotonic() > deadline:
            return state
        time.sleep(0.1)


def test_the_robots_recording_plays_in_chromium(browser, tmp_path):
    """What the recorder writes (the codec every run's video has) plays: Chromium reads its
    duration, has data to play and its clock advances."""
    import numpy as np

    from services.robot.recording import Recorder
    from services.robot.video import VIDEO_HEIGHT, VIDEO_WIDTH

    recorder = Recorder(tmp_path, "run", VIDEO_WIDTH, VIDEO_HEIGHT)
    for i in range(30):  # 3 s at 10 frames a second, a bar moving across
        frame = np.full((VIDEO_HEIGHT, VIDEO_WIDTH, 3), 40, dtype=np.uint8)
        frame[:, i * 30:i * 30 + 40] = (250, 200, 40)
        recorder.add(frame)
    recorder.close()
    page = browser.new_page()
    page.goto(recorder.video_path.as_uri())  # Chromium's own player page for the file
    state = plays(page, page.locator("video"))
    assert state["error"] is None and state["ready"] >= 3, state
    assert 2.5 <= state["duration"] <= 3.5 and state["time"] > 0.5, state
    page.close()


def test_a_spoken_instruction_is_understood_and_the_robot_is_heard(served, browser):
    """Hold to talk with Chromium's fake microphone saying SPOKEN (espeak-ng): the page records
    it at 16 kHz and the dialog understands it (it asks its question about the red cube and
    the left bin); the robot's lines come with their WAVs, which the page plays."""
    from playwright.sync_api import expect

    context = browser.new_context(viewport=PHONE, permissions=["microphone"])
    page = context.new_page()
    problems: list[str] = []
    page.on("pageerror", lambda e: problems.append(str(e)))
    page.goto(served + "?scene=sorting-02")
    talk = page.get_by_role("button", name="Hold to talk")
    talk.focus()
    page.keyboard.down(" ")  # held by keyboard, as a person without a mouse would
    expect(talk).to_have_class("talk on")
    time.sleep(browser.spoken_seconds)
    page.keyboard.up(" ")
    log = page.locator("#log")
    expect(page.get_by_role("button", name="Yes")).to_be_visible(timeout=60_000)
    # what the robot heard, shown in place of "(spoken)" once it answered
    expect(log.locator("li.user")).to_have_text(["(spoken) " + SPOKEN])
    question = log.locator("li.robot").last.text_content()
    assert "red cube" in question and "left bin" in question, question
    deadline = time.monotonic() + 10
    while not page.evaluate("window.specrepairVoice ?? 0"):  # its voice arrived and played
        assert time.monotonic() < deadline, "no say WAV reached the page"
        time.sleep(0.1)
    assert problems == []
    context.close()


def spoken_into_the_page(playwright, served: str, wav: Path, seconds: float):
    """A Chromium whose microphone plays ``wav`` (closed by the caller) and its page on
    sorting-02, "Hold to talk" held by Space for ``seconds``."""
    chromium = chromium_hearing(playwright, wav)
    page = chromium.new_context(viewport=PHONE, permissions=["microphone"]).new_page()
    page.goto(served + "?scene=sorting-02")
    page.get_by_role("button", name="Hold to talk").focus()
    page.keyboard.down(" ")
    time.sleep(seconds)
    page.keyboard.up(" ")
    return chromium, page


def test_a_spoken_instruction_through_a_fan_is_said_back_before_it_is_acted_on(
        served, playwright, tmp_path):
    """SPOKEN through pink noise at 10 dB from before it starts to after it ends (a laptop's
    fan), over Chromium's fake microphone: the page's recording reaches the dialog, which hears
    it through the noise (Whisper) and, the recording being noisy, says back what it heard
    and waits for a yes before doing anything."""
    from playwright.sync_api import expect

    from services.cli import speech_noise

    fan = tmp_path / "fan.wav"
    fan.write_bytes(speech_noise.mix(spoken_wav(tmp_path / "said.wav").read_bytes(), "pink",
                                     10.0, "a laptop's fan"))
    chromium, page = spoken_into_the_page(playwright, served, fan,
                                          (os.path.getsize(fan) - 44) / (2 * 16_000))
    asked = page.locator("#log li.robot").last
    expect(asked).to_contain_text("Did you say: ", timeout=60_000)
    assert "left bin" in asked.text_content(), asked.text_content()
    expect(page.locator("#log li.user")).to_contain_text(["(spoken) "])
    expect(page.get_by_role("button", name="Yes")).to_be_visible()
    shot(page, "spoken-through-a-fan", focus="#log")
    chromium.close()


def test_a_recording_of_the_fan_alone_is_nothing_heard_and_the_page_says_so(served, playwright,
                                                                           tmp_path):
    """Hold to talk and say nothing over the fan: the robot asks again, and the page's
    "(spoken)" says nothing was heard."""
    import numpy as np
    from playwright.sync_api import expect

    from common.vad import wav_bytes
    from services.cli import speech_noise

    fan = tmp_path / "fan-alone.wav"
    hum = speech_noise.pink(3 * 16_000, seed=7) * 300
    fan.write_bytes(wav_bytes(np.round(hum).astype(np.int16).tobytes()))
    chromium, page = spoken_into_the_page(playwright, served, fan, 2.5)
    expect(page.locator("#log li.robot").last).to_contain_text("didn't catch that",
                                                               timeout=60_000)
    expect(page.locator("#log li.user")).to_have_text(["(spoken: nothing heard)"])
    chromium.close()


def test_with_one_robot_the_second_tab_sees_its_place_in_line_and_is_then_served(served,
                                                                                 browser):
    """Two people at once on a stack of one robot: the second is told their place in line at
    once and served when the first leaves (plans only: the line is the point, not the arm)."""
    from playwright.sync_api import expect

    people = [browser.new_context(viewport=PHONE) for _ in range(2)]
    first, second = (person.new_page() for person in people)
    for page in (first, second):
        page.goto(served + "?scene=sorting-02")
    for page in (first, second):
        words = page.get_by_label("Your words")
        words.fill("put the red cube in the left bin")
        words.press("Enter")
        if page is first:
            expect(page.get_by_role("button", name="Yes")).to_be_visible(timeout=60_000)
    expect(second.locator("#log li.robot").last).to_contain_text("you are second in line",
                                                                 timeout=30_000)
    expect(second.locator("#status")).to_have_text("Waiting for a robot: you are in line.")
    shot(second, "second-in-line", focus="#log")
    first.get_by_role("button", name="Yes").press("Enter")   # (by keyboard)
    expect(first.locator("#log li.done")).to_contain_text("I have a plan", timeout=60_000)
    assert second.get_by_role("button", name="Yes").count() == 0   # still in line
    people[0].close()   # the first person leaves: the robot is the next one's
    expect(second.locator("#log")).to_contain_text("it's your turn", timeout=60_000)
    expect(second.locator("#status")).not_to_contain_text("in line")
    yes = second.get_by_role("button", name="Yes")
    expect(yes).to_be_visible(timeout=60_000)
    yes.click()
    expect(second.locator("#log li.done")).to_contain_text("I have a plan", timeout=60_000)
    people[1].close()


def test_by_keyboard_alone_a_table_words_a_candidate_and_yes_and_a_candidate_tapped(served,
                                                                                     browser):
    """Tab, the arrow keys, Enter and Space alone: the table picked in the catalogue, the
    instruction typed, the which-question's candidate and the yes/no question answered, each
    focused in turn; the robot's lines in an ARIA live region. Then the same on a phone's touch
    screen: the candidate tapped."""
    from playwright.sync_api import expect

    context = browser.new_context(viewport=PHONE, has_touch=True)
    page = context.new_page()
    page.goto(served)
    expect(page.get_by_role("radio")).to_have_count(len(builtin_scene_names()))
    log = page.locator("#log")
    expect(log).to_have_attribute("aria-live", "polite")
    focused = "document.activeElement.id || document.activeElement.value || " \
              "document.activeElement.textContent"
    page.keyboard.press("Tab")   # into the catalogue, at the table chosen
    assert page.evaluate(focused) == "sorting-01"
    page.keyboard.press("ArrowRight")
    page.keyboard.press("ArrowRight")
    expect(page.get_by_role("radio", name="sorting-03")).to_be_checked()
    page.keyboard.press("Tab")   # the upload's file button
    page.keyboard.press("Tab")
    assert page.evaluate(focused) == "words"
    page.keyboard.type("pick up the blue cube")
    page.keyboard.press("Enter")
    right = page.get_by_role("button", name="the blue cube on your right")
    expect(right).to_be_visible(timeout=60_000)
    assert page.evaluate(focused) == "the blue cube in the middle"   # the first, focused
    page.keyboard.press("Tab")
    assert page.evaluate(focused) == "the blue cube on your right"
    page.keyboard.press(" ")
    expect(log.locator("li.user").last).to_have_text("the blue cube on your right")
    answered_by_keyboard(page, log)
    expect(page.locator("#after")).to_be_visible(timeout=30_000)   # its files
    expect(page.locator("#video")).to_be_hidden()   # a plan only: no video, no empty box
    expect(log.locator("li.done").last).not_to_contain_text("Done.")   # (nothing was done)
    shot(page, "keyboard", focus="#log")
    # On a touch screen: the same question, a candidate tapped.
    page.get_by_label("Your words").fill("pick up the blue cube")
    page.get_by_label("Your words").press("Enter")
    middle = page.get_by_role("button", name="the blue cube in the middle")
    expect(middle).to_be_visible(timeout=60_000)
    middle.tap()
    expect(log.locator("li.user").last).to_have_text("the blue cube in the middle")
    answered_by_keyboard(page, log, done=1)
    context.close()


def answered_by_keyboard(page, log, done: int = 0) -> None:
    """Enter on each yes/no question's Yes (focused when it is asked) until the session is
    done (``done`` sessions were before)."""
    from playwright.sync_api import expect

    deadline = time.monotonic() + 120
    while log.locator("li.done").count() == done:
        assert time.monotonic() < deadline, log.all_text_contents()
        if page.get_by_role("button", name="Yes").is_visible():
            assert page.evaluate("document.activeElement.textContent") == "Yes"
            page.keyboard.press("Enter")
        time.sleep(0.1)
    expect(log.locator("li.done").last).to_contain_text("I have a plan")
