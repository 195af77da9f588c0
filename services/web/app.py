"""The web page's server: one Starlette app made by ``create_app(settings)``.

Its lifespan opens the Zenoh side once (a client of the running stack, or a stack of its own
with ``local``), as the ``web`` identity; every tab's conversation runs over that one client.
A page load is a *tab*: its id is written into the page, and the browser's cookie (HttpOnly,
SameSite=Strict) binds it; a WebSocket without that cookie, with another browser's, or from
another origin is refused. One middleware sets the Content-Security-Policy (no inline script).
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import secrets
from collections import OrderedDict
from collections.abc import AsyncIterator, Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import (FileResponse, HTMLResponse, JSONResponse, RedirectResponse,
                                 Response)
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from starlette.websockets import WebSocket, WebSocketDisconnect

from common.client import BusClient
from common.config import client_config
from common.conversation import (Conversation, DialogUnavailable, Finished, NoAnswer, Question,
                                 Session)
from common.credentials import WEB
from common.paths import state_dir
from common.scene_words import summary
from common.scenes import (MAX_SCENE_FILE_BYTES, Scene, SceneError, builtin_scene_names,
                           decode_scene, load_scene)
from services.web import protocol
from services.web.limits import Bucket
from services.web.login import Logins, logins_path
from services.web.live import Viewers, frame_message
from services.web.pictures import Pictures
from services.web.runs import Runs
from services.web.settings import WebSettings

STATIC = Path(__file__).with_name("static")
COOKIE = "specrepair_browser"
MAX_TABS = 256  # the oldest tab is forgotten past this many
COOKIE_DAYS = 365  # the browser's cookie is what makes its past sessions its own
SESSION_WAIT_S = 900.0
CSP = ("default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' blob:; "
       "media-src 'self' blob:; frame-src 'self'; connect-src 'self'; base-uri 'none'; "
       "form-action 'none'; frame-ancestors 'none'")
# A session's report (``common.report``: its own styles and drawings inline, no script) is
# shown in a frame of the page, sandboxed: it runs nothing and reaches nothing but its files.
REPORT_CSP = ("sandbox; default-src 'none'; style-src 'unsafe-inline'; img-src 'self'; "
              "media-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'self'")
HEADERS = [(b"content-security-policy", CSP.encode()), (b"x-content-type-options", b"nosniff"),
           (b"referrer-policy", b"no-referrer")]
CSP_HEADER = b"content-security-policy"
WS_POLICY_VIOLATION = 1008
LOGIN_COOKIE = "specrepair_login"
LOGIN_CSP = ("default-src 'none'; style-src 'self'; img-src 'self'; form-action 'self'; "
             "base-uri 'none'; frame-ancestors 'none'")
OPEN_PATHS = ("/login", "/static/page.css", "/static/favicon.svg")  # before a login
MAX_FORM_BYTES = 4_096


class RequireLogin:
    """With a login required, nothing but the login page answers a browser without one: a
    page is sent to /login, anything else gets 401, a WebSocket is closed (1008)."""

    def __init__(self, app: ASGIApp, logins: Logins):
        self.app, self.logins = app, logins

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket") or scope["path"] in OPEN_PATHS:
            await self.app(scope, receive, send)
            return
        cookies = Request(scope).cookies if scope["type"] == "http" else \
            WebSocket(scope, receive, send).cookies
        if self.logins.who(cookies.get(LOGIN_COOKIE)) is not None:
            await self.app(scope, receive, send)
            return
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": WS_POLICY_VIOLATION})
            return
        response = (RedirectResponse("/login", status_code=303) if scope["path"] == "/"
                    else JSONResponse({"error": "log in first"}, status_code=401))
        await response(scope, receive, send)

BusOpener = Callable[[], AbstractContextManager[BusClient]]


class SecurityHeaders:
    """The one middleware that puts the CSP and its companions on every HTTP response."""

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                own = any(name.lower() == CSP_HEADER for name, _ in headers)  # a report's
                message["headers"] = headers + [h for h in HEADERS
                                                if not (own and h[0] == CSP_HEADER)]
            await send(message)
        await self.app(scope, receive, with_headers)


def tab_sender(tab_id: str) -> str:
    """The sender a tab's utterances carry: a hash of its id, 32 hex digits."""
    return hashlib.sha256(f"specrepair web tab {tab_id}".encode()).hexdigest()[:32]


