"""``/v1/cells``: configured robot cells, and the damping skill run against one."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from fastapi import APIRouter, HTTPException, Path, Response, status

from vplus_bridge.api.deps import BusyPollDep, SettingsDep, StoreDep
from vplus_bridge.api.fastjson import FastJSONRoute
from vplus_bridge.api.offload import in_pool
from vplus_bridge.api.schemas import CellConfig, DampOverrides
from vplus_bridge.cell.client import ControllerError, EmulatorClient
from vplus_bridge.cell.skill import run_skill
from vplus_bridge.core.errors import DampingError
from vplus_bridge.service import store_plan
from vplus_bridge.settings import Settings
from vplus_bridge.storage import PlanStore
from vplus_bridge.vplus.names import check_name

router = APIRouter(prefix="/v1/cells", tags=["cells"], route_class=FastJSONRoute)
CellId = Path(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")


@router.put("/{cell_id}")
def put_cell(cell_id: str, body: CellConfig, store: StoreDep, response: Response) -> dict[str, Any]:
    """Create or replace a cell (201 when new)."""
    check_name(body.program_name)
    created = store.put_cell(cell_id, body.model_dump(mode="json"), datetime.now(UTC).isoformat())
    response.status_code = status.HTTP_201_CREATED if created else status.HTTP_200_OK
    return {"id": cell_id, **body.model_dump(mode="json")}


@router.get("")
def list_cells(store: StoreDep) -> list[dict[str, Any]]:
    return store.list_cells()


@router.get("/{cell_id}")
def get_cell(cell_id: str, store: StoreDep) -> dict[str, Any]:
    found = store.get_cell(cell_id)
    if found is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, detail=f"no cell {cell_id!r}")
    return {"id": cell_id, **found}


@router.delete("/{cell_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_cell(cell_id: str, store: StoreDep) -> Response:
    if not store.delete_cell(cell_id):
        raise HTTPException(status.HTTP_404_NOT_FOUND, detail=f"no cell {cell_id!r}")
    return Response(status_code=status.HTTP_204_NO_CONTENT)


def _damp(
    cell_id: str, config: CellConfig, overrides: DampOverrides, settings: Settings, store: PlanStore
) -> dict[str, Any]:
    template = config.model_dump(
        mode="json", exclude={"controller_url", "controller_kind", "settle_s", "max_window_s", "rate_hz"}
    )
    template.update({k: v for k, v in overrides.model_dump().items() if v is not None})
    with EmulatorClient(config.controller_url) as client:
        result = run_skill(client, template, settings, config.settle_s, config.max_window_s, config.rate_hz)
    planned = result.planned
    store_plan(store, planned, {"cell": cell_id, **template})
    return {
        "cell_id": cell_id,
        "plan_id": planned.plan_id,
        "estimate": planned.response["estimate"],
        "motion": planned.response["motion"],
        "vplus": planned.response["vplus"],
        "joint_setpoints": planned.response["joint_setpoints"],
        "after": result.after,
        "phases": result.phases,
        "replies": result.replies,
        "warnings": planned.response["warnings"],
    }


@router.post("/{cell_id}/damp")
async def damp(
    cell_id: str,
    settings: SettingsDep,
    store: StoreDep,
    poll: BusyPollDep,
    overrides: DampOverrides | None = None,
) -> dict[str, Any]:
    """Run the damping skill on the cell now (right after a robot motion)."""
    found = store.get_cell(cell_id)
    if found is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, detail=f"no cell {cell_id!r}")
    config = CellConfig.model_validate(found)
    try:
        return await in_pool(poll, _damp, cell_id, config, overrides or DampOverrides(), settings, store)
    except ControllerError as err:
        raise HTTPException(
            status.HTTP_502_BAD_GATEWAY, detail=f"controller error during {err.phase}: {err.reason}"
        ) from err
    except DampingError:
        raise
