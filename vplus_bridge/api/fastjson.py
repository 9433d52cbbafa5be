"""JSON request bodies parsed by pydantic-core instead of the standard library.

A 2 s wrench window is 12 000 numbers; ``json.loads`` takes about 1.5 ms for it here,
``pydantic_core.from_json`` (the Rust parser pydantic already ships) about 0.5 ms. FastAPI asks
the request for ``await request.json()``; this route class hands it a request whose ``json()``
uses the faster parser, and everything else (validation, the 422 bodies, OpenAPI) stays
FastAPI's. A parse error is raised as ``json.JSONDecodeError``, so FastAPI reports it as usual.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Coroutine
from typing import Any

import pydantic_core
from fastapi import Request, Response
from fastapi.routing import APIRoute

_UNSET = object()


class FastJSONRequest(Request):
    _parsed: Any = _UNSET

    async def json(self) -> Any:
        if self._parsed is _UNSET:
            body = await self.body()
            try:
                self._parsed = pydantic_core.from_json(body)
            except ValueError as err:
                raise json.JSONDecodeError(str(err), body.decode("utf-8", "replace"), 0) from err
        return self._parsed


class FastJSONRoute(APIRoute):
    """An ``APIRoute`` whose handler parses JSON bodies with :class:`FastJSONRequest`."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def fast_json_handler(request: Request) -> Response:
            return await handler(FastJSONRequest(request.scope, request.receive))

        return fast_json_handler
