"""Past runs and their recordings: served only from inside the data folder."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse

from server import deps

router = APIRouter()


@router.get("/api/recordings")
async def recordings(store: deps.StoreDep) -> list[dict]:
    return store.list()


@router.get("/api/recordings/{run_id}")
async def recording(run_id: str, store: deps.StoreDep):
    path = store.recording(run_id)
    if path is None:
        raise HTTPException(status_code=404, detail="no such recording")
    return FileResponse(path, media_type="application/octet-stream", filename=f"rownav-{run_id}.rrd")
