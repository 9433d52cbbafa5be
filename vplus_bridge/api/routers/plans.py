"""``/v1/plans``: create, read, list plans; download the V+ program."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query, status
from fastapi.responses import Response

from vplus_bridge.api.deps import BusyPollDep, SettingsDep, StoreDep
from vplus_bridge.api.fastjson import FastJSONRoute
from vplus_bridge.api.offload import run_sized
from vplus_bridge.api.schemas import PlanList, PlanRequest, PlanResponse
from vplus_bridge.service import make_plan, store_plan
from vplus_bridge.settings import Settings
from vplus_bridge.storage import PlanStore

router = APIRouter(prefix="/v1/plans", tags=["plans"], route_class=FastJSONRoute)


@router.post("", status_code=status.HTTP_201_CREATED, response_model=PlanResponse)
async def create_plan(
    req: PlanRequest, settings: SettingsDep, store: StoreDep, poll: BusyPollDep
) -> Response:
    """Estimate the oscillation in the wrench window and plan one adjustment motion."""
    samples = req.wrench.sample_count() + (req.wrench_wide.sample_count() if req.wrench_wide else 0)
    text = await run_sized(samples, poll, _plan_and_store, req, settings, store)
    # the stored JSON text as it is: the body a stream's plan message carries, made once (its
    # fields are the response model's, which the tests hold it to)
    return Response(text, status_code=status.HTTP_201_CREATED, media_type="application/json")


def _plan_and_store(req: PlanRequest, settings: Settings, store: PlanStore) -> str:
    """The whole request in one go (inline or one worker-thread hop): plan, program, storage."""
    planned = make_plan(req, settings)
    store_plan(store, planned, req)
    return planned.response_json


@router.get("", response_model=PlanList)
async def list_plans(
    store: StoreDep,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> dict[str, Any]:
    total, items = store.list_plans(limit, offset)
    return {"total": total, "limit": limit, "offset": offset, "items": items}


@router.get("/{plan_id}", response_model=PlanResponse)
async def get_plan(plan_id: str, store: StoreDep) -> dict[str, Any]:
    found = store.get(plan_id)
    if found is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, detail=f"no plan {plan_id!r}")
    return found


@router.get(
    "/{plan_id}/program.v2", response_class=Response, responses={200: {"content": {"text/plain": {}}}}
)
async def get_program(plan_id: str, store: StoreDep) -> Response:
    """The V+ program as a file (CR LF line ends)."""
    found = store.program(plan_id)
    if found is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, detail=f"no plan {plan_id!r}")
    name, text = found
    return Response(
        content=text.encode("ascii", errors="replace"),
        media_type="text/plain",
        headers={"Content-Disposition": f"attachment; filename={name}.v2"},
    )
