"""Past runs and their recordings: served only from inside the data folder."""

from __future__ import annotations

from fastapi import APIRouter, Depends, HTTPException
from fastapi.responses import FileResponse, StreamingResponse

from server import deps
from server.schemas import ErrorDetail, ValidationErrorBody

router = APIRouter()


@router.get("/api/recordings")
async def recordings(store: deps.StoreDep) -> list[dict]:
    """Past runs and replays, newest first: outcome and cause, figures, the recording's URL and size."""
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
    """The recording as it is now: a run under way keeps writing its file, so exactly the bytes
    there when asked are sent (a file that grew between its size and its reading broke the
    response's Content-Length)."""
    path = store.recording(run_id)
    if path is None:
        raise HTTPException(status_code=404, detail="no such recording")
    size = path.stat().st_size

    def snapshot():
        left = size
        with path.open("rb") as f:
            while left > 0:
                chunk = f.read(min(left, 1 << 20))
                if not chunk:
                    return
                left -= len(chunk)
                yield chunk

    headers = {"Content-Length": str(size), "Content-Disposition": f'attachment; filename="rownav-{run_id}.rrd"'}
    return StreamingResponse(snapshot(), media_type="application/octet-stream", headers=headers)


@router.get("/runs/{run_id}", include_in_schema=False)
async def run_page(run_id: str, store: deps.StoreDep) -> FileResponse:
    """The review page of one run (it reads /api/runs/{run_id})."""
    if store.folder(run_id) is None:
        raise HTTPException(status_code=404, detail="no such run")
    return FileResponse(deps.WEB / "run.html", media_type="text/html", headers={"Cache-Control": "no-store"})


@router.get("/api/runs/{run_id}", responses={404: {"model": ErrorDetail, "description": "no such run"}})
async def get_run(run_id: str, store: deps.StoreDep) -> dict:
    """A run's summary, events, interventions and warnings, with its track, plotted errors and field map."""
    run = store.run(run_id)
    if run is None:
        raise HTTPException(status_code=404, detail="no such run")
    return run


@router.get(
    "/api/runs/{run_id}/alerts/{alert_id}.jpg",
    response_class=FileResponse,
    responses={
        200: {"content": {"image/jpeg": {}}, "description": "the camera frame the alert was raised on"},
        404: {"model": ErrorDetail, "description": "no such run or alert frame"},
    },
)
async def alert_frame(run_id: str, alert_id: int, store: deps.StoreDep):
    """The camera frame (annotated) an alert of a run was raised on."""
    folder = store.folder(run_id)
    path = folder / "alerts" / f"{alert_id}.jpg" if folder is not None else None
    if path is None or not path.is_file():
        raise HTTPException(status_code=404, detail="no such alert frame")
    return FileResponse(path, media_type="image/jpeg")


@router.delete(
    "/api/runs/{run_id}",
    dependencies=[Depends(deps.authorised)],
    responses={
        401: {"model": ErrorDetail, "description": "missing or wrong token"},
        404: {"model": ErrorDetail, "description": "no such run"},
        409: {"model": ErrorDetail, "description": "the run is under way"},
        422: {"model": ValidationErrorBody, "description": "an invalid header"},
    },
)
async def delete_run(run_id: str, store: deps.StoreDep, sup: deps.SupervisorDep) -> dict:
    """Delete a past run and its recording (the operator's token needed); never the run under way."""
    run = store.run(run_id)
    if run is None:
        raise HTTPException(status_code=404, detail="no such run")
    if run.get("outcome") == "running" or sup.snap.recording == run_id:
        raise HTTPException(status_code=409, detail="the run is under way: stop it first")
    store.delete(run_id)
    return {"deleted": run_id}
