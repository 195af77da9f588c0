"""The page served as ``specrepair web`` serves it (uvicorn over ``create_app``), on a thread
of its own, for the browser tests and ``specrepair bench web``."""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Iterator

from services.web.app import create_app
from services.web.protocol import MAX_AUDIO_BYTES
from services.web.settings import WebSettings

# A WebSocket message is at most a recording of 30 s (what the page sends is checked again).
UVICORN_OPTIONS = {"log_level": "warning", "ws": "websockets-sansio",
                   "ws_max_size": MAX_AUDIO_BYTES}


def free_port() -> int:
    """A TCP port free on loopback now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@contextlib.contextmanager
def serving(settings: WebSettings, start_s: float = 180.0, bus=None) -> Iterator[str]:
    """Serve the page for ``settings`` (over ``bus``: ``create_app``'s) until the block ends;
    its URL. RuntimeError when it has not started within ``start_s`` (a local stack takes
    some seconds)."""
    import uvicorn

    tls = ({"ssl_certfile": settings.tls[0], "ssl_keyfile": settings.tls[1]}
           if settings.tls else {})
    server = uvicorn.Server(uvicorn.Config(create_app(settings, bus=bus), host=settings.host,
                                           port=settings.port, **UVICORN_OPTIONS, **tls))
    thread = threading.Thread(target=server.run, name="web page", daemon=True)
    thread.start()
    deadline = time.monotonic() + start_s
    try:
        while not server.started:
            if not thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError(f"the page did not start at {settings.url}")
            time.sleep(0.1)
        yield settings.url
    finally:
        server.should_exit = True
        thread.join(timeout=60)
