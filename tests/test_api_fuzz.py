"""Random bad bodies never give a server error; schemathesis finds no 5xx on the OpenAPI spec."""

from __future__ import annotations

import json
from pathlib import Path

import schemathesis
from api_support import body, steel_window
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis.checks import not_a_server_error

from vplus_bridge.app import create_app
from vplus_bridge.settings import Settings

T, W = steel_window(seconds=0.8, rate=250.0)
GOOD = body(T, W)

json_leaf = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
)
json_any = st.recursive(
    json_leaf,
    lambda c: st.lists(c, max_size=6) | st.dictionaries(st.text(max_size=8), c, max_size=6),
    max_leaves=30,
)

PATHS = [
    ("workpiece",),
    ("workpiece", "length_m"),
    ("workpiece", "mass_kg"),
    ("model",),
    ("half_periods",),
    ("profile",),
    ("estimator",),
    ("wrench",),
    ("wrench", "samples"),
    ("wrench", "t0_s"),
    ("wrench", "sample_rate_hz"),
    ("geometry",),
    ("geometry", "beam_axis"),
    ("geometry", "deflection_axis"),
    ("sensor_filter",),
    ("earliest_start_s",),
    ("robot",),
    ("program_name",),
]

_APP_DIR = Path("/tmp") / "vplus-bridge-fuzz"
_APP_DIR.mkdir(exist_ok=True)
_CLIENT = TestClient(create_app(Settings(database_path=_APP_DIR / "fuzz.sqlite3")))


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(PATHS), value=json_any)
def test_random_bad_bodies_never_500(path: tuple[str, ...], value: object) -> None:
    req = json.loads(json.dumps(GOOD))
    node = req
    for key in path[:-1]:
        node = node.setdefault(key, {}) if isinstance(node.get(key), dict) or key not in node else node[key]
    node[path[-1]] = value
    r = _CLIENT.post("/v1/plans", content=json.dumps(req), headers={"content-type": "application/json"})
    assert r.status_code < 500, (path, value, r.text)
    assert r.status_code in (201, 413, 422), r.text


@settings(max_examples=60, deadline=None, derandomize=True)
@given(raw=st.binary(max_size=200) | st.text(max_size=200).map(str.encode))
def test_garbage_bytes_never_500(raw: bytes) -> None:
    r = _CLIENT.post("/v1/plans", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422


schema = schemathesis.openapi.from_asgi("/openapi.json", _CLIENT.app)


@schema.parametrize()
@settings(derandomize=True, max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
def test_openapi_no_server_errors(case: schemathesis.Case) -> None:
    case.call_and_validate(checks=[not_a_server_error])
