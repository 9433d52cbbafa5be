"""The boundary: domain errors become HTTP 422 naming the field and the reason."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from vplus_bridge.core.errors import DampingError


def domain_error_body(err: DampingError) -> dict[str, object]:
    loc = ["body", *err.field.split(".")]
    return {"detail": [{"loc": loc, "msg": err.reason, "type": "domain_error"}]}


def install(app: FastAPI) -> None:
    @app.exception_handler(DampingError)
    async def _domain(_: Request, err: DampingError) -> JSONResponse:
        return JSONResponse(domain_error_body(err), status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, err: StarletteHTTPException) -> Response:
        if err.status_code == 400 and "parsing the body" in str(err.detail):
            body = {
                "detail": [
                    {"loc": ["body"], "msg": "the body is not valid UTF-8 JSON", "type": "json_invalid"}
                ]
            }
            return JSONResponse(body, status_code=422)
        return await http_exception_handler(request, err)

    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, err: RequestValidationError) -> JSONResponse:
        detail = []
        for e in err.errors():
            item = {
                "loc": list(e.get("loc", ())),
                "msg": str(e.get("msg", "")),
                "type": str(e.get("type", "")),
            }
            detail.append(item)
        return JSONResponse({"detail": detail}, status_code=422)
