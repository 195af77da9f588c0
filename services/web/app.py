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
import secrets
from collections import OrderedDict
from collections.abc import AsyncIterator, Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from starlette.websockets import WebSocket, WebSocketDisconnect

from common.client import BusClient
from common.config import client_config
from common.conversation import (Conversation, DialogUnavailable, Finished, NoAnswer, Question,
                                 Session)
from common.credentials import WEB
from common.scene_words import summary
from common.scenes import builtin_scene_names, load_scene
from services.web import protocol
from services.web.pictures import Pictures
from services.web.settings import WebSettings

STATIC = Path(__file__).with_name("static")
COOKIE = "specrepair_browser"
MAX_TABS = 256  # the oldest tab is forgotten past this many
SESSION_WAIT_S = 900.0
CSP = ("default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; "
       "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'")
HEADERS = [(b"content-security-policy", CSP.encode()), (b"x-content-type-options", b"nosniff"),
           (b"referrer-policy", b"no-referrer")]
WS_POLICY_VIOLATION = 1008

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
                message["headers"] = [*message.get("headers", []), *HEADERS]
            await send(message)
        await self.app(scope, receive, with_headers)


@dataclass
class Tab:
    """One page load: whose browser it is, and its conversations (one per scene and mode)."""

    browser: str
    conversations: dict[tuple[str, bool], Conversation] = field(default_factory=dict)


def default_bus(settings: WebSettings) -> BusOpener:
    """The Zenoh side: a stack of its own (``local``), else a client of the running one."""
    if settings.local:
        @contextlib.contextmanager
        def local() -> AsyncIterator[BusClient]:
            from common.stack import local_stack

            with local_stack(environ=settings.environ) as stack, \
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

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        opened = opener()
        app.state.client = await asyncio.to_thread(opened.__enter__)
        try:
            yield
        finally:
            await asyncio.to_thread(opened.__exit__, None, None, None)

    async def index(request: Request) -> Response:
        browser = request.cookies.get(COOKIE) or secrets.token_urlsafe(32)
        tab_id = secrets.token_urlsafe(16)
        tabs[tab_id] = Tab(browser)
        while len(tabs) > MAX_TABS:
            tabs.popitem(last=False)
        response = HTMLResponse(page.replace("__TAB__", tab_id))
        response.headers["cache-control"] = "no-store"
        response.set_cookie(COOKIE, browser, httponly=True, samesite="strict", path="/")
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

    def owner_tab(websocket: WebSocket) -> Tab | None:
        """The tab this WebSocket is for, when its browser's cookie and origin are right."""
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
        await Talk(websocket, tab, websocket.app.state.client, set(scenes)).serve()

    app = Starlette(routes=[
        Route("/", index),
        Route("/api/scenes", scene_list),
        Route("/scenes/{name}.png", scene_picture),
        WebSocketRoute("/ws", talk),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ], lifespan=lifespan)
    app.add_middleware(SecurityHeaders)
    return app


class Talk:
    """One WebSocket's conversation: messages from the page in, the session's events out."""

    def __init__(self, websocket: WebSocket, tab: Tab, client: BusClient, scenes: set[str]):
        self.websocket, self.tab, self.client, self.scenes = websocket, tab, client, scenes
        self.sending = asyncio.Lock()
        self.session: Session | None = None
        self.pump: asyncio.Task | None = None
        self.awaiting = False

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
                    message = protocol.parse(data.get("text"), self.scenes)
                    await self.handle(message)
                except protocol.BadMessage as exc:
                    await self.send(protocol.error(str(exc), idle=self.session is None))
        except WebSocketDisconnect:
            return
        finally:
            await self.end()

    async def handle(self, message: protocol.Instruct | protocol.Answer) -> None:
        if isinstance(message, protocol.Answer):
            if self.session is None or not self.awaiting:
                raise protocol.BadMessage("the robot asks nothing now: give an instruction")
            self.awaiting = False
            self.session.answer(message.text)
            return
        if self.session is not None:
            raise protocol.BadMessage("the robot is still busy with the last instruction")
        key = (message.scene, message.execute)
        talk = self.tab.conversations.get(key)
        if talk is None:
            talk = Conversation(self.client, scene=message.scene, execute=message.execute,
                                prefix="web")
            self.tab.conversations = {key: talk}  # a new scene or mode: a new conversation
        try:
            self.session = await asyncio.to_thread(talk.instruct, message.text)
        except DialogUnavailable as exc:
            raise protocol.BadMessage(str(exc)) from None
        self.pump = asyncio.create_task(self.events(self.session, message.execute))

    async def events(self, session: Session, execute: bool) -> None:
        try:
            async for event in session.aevents(within=SESSION_WAIT_S):
                self.awaiting = isinstance(event, Question) or (
                    not isinstance(event, Finished) and event.awaiting_reply)
                await self.send(protocol.event_message(event, execute=execute))
        except (NoAnswer, DialogUnavailable) as exc:
            await self.send(protocol.error(str(exc)))
        except (WebSocketDisconnect, RuntimeError):
            pass  # the page went away
        finally:
            self.awaiting = False
            if self.session is session:
                self.session = None
            session.close()

    async def end(self) -> None:
        if self.pump is not None:
            self.pump.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self.pump
