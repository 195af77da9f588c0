"""The web page: a front end on the conversation API (``common.conversation``) beside the
command line, served by ``specrepair web`` (docs/web.md).

- ``settings``: what the server is told (where it listens, which stack it talks to), checked;
- ``protocol``: the messages between the page and the server over the WebSocket, pure;
- ``pictures``: each built-in scene's picture, rendered once and kept;
- ``app``: the Starlette app, made by one factory (``create_app``) from the settings;
- ``static/``: the page itself (HTML, CSS, one ES module; no build step, nothing from a CDN).
"""
