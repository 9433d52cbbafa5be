"""ASGI middleware adding ``Server-Timing: app;dur=<ms>`` to every HTTP response.

The duration runs from the request's arrival at the application (headers parsed) to the start
of its response: body reception, validation, planning and storage, without the client's and
the network's share. Browsers' developer tools and the speed benchmark read it.
"""

from __future__ import annotations

import time

from starlette.types import ASGIApp, Message, Receive, Scope, Send


class ServerTiming:
    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()

        async def timed_send(message: Message) -> None:
            if message["type"] == "http.response.start":
                ms = (time.perf_counter() - start) * 1e3
                headers = [*message.get("headers", []), (b"server-timing", f"app;dur={ms:.3f}".encode())]
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, timed_send)
