"""The bridge application: ``create_app(settings=None)`` joins the routers in one place."""

from __future__ import annotations

import gc
import json
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import APIRouter, Depends, FastAPI
from fastapi.concurrency import run_in_threadpool

from vplus_bridge import __version__
from vplus_bridge.api import errors
from vplus_bridge.api.activity import ActivityMiddleware, Listener
from vplus_bridge.api.busypoll import BusyPoll
from vplus_bridge.api.deps import require_token
from vplus_bridge.api.idlespin import IdleSpinError, IdleSpinners
from vplus_bridge.api.limits import BodySizeLimit
from vplus_bridge.api.routers import cells, health, plans, streams
from vplus_bridge.api.timing import ServerTiming
from vplus_bridge.settings import Settings, get_settings
from vplus_bridge.storage import PlanStore

log = logging.getLogger("vplus_bridge")


def load_cells_file(store: PlanStore, path: Path) -> None:
    """Cells from the settings file: a JSON object ``{cell_id: CellConfig, ...}``."""
    from datetime import UTC, datetime

    from vplus_bridge.api.schemas import CellConfig

    data = json.loads(Path(path).read_text())
    for cell_id, config in data.items():
        store.put_cell(
            cell_id, CellConfig.model_validate(config).model_dump(mode="json"), datetime.now(UTC).isoformat()
        )


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the service; ``settings`` default to the environment (``VPLUS_BRIDGE_*``)."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # Start-up objects never become garbage: keep them out of the collector's full scans,
        # which otherwise put tens of milliseconds on a request now and then.
        from vplus_bridge.core.planner import warm_up

        await run_in_threadpool(warm_up)  # the numba kernels, before the first request
        gc.freeze()
        spinners: IdleSpinners = app.state.idle_spinners
        if settings.idle_spin_s > 0:
            try:
                spinners.start()
            except IdleSpinError as err:
                if "idle_spin_s" in settings.model_fields_set:
                    raise  # asked for explicitly: the start-up fails with the reason
                log.warning("idle spinners off: %s", err)
        try:
            yield
        finally:
            spinners.stop()
            await app.state.busy_poll.stop()
            app.state.store.checkpoint()  # the store outlives a lifespan (tests rerun it)

    app = FastAPI(
        title="vplus-bridge",
        version=__version__,
        description="Active damping of oscillating deformable linear objects: plans, V+ programs, RX130 setpoints.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.store = PlanStore(settings.database_path)
    app.state.busy_poll = BusyPoll(settings.busy_poll_s)
    app.state.idle_spinners = IdleSpinners(settings.idle_spin_s)
    if settings.cells_file is not None:
        load_cells_file(app.state.store, settings.cells_file)
    errors.install(app)
    app.include_router(health.router)
    v1 = APIRouter(dependencies=[Depends(require_token)])
    v1.include_router(plans.router)
    v1.include_router(cells.router)
    app.include_router(v1)
    app.include_router(streams.router)  # authenticates in its handshake
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(ServerTiming)
    listeners: list[Listener] = []
    if settings.busy_poll_s > 0:
        listeners.append(app.state.busy_poll)
    if settings.idle_spin_s > 0:
        listeners.append(app.state.idle_spinners)  # no-op while the spinners are not started
    if listeners:
        app.add_middleware(ActivityMiddleware, listeners=listeners)
    return app
