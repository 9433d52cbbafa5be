"""Typed dependencies: settings, the plan store, the busy poll, authentication."""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, HTTPException, Request, WebSocket, status

from vplus_bridge.api.busypoll import BusyPoll
from vplus_bridge.settings import Settings
from vplus_bridge.storage import PlanStore


# async: FastAPI runs plain-def dependencies in its thread pool, a hop each for a lookup
async def get_app_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_store(request: Request) -> PlanStore:
    return request.app.state.store


async def get_busy_poll(request: Request) -> BusyPoll:
    return request.app.state.busy_poll


SettingsDep = Annotated[Settings, Depends(get_app_settings)]
StoreDep = Annotated[PlanStore, Depends(get_store)]
BusyPollDep = Annotated[BusyPoll, Depends(get_busy_poll)]


def token_ok(settings: Settings, authorization: str | None) -> bool:
    """Constant-time check of ``Authorization: Bearer <token>``; always true without a token."""
    if settings.api_token is None:
        return True
    expected = ("Bearer " + settings.api_token.get_secret_value()).encode()
    given = (authorization or "").encode()
    return hmac.compare_digest(given, expected)


async def require_token(request: Request, settings: SettingsDep) -> None:
    if not token_ok(settings, request.headers.get("authorization")):
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            detail="missing or wrong bearer token",
            headers={"WWW-Authenticate": "Bearer"},
        )


def websocket_token_ok(websocket: WebSocket) -> bool:
    settings: Settings = websocket.app.state.settings
    return token_ok(settings, websocket.headers.get("authorization"))
