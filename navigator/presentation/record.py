"""Rerun recordings of a navigation run: camera image with the mask, TSM line, EOR line and
re-entry point; the mode and row-switch state as state timelines; errors and commands as
scalars; the field and the trajectories in 3D; a blueprint so that a recording opens laid out.

The recorder is a plain subscriber of the navigator (``log(state, frame, detection)``); the
navigator does not know whether anyone records. Images go in every ``image_every``-th frame
as JPEG (the mask as PNG) to keep a field's recording to a few tens of MB.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import cv2
import numpy as np

from navigator.core.messages import RowSwitchState
from navigator.presentation.palette import MODE_COLOURS, STATE_COLOURS, state_label
from navigator.robot.body import HEXMAN, RobotBody

log = logging.getLogger(__name__)


def rerun_cli() -> str | None:
    """The ``rerun`` command that came with the rerun-sdk package (beside this Python), or on PATH."""
    import shutil
    import sys

    beside = Path(sys.executable).parent / "rerun"
    return str(beside) if beside.is_file() else shutil.which("rerun")


def finalise_recording(rrd: Path, timeout: float = 300.0, continue_on_error: bool = False) -> bool:
    """Give a recording its footer (the chunk index that lets a viewer seek) by re-writing it
    through ``rerun rrd merge``, which keeps every chunk; the original is replaced only by a copy
    that verifies. Recordings are written without one: rerun keeps the footer's index in the
    writer's memory until the end (~700 B a chunk, ~100 chunks a second: a navigator grew
    ~7 MB/min). With ``continue_on_error`` it also mends a file whose writer was killed."""
    import subprocess

    cli = rerun_cli()
    if cli is None:
        log.warning("cannot finalise %s: the rerun command is not installed (it opens, without fast seeking)", rrd)
        return False
    fixed = rrd.with_name(rrd.name + ".final")
    cmd = [cli, "rrd", "merge", str(rrd), "-o", str(fixed)] + (["--continue-on-error"] if continue_on_error else [])
    try:
        subprocess.run(cmd, capture_output=True, timeout=timeout, check=True)
        subprocess.run([cli, "rrd", "verify", str(fixed)], capture_output=True, timeout=timeout, check=True)
    except (OSError, subprocess.SubprocessError) as exc:
        log.warning("could not finalise %s: %s", rrd, exc)
        fixed.unlink(missing_ok=True)
        return False
    fixed.replace(rrd)
    return True


def blueprint():
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="camera", name="camera"),
                rrb.Spatial2DView(origin="mask", name="skeleton mask"),
            ),
            rrb.Vertical(
                rrb.Spatial3DView(origin="world", name="field"),
                rrb.StateTimelineView(origin="/", contents=["fsm", "mode"], name="state"),
                rrb.TimeSeriesView(origin="errors", name="errors"),
                rrb.TimeSeriesView(origin="cmd", name="commands"),
                row_shares=[3, 1, 2, 2],
            ),
            column_shares=[2, 3],
        ),
        collapse_panels=True,
    )


def field_strips(field) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Row centre lines and the field's outline (headland and verge edges) as 3D strips."""
    c = field.config
    rows = []
    for i in field.sown_rows:
        x0, x1 = field.row_extent(i)
        xs = np.linspace(x0, x1, max(2, int((x1 - x0) / 0.25) + 1))
        rows.append(np.stack([xs, field.row_y(i, xs), np.zeros_like(xs)], axis=1))
    y0 = float(field.row_y(0, 0.0)) - c.verge - c.row_spacing / 2
    y1 = float(field.row_y(field.rows - 1, 0.0)) + c.verge + c.row_spacing / 2
    x0, x1 = -c.headland, c.row_length + c.headland
    outline = [
        np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0], [x0, y0, 0]]),
        np.array([[0, y0, 0], [0, y1, 0]]),
        np.array([[c.row_length, y0, 0], [c.row_length, y1, 0]]),
    ]
    return rows, outline


LOOKING_FOR_REENTRY = (RowSwitchState.A_EOR_DETECTED.value, RowSwitchState.B_EXIT_ROW.value)  # the states R is drawn in


