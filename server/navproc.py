"""The navigator process: the simulated robot and its ``Navigator`` in real time, talking to
the supervisor over the channel. Started by the supervisor (multiprocessing, spawn); if it
dies or hangs the supervisor notices within a second and kills it; the robot stops with it
(the simulated one lives in here; a real base has its own command timeout).

Each ``start`` begins a run: a rerun recording and ``run.json`` in the data folder, finished
with the run's outcome and figures (coverage and cross-track from the simulator's truth).
"""

from __future__ import annotations

import asyncio
import math
import os
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from server.channel import read_command, result_msg, run_msg, state_msg


@dataclass(frozen=True)
class NavProcConfig:
    field: str = "paper-sugar-beet"
    seed: int = 0
    corner: str = "S1"
    data: str = "runs"
    camera: tuple[int, int] = (480, 360)
    fps: float = 10.0
    jpeg_quality: int = 75
    direction: str | None = None
    rows: int | None = None
    record: bool = True
    rerun_grpc_port: int | None = None  # live rerun stream (None: off)
    rerun_host: str = "127.0.0.1"


def annotate(rgb: np.ndarray, det, state) -> np.ndarray:
    """The camera frame with the mask, the row line, the EOR line and the re-entry point."""
    from navigator.perception.overlay import draw_caption

    img = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    H, W = img.shape[:2]
    if det is not None and det.mask is not None:
        m = np.asarray(det.mask, np.float32)
        if m.max(initial=0) > 1.5:
            m = m / 255.0
        m = cv2.resize(m, (W, H), interpolation=cv2.INTER_LINEAR)
        tint = np.zeros_like(img)
        tint[..., 1] = 255
        tint[..., 2] = 255
        a = np.clip(m, 0, 1)[..., None] * 0.45
        img = (img * (1 - a) + tint * a).astype(np.uint8)
    p = state.perception
    if p.row_found and p.A is not None and p.P_r is not None:
        cv2.line(img, (int(p.A[0]), int(p.A[1])), (int(p.P_r[0]), H - 1), (40, 40, 255), 2, cv2.LINE_AA)
        cv2.circle(img, (int(p.A[0]), int(p.A[1])), 5, (0, 220, 255), -1, cv2.LINE_AA)
    if p.eor_y is not None:
        cv2.line(img, (0, int(p.eor_y)), (W - 1, int(p.eor_y)), (60, 220, 60), 2, cv2.LINE_AA)
    if p.reentry is not None and state.fsm_state in ("A", "B"):
        cv2.circle(img, (int(p.reentry[0]), int(p.reentry[1])), 7, (255, 120, 40), 2, cv2.LINE_AA)
    cv2.line(img, (W // 2, H - 12), (W // 2, H - 1), (255, 255, 255), 1)
    label = f"{state.mode.value}  {state.fsm_state or state.behaviour}  row {state.row_index + 1}"
    draw_caption(img, label)  # the same legible caption as `rownav detect --overlays`
    return img


META_EVERY_S = 5.0  # how often a run under way rewrites its run.json (duration, rows done)


class RunRecorder:
    """One run: the rerun recording, the states for its figures, and its run.json."""

    def __init__(self, store, field, cfg: NavProcConfig, live_stream=None) -> None:
        from navigator.record import RerunRecorder

        self.store = store
        self.id = store.new_id()
        self.folder = store.folder(self.id)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.path = self.folder / "run.rrd"
        self.started = time.time()
        self.field = field
        self.cfg = cfg
        self.rec = RerunRecorder(self.path, recording_id=f"run-{self.id}", field=field) if cfg.record else None
        self.live = RerunRecorder(None, field=field, stream=live_stream) if live_stream is not None else None
        self.log = {k: [] for k in ("t", "x", "y", "yaw", "behaviour", "fsm", "row")}
        self.t0: float | None = None
        store.write_meta(self.id, self.meta(outcome="running"))
        self._meta_written = time.monotonic()

    def meta(self, **extra) -> dict:
        return {
            "id": self.id,
            "start": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(self.started)),
            "field": self.cfg.field,
            "seed": self.cfg.seed,
            "duration_s": round(time.time() - self.started, 1),
            "rrd": str(self.path) if self.cfg.record else None,
            **extra,
        }

    def log_state(self, state, frame, det) -> None:
        if self.rec is not None:
            self.rec.log(state, frame, det)
        if self.live is not None:
            self.live.log(state, frame, det)
        pt = state.pose_true or state.pose
        for k, v in (("t", state.t), ("x", pt.x), ("y", pt.y), ("yaw", pt.yaw)):
            self.log[k].append(float(v))
        self.log["behaviour"].append(state.behaviour)
        self.log["fsm"].append(state.fsm_state or "")
        self.log["row"].append(state.row_index)
        if time.monotonic() - self._meta_written >= META_EVERY_S:  # the list shows a run under way growing
            self.store.write_meta(self.id, self.meta(outcome="running", rows_done=state.rows_done))
            self._meta_written = time.monotonic()

    def finish(self, state) -> dict:
        if self.rec is not None:
            self.rec.close()
        figures = {}
        try:
            figures = self.figures(state)
        except Exception as exc:  # the figures are a report, never a reason to lose the run
            figures = {"figures_error": str(exc)}
        # a run that ends idle was stopped by someone (the cause says who); one still under way
        # when the navigator shuts down was interrupted; the other ends are the final mode
        from navigator.messages import Mode

        outcome, cause = state.mode.value, state.cause
        if state.mode is Mode.IDLE:
            outcome = "stopped"
        elif state.mode in (Mode.AUTO, Mode.PAUSED, Mode.MANUAL):
            outcome, cause = "interrupted", f"the supervisor shut down during the run ({state.mode.value})"
        meta = self.meta(outcome=outcome, cause=cause, rows_done=state.rows_done, **figures)
        self.store.write_meta(self.id, meta)
        return meta

    def figures(self, state) -> dict:
        from navigator.trial import evaluate_corner

        rec = {"log": self.log, "switches": [], "robot_length": 0.526, "c_distance": 1.0}
        ev = evaluate_corner(rec, self.field)
        cov = ev["coverage"]
        xte = ev["xte"]
        return {
            "coverage_pct": round(cov["coverage_pct"], 1),
            "rows_traversed": cov["rows_traversed"],
            "rows_total": cov["rows_total"],
            "xte_median_cm": round(100 * float(np.median(xte)), 2) if xte.size else None,
            "heading_median_deg": round(math.degrees(float(np.median(ev["heading"]))), 2) if xte.size else None,
            "switches": sum(
                1 for b0, b1 in zip(self.log["behaviour"], self.log["behaviour"][1:]) if b0 != "row_switching" and b1 == "row_switching"
            ),
        }


def navigator_main(conn, cfg: NavProcConfig) -> None:
    """Entry point of the navigator process. Its life is the supervisor's: Ctrl-C or SIGTERM to
    the process group is left to the supervisor, which asks for a shutdown (the run under way is
    recorded as interrupted) and kills after 3 s; if the supervisor dies, the channel closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    cv2.setNumThreads(1)
    try:
        asyncio.run(_serve(conn, cfg))
    except (KeyboardInterrupt, BrokenPipeError, EOFError):
        pass


async def _serve(conn, cfg: NavProcConfig) -> None:
    from navigator.behaviour.field import FieldNavigationConfig
    from navigator.messages import Mode, Start
    from navigator.robot.robot import sim_robot
    from navigator.robot.sim.field import load_field_config
    from navigator.robot.sim.render import default_intrinsics
    from navigator.robot.sim.world import SimWorld
    from navigator.runtime import Navigator, NavigatorConfig
    from navigator.trial import corner_start
    from server.runs import RunStore

    field_cfg = load_field_config(cfg.field)
    world = SimWorld.create(field_cfg, seed=cfg.seed, intrinsics=default_intrinsics(*cfg.camera))
    world.robot.pose = corner_start(world.field, cfg.corner)
    ncfg = NavigatorConfig(
        period=1.0 / cfg.fps,
        always_capture=True,
        navigation=FieldNavigationConfig(initial_turn=cfg.direction or "auto", rows=cfg.rows),
    )
    nav = Navigator(sim_robot(world), ncfg)
    _ = nav.detector  # load the network before the first step, not inside it
    store = RunStore(Path(cfg.data))
    live_stream = None
    if cfg.rerun_grpc_port:
        try:
            import rerun as rr

            from navigator.record import blueprint

            live_stream = rr.RecordingStream("rownav", recording_id="live")
            live_stream.set_sinks(rr.GrpcServerSink(bind_ip=cfg.rerun_host, port=cfg.rerun_grpc_port), default_blueprint=blueprint())
        except Exception as exc:  # the live view is optional; the run goes on without it
            nav.note(f"live rerun stream unavailable: {exc}")
            live_stream = None
    conn.send({"kind": "hello", "pid": os.getpid(), "field": field_cfg.model_dump(), "seed": cfg.seed, "camera": list(cfg.camera)})
    run: RunRecorder | None = None
    period = ncfg.period
    next_t = time.monotonic()
    fps_t, fps_n, fps = time.monotonic(), 0, 0.0
    while True:
        while conn.poll():
            msg = conn.recv()
            if msg.get("kind") == "shutdown":
                if run is not None and nav.state is not None:
                    run.finish(nav.state)
                return
            if msg.get("kind") == "command":
                mid, cmd = read_command(msg)
                fresh = isinstance(cmd, Start) and nav.mode not in (Mode.AUTO, Mode.PAUSED, Mode.MANUAL, Mode.ESTOP)
                if fresh:
                    if run is not None and nav.state is not None:
                        conn.send(run_msg(run.finish(nav.state)))
                    run = RunRecorder(store, world.field, cfg, live_stream)
                result = nav.submit(cmd)
                if fresh and not result.accepted:
                    run = None
                conn.send(result_msg(mid, result))
        state = nav.step()
        if run is not None:
            run.log_state(state, nav.last_frame, nav.last_detection)
            if state.mode in (Mode.DONE, Mode.FAULT, Mode.IDLE, Mode.ESTOP):
                conn.send(run_msg(run.finish(state)))
                run = None
        jpeg = None
        if nav.last_frame is not None:
            ok, buf = cv2.imencode(
                ".jpg", annotate(nav.last_frame.rgb, nav.last_detection, state), [cv2.IMWRITE_JPEG_QUALITY, cfg.jpeg_quality]
            )
            jpeg = buf.tobytes() if ok else None
        fps_n += 1
        now = time.monotonic()
        if now - fps_t >= 1.0:
            fps, fps_t, fps_n = fps_n / (now - fps_t), now, 0
        conn.send(state_msg(state, time.time(), fps, str(run.path) if run is not None else None, jpeg))
        world.step(period)
        next_t += period
        delay = next_t - time.monotonic()
        if delay < -5 * period:
            next_t = time.monotonic()  # fell far behind: do not catch up in a burst
        await asyncio.sleep(max(0.0, delay))
