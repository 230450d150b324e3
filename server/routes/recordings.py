"""Past runs and their recordings: served only from inside the data folder."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse

from server import deps
from server.schemas import ErrorDetail

router = APIRouter()


@router.get("/api/recordings")
async def recordings(store: deps.StoreDep) -> list[dict]:
    return store.list()


@router.get(
    "/api/recordings/{run_id}",
    response_class=FileResponse,
    responses={
        200: {"content": {"application/octet-stream": {}}, "description": "the run's rerun recording (.rrd)"},
        404: {"model": ErrorDetail, "description": "no such recording"},
    },
)
async def recording(run_id: str, store: deps.StoreDep):
    path = store.recording(run_id)
    if path is None:
        raise HTTPException(status_code=404, detail="no such recording")
    return FileResponse(path, media_type="application/octet-stream", filename=f"rownav-{run_id}.rrd")
