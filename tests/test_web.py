"""The web page's server in-process (Starlette's TestClient) over a bare router: the security
headers, the tab bound to its browser's cookie, every bad WebSocket message answered with one
line and the connection kept, the scene catalogue and its pictures, the listen address checked.
(The whole conversation in a real browser: tests/test_web_browser.py.)"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from starlette.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from common import access, keys
from common.client import BusClient
from common.config import client_config
from common.scenes import builtin_scene_names
from services.web.app import COOKIE, STATIC, create_app
from services.web.protocol import MAX_TEXT_CHARS
from services.web.settings import WebSettings, parse_listen
from tests.test_auth import certificate  # noqa: F401 - a fixture

INJECTIONS = ["<script>alert(1)</script>", '"><img src=x onerror=alert(1)>',
              "\u202eevil\u202c", "' onmouseover='alert(1)"]


@pytest.fixture
def web(router: str, tmp_path):
    app = create_app(WebSettings(environ={"SPECREPAIR_HOME": str(tmp_path)}),
                     bus=lambda: BusClient(client_config([router])))
    with TestClient(app) as client:
        yield client


def tab_of(page: str) -> str:
    return re.search(r'data-tab="([A-Za-z0-9_-]+)"', page).group(1)


def open_tab(web: TestClient, path: str = "/") -> str:
    response = web.get(path)
    assert response.status_code == 200
    return tab_of(response.text)


def test_every_response_carries_the_csp_and_the_page_has_no_inline_script(web):
    for path in ("/", "/static/page.js", "/static/page.css", "/api/scenes", "/scenes/nope.png"):
        csp = web.get(path).headers["content-security-policy"]
        assert "script-src 'self'" in csp and "default-src 'none'" in csp
        assert "unsafe-inline" not in csp
    page = (STATIC / "index.html").read_text()
    assert re.findall(r"<script[^>]*>", page) == [
        '<script type="module" src="/static/page.js">']
    assert not re.search(r"\son[a-z]+=", page), "no inline event handlers"
    script = (STATIC / "page.js").read_text()
    for sink in ("innerHTML", "outerHTML", "insertAdjacentHTML", "document.write", "eval("):
        assert sink not in script
    assert not re.search(r"https?://", page + script), "nothing from elsewhere (no CDN)"


def test_the_page_binds_each_load_to_the_browsers_cookie_and_reflects_nothing(web):
    response = web.get("/?scene=" + INJECTIONS[1])
    cookie = response.headers["set-cookie"]
    assert cookie.startswith(f"{COOKIE}=") and "HttpOnly" in cookie
    assert "samesite=strict" in cookie.lower()
    assert "onerror" not in response.text and "<img src=x" not in response.text
    assert tab_of(response.text) != open_tab(web), "each load its own tab"


def test_a_websocket_without_the_cookie_or_with_another_browsers_is_refused(web, router):
    tab = open_tab(web)
    with TestClient(web.app) as stranger:  # no cookie
        with pytest.raises(WebSocketDisconnect) as refused:
            with stranger.websocket_connect(f"/ws?tab={tab}"):
                pass
        assert refused.value.code == 1008
        open_tab(stranger)  # a cookie of its own: still not this tab's browser
        with pytest.raises(WebSocketDisconnect):
            with stranger.websocket_connect(f"/ws?tab={tab}"):
                pass
    for bad in ("/ws", "/ws?tab=unknown"):
        with pytest.raises(WebSocketDisconnect):
            with web.websocket_connect(bad):
                pass
    with pytest.raises(WebSocketDisconnect):
        with web.websocket_connect(f"/ws?tab={tab}",
                                   headers={"origin": "http://evil.example"}):
            pass


@pytest.mark.parametrize("message, reason", [
    ("not json", "not JSON"),
    ("[1, 2]", "JSON object"),
    ('{"type": "shout", "text": "hi"}', "'type'"),
    (json.dumps({"type": "instruct", "scene": INJECTIONS[1], "text": "go"}), "built-in scene"),
    (json.dumps({"type": "instruct", "scene": "sorting-02", "text": 7}), "must be a string"),
    (json.dumps({"type": "instruct", "scene": "sorting-02", "text": "   "}), "empty"),
    (json.dumps({"type": "instruct", "scene": "sorting-02", "text": "x" * (MAX_TEXT_CHARS + 1)}),
     "longer than"),
    (json.dumps({"type": "instruct", "scene": "sorting-02", "text": "a\x1b[2Jb"}), "control"),
    (json.dumps({"type": "instruct", "scene": "sorting-02", "text": "go", "execute": "yes"}),
     "'execute'"),
    (json.dumps({"type": "answer", "text": INJECTIONS[0]}), "asks nothing now"),
    (json.dumps({"type": "stop"}), "Nothing is running."),
    (json.dumps({"type": "stop", "run": "web-x-1"}), "nothing but its 'type'"),
    ("x" * 5000, "larger than"),
])
def test_a_bad_message_is_answered_with_one_line_and_the_connection_kept(web, message, reason):
    with web.websocket_connect(f"/ws?tab={open_tab(web)}") as ws:
        ws.send_text(message)
        reply = ws.receive_json()
        assert reply["type"] == "error" and reason in reply["text"], reply
        assert "\n" not in reply["text"] and reply["idle"] is True
        ws.send_bytes(b"\x00binary")
        assert "a recording starts with" in ws.receive_json()["text"], "still open"


def test_the_catalogue_lists_every_built_in_scene_with_its_line_and_picture(web):
    scenes = web.get("/api/scenes").json()["scenes"]
    assert [s["name"] for s in scenes] == builtin_scene_names()
    assert all(s["description"] for s in scenes)
    first = web.get("/scenes/sorting-02.png")
    assert first.status_code == 200 and first.headers["content-type"] == "image/png"
    assert first.content.startswith(b"\x89PNG\r\n\x1a\n")
    assert web.get("/scenes/sorting-02.png").content == first.content  # kept, not redrawn
    assert web.get("/scenes/..%2Fetc%2Fpasswd.png").status_code == 404


@pytest.mark.parametrize("text, host", [("127.0.0.1:8080", "127.0.0.1"),
                                        ("localhost:9000", "127.0.0.1"), ("[::1]:8080", "::1")])
def test_a_loopback_listen_address_is_taken(text, host):
    assert parse_listen(text)[0] == host


@pytest.mark.parametrize("text, reason", [("0.0.0.0:8080", "only a loopback"),
                                          ("192.168.1.4:80", "only a loopback"),
                                          ("127.0.0.1", "HOST:PORT"),
                                          ("127.0.0.1:0", "1-65535"),
                                          ("example.com:80", "IP address")])
def test_any_other_listen_address_is_refused_with_its_reason(text, reason):
    with pytest.raises(ValueError, match=reason):
        parse_listen(text)


def test_specrepair_web_refuses_a_non_loopback_address_in_one_line():
    run = subprocess.run([sys.executable, "-m", "services.cli", "web", "--listen",
                          "0.0.0.0:8080"], capture_output=True, text=True, timeout=60,
                         cwd=Path(__file__).resolve().parents[1])
    assert run.returncode == 2
    assert len(run.stderr.strip().splitlines()) == 1 and "loopback" in run.stderr


@pytest.mark.parametrize("argv, reason", [(["--cells", "2"], "--cells goes with --local"),
                                          (["--local", "--cells", "9"], "expected 1-8"),
                                          (["--local", "--cells", "0"], "expected 1-8")])
def test_specrepair_web_cells_only_for_its_own_stack_and_1_to_8(argv, reason):
    run = subprocess.run([sys.executable, "-m", "services.cli", "web", *argv],
                         capture_output=True, text=True, timeout=60,
                         cwd=Path(__file__).resolve().parents[1])
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert reason in run.stderr


def test_the_web_identity_may_only_talk_hear_watch_and_fetch_its_recordings():
    assert access.grants("web") == {"publish": [keys.UTTERANCE],
                                    "subscribe": sorted([keys.SESSION_SAY, keys.VIEW]),
                                    "answer": [], "ask": [keys.RECORDING]}
    assert ("ingress", "liveliness_token") not in access.permissions("web")
    assert ("ingress", "declare_subscriber") not in {
        k for k, v in access.permissions("web").items() if access.MONITOR_KEYEXPR in v}


def _frame(run_id: str, seq: int = 0):
    from common.messages import ViewFrame
    return ViewFrame(run_id=run_id, seq=seq, elapsed_s=0.1 * seq, jpeg=b"\xff\xd8\xff\xd9",
                     action="Now: watching the table", step=seq)


class _Subscriptions:
    """A stand-in for ``BusClient.subscribe``: which keys are subscribed now."""

    def __init__(self):
        self.declared: list[str] = []
        self.now: dict[str, object] = {}

    def __call__(self, key, callback):
        subscriptions = self

        class Subscriber:
            def undeclare(self):
                subscriptions.now.pop(key)
        self.declared.append(key)
        self.now[key] = callback
        return Subscriber()


def test_a_live_frame_goes_only_to_the_tab_whose_session_ran_it_and_the_oldest_is_dropped():
    import asyncio

    from services.web.live import QUEUED_FRAMES, Viewers, frame_message

    async def scenario():
        bus = _Subscriptions()
        viewers = Viewers(asyncio.get_running_loop(), bus)
        mine, other = viewers.watch("web-mine"), viewers.watch("web-mine-2")
        assert bus.now == {}   # nothing is subscribed before the session holds a cell
        viewers.follow("web-mine", "c2")
        viewers.follow("web-mine", "c2")   # (once)
        viewers.follow("web-mine-2", "c1")
        viewers.follow("web-stranger", "c1")  # not watched: nothing
        assert bus.declared == [keys.at(keys.VIEW, "c2"), keys.at(keys.VIEW, "c1")]
        assert viewers.cell_of("web-mine") == "c2" and viewers.cell_of("web-stranger") is None
        for frame in [_frame("web-mine-1"), _frame("web-mine-2-1", 7), _frame("web-mine-x"),
                      _frame("web-stranger-1"), _frame("web-mine")]:
            viewers.on_frame(frame)  # as a Zenoh thread would
        await asyncio.sleep(0.05)
        assert [f.run_id for f in [mine.get_nowait()]] == ["web-mine-1"] and mine.empty()
        assert other.get_nowait().seq == 7 and other.empty()
        for seq in range(QUEUED_FRAMES + 3):  # a tab that falls behind keeps the latest
            viewers.on_frame(_frame("web-mine-1", seq))
        await asyncio.sleep(0.05)
        kept = [mine.get_nowait().seq for _ in range(mine.qsize())]
        assert kept == list(range(3, QUEUED_FRAMES + 3)) and viewers.dropped == 3
        viewers.follow("web-mine-2", "c3")   # its conversation holds another cell now
        assert set(bus.now) == {keys.at(keys.VIEW, "c2"), keys.at(keys.VIEW, "c3")}
        viewers.forget("web-mine")
        viewers.forget("web-mine-2")
        assert bus.now == {}   # no cell's view is subscribed once nobody watches
        viewers.on_frame(_frame("web-mine-1"))
        await asyncio.sleep(0.05)
        assert mine.empty()
    asyncio.run(scenario())
    head, _, jpeg = frame_message(_frame("web-a-1", 2)).partition(b"\n")
    assert json.loads(head)["step"] == 2 and jpeg == b"\xff\xd8\xff\xd9"


def test_a_sessions_files_are_served_only_to_the_browser_that_ran_it(web):
    from common.messages import SessionResult, TranscriptLine
    from services.web.app import REPORT_CSP

    result = SessionResult(session_id="web-x", transcript=[
        TranscriptLine(speaker="user", text=INJECTIONS[1])], verdict="unsatisfiable")
    listing = web.app.state.runs.keep("browser-1", "web-x", None, result, None, "sorting-02")
    assert listing["report"] == "/runs/web-x/report.html" and listing["video"] is None
    assert listing["scene"] == "sorting-02" and listing["verdict"] == "unsatisfiable"
    assert {"report.html", "transcript.json"} <= {f["name"] for f in listing["files"]}
    web.cookies.set(COOKIE, "browser-1")
    page = web.get("/runs/web-x/report.html")
    assert page.status_code == 200 and "&lt;img src=x onerror" in page.text
    assert page.headers["content-security-policy"] == REPORT_CSP  # sandboxed, only its own
    for cookie, path in [("browser-2", "/runs/web-x/report.html"),
                         ("browser-1", "/runs/web-x/.owner"), ("browser-1", "/runs/web-y/x"),
                         ("browser-1", "/runs/web-x/..%2f..%2fetc%2fpasswd")]:
        web.cookies.set(COOKIE, cookie)
        assert web.get(path).status_code == 404, (cookie, path)
    web.cookies.clear()
    assert web.get("/runs/web-x/report.html").status_code == 404
    assert web.get("/api/sessions").json() == {"sessions": []}
    web.cookies.set(COOKIE, "browser-2")
    assert web.get("/api/sessions").json() == {"sessions": []}
    web.cookies.set(COOKIE, "browser-1")  # one's own past sessions, from disk
    assert [s["key"] for s in web.get("/api/sessions").json()["sessions"]] == ["web-x"]
    stored = list((web.app.state.runs.root).iterdir())
    assert len(stored) == 1 and "browser-1" not in stored[0].name  # the cookie is not kept


def _wav(seconds: float, rate: int = 16_000, channels: int = 1) -> bytes:
    import io
    import wave
    out = io.BytesIO()
    with wave.open(out, "wb") as w:
        w.setnchannels(channels)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(b"\0\0" * channels * int(seconds * rate))
    return out.getvalue()


def _speak(wav: bytes, **head) -> bytes:
    return json.dumps({"type": "speak", "scene": "sorting-02", **head}).encode() + b"\n" + wav


@pytest.mark.parametrize("data,reason", [
    (_speak(_wav(1.0, rate=44_100)), "must be 16000 Hz mono 16-bit, not 44100 Hz"),
    (_speak(_wav(1.0, channels=2)), "2 channels"),
    (_speak(_wav(30.5)), "longer than 30 s"),
    (_speak(b"RIFF\x00\x00junk"), "not a WAV"),
    (_speak(_wav(1.0), scene=INJECTIONS[0]), "'scene' must name"),
    (_speak(_wav(1.0), type="instruct"), "'type' must be 'speak'"),
    (_wav(1.0), "starts with a line of JSON"),
])
def test_a_bad_recording_is_answered_with_one_line_and_the_connection_kept(web, data, reason):
    with web.websocket_connect(f"/ws?tab={open_tab(web)}") as ws:
        ws.send_bytes(data)
        reply = ws.receive_json()
        assert reply["type"] == "error" and reason in reply["text"], reply
        ws.send_text("{}")
        assert "'type' must be" in ws.receive_json()["text"], "still open"


def test_one_tab_that_talks_too_fast_is_told_to_wait_in_one_line(web):
    from services.web.limits import BURST
    with web.websocket_connect(f"/ws?tab={open_tab(web)}") as ws:
        replies = []
        for _ in range(BURST + 2):
            ws.send_text(json.dumps({"type": "answer", "text": "yes"}))
            replies.append(ws.receive_json()["text"])
    assert all("asks nothing now" in r for r in replies[:BURST]), replies
    assert all(r.startswith("too fast: say it again in") for r in replies[BURST:]), replies


def test_the_bucket_lets_a_burst_through_then_one_every_two_seconds():
    from services.web.limits import Bucket
    now = [100.0]
    bucket = Bucket(burst=3, per_second=0.5, clock=lambda: now[0])
    assert [bucket.take() for _ in range(3)] == [0, 0, 0]
    assert bucket.take() == pytest.approx(2.0)
    now[0] += 1.0
    assert bucket.take() == pytest.approx(1.0)
    now[0] += 1.0
    assert bucket.take() == 0


@pytest.fixture
def guarded(router: str, tmp_path):
    """The page with a login required (as beyond loopback), one user and one link."""
    from services.web.login import Logins, logins_path
    logins = Logins.load(logins_path(tmp_path))
    logins.add_user("ada", "correct horse")
    link = logins.add_link("p07")
    logins.save()
    app = create_app(WebSettings(login=True, environ={"SPECREPAIR_HOME": str(tmp_path)}),
                     bus=lambda: BusClient(client_config([router])))
    with TestClient(app) as client:
        yield client, link


def test_with_a_login_required_nothing_answers_before_one(guarded):
    from services.web.app import LOGIN_CSP
    web, _ = guarded
    first = web.get("/", follow_redirects=False)
    assert first.status_code == 303 and first.headers["location"] == "/login"
    for path in ("/api/scenes", "/static/page.js", "/scenes/sorting-02.png", "/api/sessions",
                 "/runs/web-x/report.html"):
        assert web.get(path).status_code == 401, path
    with pytest.raises(WebSocketDisconnect) as refused:
        with web.websocket_connect("/ws?tab=x") as ws:
            ws.receive_text()
    assert refused.value.code == 1008
    page = web.get("/login")
    assert page.status_code == 200 and page.headers["content-security-policy"] == LOGIN_CSP
    assert "<script" not in page.text


def test_a_password_or_a_participants_link_logs_in_and_a_wrong_one_does_not(guarded):
    from services.web.app import LOGIN_COOKIE
    web, link = guarded
    wrong = web.post("/login", data={"name": "ada", "password": "wrong horse!"})
    assert wrong.status_code == 401 and "Wrong name or password" in wrong.text
    assert web.post("/login", data={"name": INJECTIONS[1], "password": "x" * 9}).status_code == 401
    assert web.get(f"/login?token={link}x").status_code == 401
    right = web.post("/login", data={"name": "ada", "password": "correct horse"},
                     follow_redirects=False)
    assert right.status_code == 303 and LOGIN_COOKIE in right.headers["set-cookie"]
    assert "httponly" in right.headers["set-cookie"].lower()
    assert web.get("/").status_code == 200 and web.get("/api/scenes").status_code == 200
    web.cookies.clear()
    assert web.get("/api/scenes").status_code == 401
    by_link = web.get(f"/login?token={link}", follow_redirects=False)
    assert by_link.status_code == 303
    assert web.get("/api/scenes").status_code == 200


def test_guessing_passwords_is_slowed_down(guarded):
    web, _ = guarded
    codes = [web.post("/login", data={"name": "ada", "password": f"guess {i:04}"}).status_code
             for i in range(7)]
    assert codes[:5] == [401] * 5 and codes[5:] == [429, 429]


def _web(*args, env=None, stdin=""):
    return subprocess.run([sys.executable, "-m", "services.cli", "web", *args],
                          capture_output=True, text=True, timeout=60, input=stdin, env=env,
                          cwd=Path(__file__).resolve().parents[1])


def test_beyond_loopback_the_page_needs_tls_and_a_login_and_keeps_only_hashes(tmp_path):
    import os
    env = dict(os.environ, SPECREPAIR_HOME=str(tmp_path))
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    cert.write_text("not checked here")
    key.write_text("not checked here")
    no_tls = _web("--listen", "0.0.0.0:8443", env=env)
    assert no_tls.returncode == 2 and "only with TLS" in no_tls.stderr
    no_login = _web("--listen", "0.0.0.0:8443", "--tls-cert", str(cert), "--tls-key", str(key),
                    env=env)
    assert no_login.returncode == 2 and "--add-user NAME" in no_login.stderr
    assert len(no_login.stderr.strip().splitlines()) == 1
    short = _web("--add-user", "ada", env=env, stdin="short\n")
    assert short.returncode == 2 and "at least 8 characters" in short.stderr
    added = _web("--add-user", "ada", env=env, stdin="correct horse battery\n")
    assert added.returncode == 0, added.stderr
    link = _web("--token-link", "p07", "--listen", "127.0.0.1:8080", env=env)
    assert link.returncode == 0 and link.stdout.startswith("http://127.0.0.1:8080/login?token=")
    stored = tmp_path / "web" / "logins.json"
    assert stored.stat().st_mode & 0o777 == 0o600
    text = stored.read_text()
    assert "correct horse" not in text and link.stdout.split("token=")[1].strip() not in text


def test_beyond_loopback_it_is_https_with_a_login_and_secure_cookies(router, tmp_path,
                                                                     certificate):
    import http.client
    import ssl
    from urllib.parse import urlencode

    from services.web.login import Logins, logins_path
    from services.web.serve import free_port, serving
    logins = Logins.load(logins_path(tmp_path))
    logins.add_user("ada", "correct horse")
    logins.save()
    cert, key = certificate
    settings = WebSettings(port=free_port(), tls=(str(cert), str(key)), login=True,
                           environ={"SPECREPAIR_HOME": str(tmp_path)})
    trust = ssl.create_default_context(cafile=str(cert))

    def ask(method, path, body=None, cookie=""):
        connection = http.client.HTTPSConnection("127.0.0.1", settings.port, context=trust,
                                                 timeout=30)
        headers = {"cookie": cookie}
        if body is not None:
            headers["content-type"] = "application/x-www-form-urlencoded"
        connection.request(method, path, body=body, headers=headers)
        response = connection.getresponse()
        response.read()
        connection.close()
        return response

    with serving(settings, bus=lambda: BusClient(client_config([router]))) as url:
        assert url.startswith("https://")
        first = ask("GET", "/")
        assert first.status == 303 and first.getheader("location") == "/login"
        done = ask("POST", "/login", urlencode({"name": "ada", "password": "correct horse"}))
        assert done.status == 303 and "secure" in done.getheader("set-cookie").lower()
        login = done.getheader("set-cookie").split(";")[0]
        page = ask("GET", "/", cookie=login)
        assert page.status == 200 and "secure" in page.getheader("set-cookie").lower()
        plain = http.client.HTTPConnection("127.0.0.1", settings.port, timeout=5)
        with pytest.raises((http.client.HTTPException, OSError)):
            plain.request("GET", "/")
            plain.getresponse().read()


def _scene_file(name: str) -> bytes:
    from common.scenes import encode_scene, load_scene
    scene = json.loads(encode_scene(load_scene("sorting-02")))
    return json.dumps(dict(scene, name=name)).encode()


def test_a_scene_file_is_taken_for_its_tab_only_and_a_bad_one_is_told_in_one_line(web):
    tab = open_tab(web)
    hostile = INJECTIONS[1]
    taken = web.post(f"/api/upload?tab={tab}", content=_scene_file(hostile))
    assert taken.status_code == 200, taken.text
    assert taken.json()["name"] == "upload-1" and taken.json()["title"] == hostile
    assert "red cube" in taken.json()["description"]
    for body, code, reason in [
            (b"{not json", 400, "not valid scene JSON"),
            (json.dumps({"name": "x", "task": "sorting", "objects": []}).encode(), 400, "scene"),
            (_scene_file("a\x1b[2Jb"), 400, "one line of printable text"),
            (b" " * 1_000_001, 413, "larger than 1,000,000 bytes")]:
        refused = web.post(f"/api/upload?tab={tab}", content=body)
        assert refused.status_code == code and reason in refused.json()["error"], refused.text
        assert "\n" not in refused.json()["error"]
    assert web.post("/api/upload?tab=nobody", content=_scene_file("x")).status_code == 403
    web.cookies.clear()
    web.cookies.set(COOKIE, "another-browser")
    assert web.post(f"/api/upload?tab={tab}", content=_scene_file("x")).status_code == 403


def test_a_plan_not_run_is_not_finished_as_done():
    """The page says "Done." only when the task was carried out: a plan it did not run, as
    asked, ends without it (before: "Done. I have a plan ... I won't run it")."""
    from common.conversation import Finished
    from common.messages import SessionResult
    from services.web.protocol import event_message
    planned = event_message(Finished("I have a plan that guarantees the task. I won't run it, "
                                     "as you asked.", SessionResult(session_id="s-1", verdict="realizable")),
                            execute=False)
    ran = event_message(Finished("The task is complete.", SessionResult(
        session_id="s-2", verdict="realizable", executed=True, task_complete=True)),
        execute=True)
    assert planned["status"] == 0 and planned["complete"] is False
    assert ran["complete"] is True