@dataclass
class Tab:
    """One page load: whose browser it is, and its conversations (one per scene and mode)."""

    browser: str
    # whom the dialog shares the robot out to (one robot or place in line each): this tab, by
    # a hash of its id (the page holds the id; the browser's cookie is never sent on)
    sender: str = ""
    conversations: dict[tuple[str, bool], Conversation] = field(default_factory=dict)
    talking: Bucket = field(default_factory=Bucket)  # how fast it may say things
    uploads: dict[str, Scene] = field(default_factory=dict)  # "upload-N" -> a scene file's
MAX_UPLOADS = 16  # a tab's uploaded scenes; the oldest is forgotten past this many


def default_bus(settings: WebSettings) -> BusOpener:
    """The Zenoh side: a stack of its own (``local``), else a client of the running one."""
    if settings.local:
        @contextlib.contextmanager
        def local() -> AsyncIterator[BusClient]:
            from common.stack import local_stack

            with local_stack(environ=settings.environ, cells=settings.cells) as stack, \
                    stack.client(identity=WEB) as client:
                yield client
        return local
    return lambda: BusClient(client_config(settings.connect, settings.environ, identity=WEB))


def create_app(settings: WebSettings, *, bus: BusOpener | None = None) -> Starlette:
    """The app for ``settings``; ``bus`` opens the Zenoh side (default: ``default_bus``)."""
    opener = bus or default_bus(settings)
    scenes = {name: load_scene(name) for name in builtin_scene_names()}
    catalogue = [{"name": s.name, "task": s.task, "description": summary(s)}
                 for s in scenes.values()]
    tabs: OrderedDict[str, Tab] = OrderedDict()
    pictures = Pictures()
    page = (STATIC / "index.html").read_text(encoding="utf-8")
    login_page = (STATIC / "login.html").read_text(encoding="utf-8")
    logins = Logins.load(logins_path(state_dir(settings.environ)))
    login_tries: dict[str, Bucket] = {}
    secure = settings.tls is not None

    def login_form(problem: str = "", status: int = 200) -> Response:
        return HTMLResponse(login_page.replace("__PROBLEM__", problem), status_code=status,
                            headers={"content-security-policy": LOGIN_CSP,
                                     "cache-control": "no-store"})

    def logged_in(who: str) -> Response:
        response = RedirectResponse("/", status_code=303)
        response.set_cookie(LOGIN_COOKIE, logins.start(who), httponly=True, secure=secure,
                            samesite="strict", path="/")
        return response

    async def login(request: Request) -> Response:
        """The login page; a link's token logs in at once; a form's name and password."""
        client = request.client.host if request.client else ""
        if len(login_tries) > 10_000:
            login_tries.clear()
        tries = login_tries.setdefault(client, Bucket(burst=5, per_second=0.1))
        if request.method == "GET":
            token = request.query_params.get("token")
            if token is None:
                return login_form()
            if tries.take() or (who := logins.check_link(token)) is None:
                return login_form("That link is not (or no longer) one of this page's.", 401)
            return logged_in(f"link:{who}")
        body = await request.body()
        if len(body) > MAX_FORM_BYTES:
            return login_form("Too long.", 413)
        if tries.take():
            return login_form("Too many tries: wait a minute.", 429)
        form = {k: v[0] for k, v in parse_qs(body.decode("utf-8", "replace")).items()}
        name, password = form.get("name", ""), form.get("password", "")
        if not await asyncio.to_thread(logins.check_password, name, password):
            return login_form("Wrong name or password.", 401)
        return logged_in(name)

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        opened = opener()
        app.state.client = client = await asyncio.to_thread(opened.__enter__)
        app.state.viewers = Viewers(asyncio.get_running_loop(), client.subscribe)
        app.state.runs = Runs(state_dir(settings.environ) / "web" / "sessions")
        try:
            yield
        finally:
            await asyncio.to_thread(opened.__exit__, None, None, None)

    async def index(request: Request) -> Response:
        browser = request.cookies.get(COOKIE) or secrets.token_urlsafe(32)
        tab_id = secrets.token_urlsafe(16)
        tabs[tab_id] = Tab(browser, tab_sender(tab_id))
        while len(tabs) > MAX_TABS:
            tabs.popitem(last=False)
        response = HTMLResponse(page.replace("__TAB__", tab_id))
        response.headers["cache-control"] = "no-store"
        response.set_cookie(COOKIE, browser, max_age=COOKIE_DAYS * 86400, httponly=True,
                            secure=secure, samesite="strict", path="/")
        return response

    async def scene_list(request: Request) -> Response:
        return JSONResponse({"scenes": catalogue})

    async def scene_picture(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in scenes:
            return JSONResponse({"error": "no such built-in scene"}, status_code=404)
        try:
            png = await pictures.png(name)
        except RuntimeError as exc:
            return JSONResponse({"error": f"cannot render the scene: {exc}"}, status_code=503)
        return Response(png, media_type="image/png",
                        headers={"cache-control": "public, max-age=3600"})

    async def past_sessions(request: Request) -> Response:
        browser = request.cookies.get(COOKIE)
        found = [] if not browser else await asyncio.to_thread(request.app.state.runs.sessions,
                                                               browser)
        return JSONResponse({"sessions": found}, headers={"cache-control": "no-store"})

    async def run_file(request: Request) -> Response:
        browser = request.cookies.get(COOKIE) or ""
        path = request.app.state.runs.path(browser, request.path_params["key"],
                                           request.path_params["name"])
        if path is None:  # another browser's, or none: the same answer
            return JSONResponse({"error": "no such file"}, status_code=404)
        headers = {"cache-control": "private, no-store"}
        if path.name == "report.html":
            headers["content-security-policy"] = REPORT_CSP
        return FileResponse(path, headers=headers)

    async def upload(request: Request) -> Response:
        """A scene file for this tab (at most 1 MB, checked as any scene file to set up)."""
        tab = owner_tab(request)
        if tab is None:
            return JSONResponse({"error": "not this browser's tab: reload the page"},
                                status_code=403)
        data = bytearray()
        async for chunk in request.stream():
            data += chunk
            if len(data) > MAX_SCENE_FILE_BYTES:
                return JSONResponse({"error": f"the scene file is larger than "
                                              f"{MAX_SCENE_FILE_BYTES:,} bytes"}, status_code=413)
        try:
            scene = decode_scene(bytes(data), origin="the scene file")
        except SceneError as exc:
            return JSONResponse({"error": " ".join(str(exc).split())[:500]}, status_code=400)
        key = f"upload-{len(tab.uploads) + 1}"
        tab.uploads[key] = scene
        while len(tab.uploads) > MAX_UPLOADS:
            tab.uploads.pop(next(iter(tab.uploads)))
        return JSONResponse({"name": key, "title": scene.name, "task": scene.task,
                             "description": summary(scene)})

    def owner_tab(websocket: WebSocket | Request) -> Tab | None:
        """The tab a WebSocket or request is for, when its browser's cookie and origin are
        right."""
        tab = tabs.get(websocket.query_params.get("tab", ""))
        browser = websocket.cookies.get(COOKIE)
        origin = websocket.headers.get("origin")
        if tab is None or browser is None or not secrets.compare_digest(browser, tab.browser):
            return None
        if origin is not None and urlsplit(origin).netloc != websocket.headers.get("host"):
            return None
        return tab

    async def talk(websocket: WebSocket) -> None:
        tab = owner_tab(websocket)
        if tab is None:
            await websocket.close(code=WS_POLICY_VIOLATION)
            return
        await websocket.accept()
        state = websocket.app.state
        await Talk(websocket, tab, state.client, set(scenes), state.viewers, state.runs).serve()

    app = Starlette(routes=[
        Route("/", index),
        Route("/api/scenes", scene_list),
        Route("/scenes/{name}.png", scene_picture),
        Route("/runs/{key}/{name}", run_file),
        Route("/api/sessions", past_sessions),
        Route("/api/upload", upload, methods=["POST"]),
        Route("/login", login, methods=["GET", "POST"]),
        WebSocketRoute("/ws", talk),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ], lifespan=lifespan)
    if settings.login:
        app.add_middleware(RequireLogin, logins=logins)
    app.add_middleware(SecurityHeaders)
    return app


class Talk:
    """One WebSocket's conversation: messages from the page in, the session's events out."""

    def __init__(self, websocket: WebSocket, tab: Tab, client: BusClient, scenes: set[str],
                 viewers: Viewers, runs: Runs):
        self.websocket, self.tab, self.client, self.scenes = websocket, tab, client, scenes
        self.viewers, self.runs = viewers, runs
        self.sending = asyncio.Lock()
        self.session: Session | None = None
        self.pump: asyncio.Task | None = None
        self.view: asyncio.Task | None = None
        self.scene_name = ""
        self.awaiting = False

    def known(self) -> set[str]:
        """The scenes this tab may name: the built-ins and its own uploads."""
        return self.scenes | set(self.tab.uploads)

    async def send(self, message: dict) -> None:
        async with self.sending:
            await self.websocket.send_json(message)

    async def serve(self) -> None:
        try:
            while True:
                data = await self.websocket.receive()
                if data["type"] == "websocket.disconnect":
                    return
                try:
                    if data.get("bytes") is not None:
                        message = protocol.parse_audio(data["bytes"], self.known())
                    else:
                        message = protocol.parse(data.get("text"), self.known())
                    wait = self.tab.talking.take()
                    if wait:
                        raise protocol.BadMessage(f"too fast: say it again in {wait:.0f} s")
                    await self.handle(message)
                except protocol.BadMessage as exc:
                    await self.send(protocol.error(str(exc), idle=self.session is None,
                                                   awaiting=self.awaiting))
        except WebSocketDisconnect:
            return
        finally:
            await self.end()

    async def handle(self, message: protocol.Instruct | protocol.Answer | protocol.Speak
                     | protocol.Stop) -> None:
        if isinstance(message, protocol.Stop):  # the dialog says what came of it
            if self.session is None:
                raise protocol.BadMessage("Nothing is running.")
            await asyncio.to_thread(self.session.stop)
            return
        spoken = isinstance(message, protocol.Speak)
        if isinstance(message, protocol.Answer) or (spoken and self.awaiting):
            if self.session is None or not self.awaiting:
                raise protocol.BadMessage("the robot asks nothing now: give an instruction")
            self.awaiting = False
            if spoken:
                self.session.answer(audio_wav=message.wav)
            else:
                self.session.answer(message.text)
            return
        if self.session is not None:
            raise protocol.BadMessage("the robot is still busy with the last instruction")
        key = (message.scene, message.execute)
        upload = self.tab.uploads.get(message.scene)
        self.scene_name = message.scene if upload is None else upload.name
        talk = self.tab.conversations.get(key)
        if talk is None:
            for old in self.tab.conversations.values():  # (the robot goes on to the next)
                await asyncio.to_thread(old.end)
            talk = Conversation(self.client, execute=message.execute,
                                scene=self.tab.uploads.get(message.scene, message.scene),
                                record=message.execute, prefix="web", sender=self.tab.sender)
            self.tab.conversations = {key: talk}  # a new scene or mode: a new conversation
        try:
            self.session = await asyncio.to_thread(
                talk.instruct, None if spoken else message.text,
                audio_wav=message.wav if spoken else None)
        except DialogUnavailable as exc:
            raise protocol.BadMessage(str(exc)) from None
        frames = self.viewers.watch(self.session.id)
        self.view = asyncio.create_task(self.frames(frames))
        self.pump = asyncio.create_task(self.events(self.session, message.execute))

    async def frames(self, frames: asyncio.Queue) -> None:
        """Send the live view's frames of this tab's session as they come (the latest ones:
        ``Viewers`` drops the oldest when this falls behind)."""
        with contextlib.suppress(WebSocketDisconnect, RuntimeError):
            while True:
                frame = await frames.get()
                async with self.sending:
                    await self.websocket.send_bytes(frame_message(frame))

    async def events(self, session: Session, execute: bool) -> None:
        try:
            async for event in session.aevents(within=SESSION_WAIT_S):
                if session.cell is not None and not isinstance(event, Finished):
                    self.viewers.follow(session.id, session.cell)  # its own cell's view only
                self.awaiting = isinstance(event, Question) or (
                    not isinstance(event, Finished) and event.awaiting_reply)
                if isinstance(event, Finished):
                    self.stop_view(session)
                await self.send(protocol.event_message(event, execute=execute))
                if event.wav:  # the robot's voice, to play
                    async with self.sending:
                        await self.websocket.send_bytes(b'{"type": "voice"}\n' + event.wav)
                if isinstance(event, Finished):
                    kept = await asyncio.to_thread(self.runs.keep, self.tab.browser, session.id,
                                                   self.client, event.result, session.link.token,
                                                   self.scene_name)
                    await self.send(kept)
        except (NoAnswer, DialogUnavailable) as exc:
            await self.send(protocol.error(str(exc)))
        except (WebSocketDisconnect, RuntimeError):
            pass  # the page went away
        except OSError as exc:
            await self.send(protocol.error(f"the session's files could not be kept: {exc}"))
        finally:
            self.awaiting = False
            self.stop_view(session)
            if self.session is session:
                self.session = None
            session.close()

    def stop_view(self, session: Session) -> None:
        self.viewers.forget(session.id)
        if self.view is not None:
            self.view.cancel()
            self.view = None

    async def end(self) -> None:
        if self.view is not None:
            self.view.cancel()
        if self.pump is not None:
            self.pump.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self.pump
        # the page is gone (it does not connect again): its robot goes on to the next in line
        conversations, self.tab.conversations = list(self.tab.conversations.values()), {}
        for talk in conversations:
            await asyncio.to_thread(talk.end)