class RerunRecorder:
    def __init__(
        self,
        path: str | Path | None,
        recording_id: str | None = None,
        image_every: int = 3,
        field=None,
        trajectory_every: int = 20,
        application_id: str = "rownav",
        stream=None,
        body: RobotBody = HEXMAN,
    ) -> None:
        import rerun as rr

        self.rr = rr
        self.rec = stream or rr.RecordingStream(application_id, recording_id=recording_id)
        self.path = Path(path) if path else None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # no footer while recording (its index grows in memory): ``close`` writes it
            self.rec.save(str(self.path), default_blueprint=blueprint(), write_footer=False)
        self.image_every = max(1, image_every)
        self.trajectory_every = max(2, trajectory_every)
        self._frames = 0
        self._step = 0
        self._last_fsm: str | None = "-"
        self._last_mode: str | None = None
        self._last_event: str | None = None
        self._alerts: dict = {}  # the alerts active at the last step, by id
        self._track: list[tuple[float, float]] = []
        self._chunk = 0
        self.body = body
        self._static(field)

    def _static(self, field) -> None:
        rr, rec = self.rr, self.rec
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        names = list(STATE_COLOURS)
        rec.log("fsm", rr.StateConfiguration(values=names, colors=[STATE_COLOURS[n] for n in names]), static=True)
        modes = list(MODE_COLOURS)
        rec.log("mode", rr.StateConfiguration(values=modes, colors=[MODE_COLOURS[n] for n in modes]), static=True)
        if field is not None:
            rows, outline = field_strips(field)
            rec.log("world/rows", rr.LineStrips3D(rows, colors=(60, 170, 60), radii=0.01), static=True)
            rec.log("world/outline", rr.LineStrips3D(outline, colors=(140, 110, 80), radii=0.01), static=True)
            plants = field.plant_positions()
            rec.log("world/plants", rr.Points3D(np.c_[plants, np.full(len(plants), 0.03)], colors=(40, 140, 40), radii=0.02), static=True)

    def log(self, state, frame=None, det=None, jpeg: bytes | None = None) -> None:
        """One step; ``jpeg``: the frame already encoded (the supervisor's annotated picture),
        logged as the camera image instead of encoding the frame again."""
        rr, rec = self.rr, self.rec
        rec.set_time("step", sequence=self._step)
        rec.set_time("sim_time", duration=float(state.t))
        self._step += 1
        fsm = state_label(state.fsm_state, state.behaviour)
        if fsm != self._last_fsm:
            rec.log("fsm", rr.StateChange(state=fsm))
            self._last_fsm = fsm
        mode = state.mode.value
        if mode != self._last_mode:
            rec.log("mode", rr.StateChange(state=mode))
            self._last_mode = mode
        if state.event != self._last_event:
            level = "WARN" if state.mode.value in ("fault", "estop") else "INFO"
            rec.log("events", rr.TextLog(state.event, level=level))
            self._last_event = state.event
        self._log_alerts(state, frame, det, jpeg)
        p = state.perception
        for name, value in (
            ("errors/dtheta_deg", p.dtheta_deg),
            ("errors/dL_px", p.dl_px),
            ("errors/similarity", p.similarity),
            ("errors/eor_distance_m", p.eor_distance_m),
        ):
            if value is not None and math.isfinite(value):
                rec.log(name, rr.Scalars(float(value)))
        rec.log("cmd/v", rr.Scalars(state.cmd.v))
        rec.log("cmd/w", rr.Scalars(state.cmd.w))
        pose = state.pose_true or state.pose
        self._track.append((pose.x, pose.y))
        rec.log(
            "world/robot",
            rr.Transform3D(translation=[pose.x, pose.y, 0.0], rotation=rr.RotationAxisAngle(axis=[0, 0, 1], radians=pose.yaw)),
        )
        if self._step == 1:
            half = [self.body.length / 2, self.body.width / 2, 0.2]
            body = rr.Boxes3D(centers=[[0, 0, 0.2]], half_sizes=[half], colors=(230, 120, 30))
            rec.log("world/robot/body", body, static=True)
        if len(self._track) >= self.trajectory_every:
            self._flush_track()
        if frame is not None:
            self._frames += 1
            if (self._frames - 1) % self.image_every == 0:
                self._log_frame(frame, det, state, jpeg)

    def _log_alerts(self, state, frame, det, jpeg) -> None:
        """Each alert at its time (raised, escalated, cleared), with the camera frame it was raised on."""
        rr, rec = self.rr, self.rec
        now = {a.id: a for a in state.alerts}
        for aid, a in now.items():
            before = self._alerts.get(aid)
            if before is None or before.severity is not a.severity:
                level = {"notice": "INFO", "warning": "WARN", "takeover_request": "ERROR"}[a.severity.value]
                rec.log("alerts", rr.TextLog(f"{a.severity.value}: {a.cause} ({a.kind.value})", level=level))
                if frame is not None:
                    self._log_frame(frame, det, state, jpeg)
        for aid, a in self._alerts.items():
            if aid not in now:
                rec.log("alerts", rr.TextLog(f"cleared: {a.cause} ({a.kind.value})", level="INFO"))
        self._alerts = now

    def _flush_track(self) -> None:
        rr = self.rr
        if len(self._track) < 2:
            return
        strip = np.c_[np.array(self._track), np.zeros(len(self._track))]
        self.rec.log(f"world/trajectory/{self._chunk:05d}", rr.LineStrips3D([strip], colors=(220, 60, 60), radii=0.012))
        self._chunk += 1
        self._track = self._track[-1:]

    def _log_frame(self, frame, det, state, jpeg: bytes | None) -> None:
        rr, rec = self.rr, self.rec
        if jpeg is None:
            ok, buf = cv2.imencode(".jpg", cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 80])
            jpeg = buf.tobytes() if ok else None
        if jpeg is not None:
            rec.log("camera/image", rr.EncodedImage(contents=jpeg, media_type="image/jpeg"))
        H, W = frame.rgb.shape[:2]
        p = state.perception  # the row the navigator trusts, in the image's pixels
        if p.row_found and p.top_x is not None and p.P_r is not None:
            rec.log("camera/tsm", rr.LineStrips2D([[[p.top_x, 0], [p.P_r[0], H - 1]]], colors=(255, 40, 40), radii=1.5))
            if p.A is not None:
                rec.log("camera/anchor", rr.Points2D([p.A], colors=(255, 220, 0), radii=4))
        else:
            rec.log("camera/tsm", rr.Clear(recursive=False))
            rec.log("camera/anchor", rr.Clear(recursive=False))
        if p.eor_y is not None:
            rec.log("camera/eor", rr.LineStrips2D([[[0, p.eor_y], [W - 1, p.eor_y]]], colors=(40, 220, 40), radii=1.5))
        else:
            rec.log("camera/eor", rr.Clear(recursive=False))
        r = state.perception.reentry
        if r is not None:
            rec.log("camera/reentry", rr.Points2D([r], colors=(60, 120, 255), radii=5, labels=["R"]))
        else:
            rec.log("camera/reentry", rr.Clear(recursive=False))
        if det is not None and det.mask is not None:
            m = np.clip(np.asarray(det.mask, np.float32) * (255.0 if det.mask.dtype != np.uint8 else 1.0), 0, 255).astype(np.uint8)
            ok, png = cv2.imencode(".png", m)
            if ok:
                rec.log("mask/image", rr.EncodedImage(contents=png.tobytes(), media_type="image/png"))
            if det.mask_line is not None and det.mask_line.found:
                ml = det.mask_line
                rec.log("mask/tsm", rr.LineStrips2D([[[ml.top_x, 0], [ml.bottom_x, m.shape[0] - 1]]], colors=(255, 40, 40), radii=0.8))

    def close(self) -> bool:
        """Flush and close; a file recording is then finalised with its footer (True once it has one)."""
        self._flush_track()
        self.rec.flush()
        self.rec.disconnect()
        return self.path is not None and self.path.exists() and finalise_recording(self.path)


def camera_overlay(state, det):
    """What the camera stream shows: the mask and the row, EOR and R the navigator trusts."""
    from navigator.perception.overlay import Overlay

    p = state.perception
    row = p.row_found and p.top_x is not None and p.P_r is not None
    return Overlay(
        mask=det.mask if det is not None else None,
        row=(p.top_x, p.P_r[0]) if row else None,
        anchor=tuple(p.A) if row and p.A is not None else None,
        eor_y=p.eor_y,
        reentry=tuple(p.reentry) if p.reentry is not None and state.fsm_state in LOOKING_FOR_REENTRY else None,
        caption=f"{state.mode.value}  {state.fsm_state or state.behaviour.value}  row {state.row_index + 1}",
        centre_mark=True,
    )


def encode_frame(rgb: np.ndarray, det, state, quality: int) -> bytes | None:
    """The annotated camera frame as JPEG: encoded once per step, for every viewer and recording."""
    from navigator.perception.overlay import draw_overlay

    pic = cv2.cvtColor(draw_overlay(rgb, camera_overlay(state, det)), cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".jpg", pic, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return buf.tobytes() if ok else None
