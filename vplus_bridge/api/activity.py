"""ASGI middleware telling listeners (busy poll, idle spinners) that the service is in use."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from starlette.types import ASGIApp, Message, Receive, Scope, Send


class Listener(Protocol):
    def touch(self) -> None:
        """Activity now (called on the event loop)."""


class ActivityMiddleware:
    """Touches every listener on each request start and each message in or out."""

    def __init__(self, app: ASGIApp, listeners: Sequence[Listener]) -> None:
        self.app = app
        self.listeners = tuple(listeners)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        listeners = self.listeners

        def touch() -> None:
            for listener in listeners:
                listener.touch()

        touch()

        async def touching_receive() -> Message:
            message = await receive()
            touch()
            return message

        async def touching_send(message: Message) -> None:
            await send(message)
            touch()

        await self.app(scope, touching_receive, touching_send)
