"""The navigator process: the robot (simulated here, or a ROS 2 robot over DDS) and its
``Navigator`` in real time, talking to the supervisor over the channel. Started by the
supervisor (multiprocessing, spawn); if it dies or hangs the supervisor notices within a
second and kills it; the robot stops with it (the simulated one lives in here; for a ROS 2
robot the supervisor publishes zero velocity itself, and the base has its own watchdog).

Each ``start`` begins a run: a rerun recording and ``run.json`` in the data folder, finished
with the run's outcome and figures (coverage and cross-track from the simulator's truth).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import math
import os
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from navigator.presentation.record import encode_frame
from server.channel import read_command, result_msg, run_msg, state_msg
from server.ledger import FieldLedger
from server.runs import recording_url


@dataclass(frozen=True)
class NavProcConfig:
    """What the navigator process is started with: the one copy of a served run's settings."""

    field: str = "paper-sugar-beet"
    seed: int = 0
    corner: str = "S1"
    data: str = "runs"
    camera: tuple[int, int] = (480, 360)
    fps: float = 10.0
    jpeg_quality: int = 75
    direction: str | None = None  # the serve command's job: the first turn, the rows, the in-row speed
    rows: int | None = None
    speed: float | None = None
    record: bool = True
    rerun_grpc_port: int | None = None  # live rerun stream (None: off)
    rerun_host: str = "127.0.0.1"
    look: str = "stylised"  # the simulated camera's look: stylised, or real (photo-textured)
    robot: str = "sim"  # the robot's kind (navigator.robot.kinds)
    robot_module: str | None = None  # the module that registers a kind not built in (imported in this process)
    robot_options: dict = dataclasses.field(default_factory=dict)  # the kind's own options (a ROS 2 profile, faults)

    def robot_kind(self):
        from navigator.robot.kinds import robot_kind

        return robot_kind(self.robot, self.robot_module)


LIVE_MEMORY_LIMIT = "64MiB"  # what the live rerun server keeps for late viewers (rerun's default, 1 GiB, grew the navigator ~12 MB/min)
INTERVENTIONS = ("takeover", "release", "pause", "resume", "estop", "estop_reset", "stop")  # an operator's acts a run keeps
EVENTS_KEPT = 2000  # a run's summary keeps its last events and warnings
REVIEW_POINTS = 4000  # the most samples of track and errors the review page gets
META_EVERY_S = 5.0  # how often a run under way rewrites its run.json (duration, rows done)


class RunRecorder:
    """One run: the rerun recording, the states for its figures, and its run.json."""

    def __init__(self, store, field, cfg: NavProcConfig, robot, c_distance: float, live_stream=None, job=None) -> None:
        from navigator.evaluate.trial import new_track_log
        from navigator.presentation.record import RerunRecorder
        from navigator.robot.body import RobotBody

        self.store = store
        self.id = store.new_id()
        self.folder = store.folder(self.id)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.path = self.folder / "run.rrd"
        self.started = time.time()
        self.field = field
        self.cfg = cfg
        self.robot_length, self.c_distance = robot.length, c_distance
        body = RobotBody(robot.length, robot.width)
        self.rec = RerunRecorder(self.path, recording_id=f"run-{self.id}", field=field, body=body) if cfg.record else None
        self.live = RerunRecorder(None, field=field, stream=live_stream, body=body) if live_stream is not None else None
        self.log = new_track_log()
        self.series: dict[str, list] = {"t": [], "dtheta_deg": [], "dl_px": [], "w": []}  # what the review page plots
        self.events: list[dict] = []
        self.warnings: list[dict] = []
        self.interventions: list[dict] = []
        self.alert_ids: set[int] = set()  # the alerts seen so far (their thumbnails written)
        self._last_event: str | None = None
        self._last_warning: str | None = None
        self.damaged: set | None = None  # plants crushed, where the simulator knows (set by the link)
        self.damaged_before = 0
        self.latencies: list[float] = []  # ms, camera stamp to command on the wire (a robot on the wire)
        self._latency_frame: int | None = None
        self.t0: float | None = None
        self.job = job  # the start's job (navigator.core.job.FieldJob), None without one
        self.ledger = FieldLedger(store, self.id, job)
        store.write_meta(self.id, self.meta(outcome="running"))
        self._meta_written = time.monotonic()

    def meta(self, **extra) -> dict:
        return {
            "id": self.id,
            "start": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(self.started)),
            "field": self.cfg.field if self.field is not None else None,
            "robot": self.cfg.robot,
            "seed": self.cfg.seed,
            "duration_s": round(time.time() - self.started, 1),
            "rrd": recording_url(self.id) if self.cfg.record else None,
            **self.ledger.meta(),
            **extra,
        }

    def log_state(self, state, frame, det, jpeg: bytes | None) -> None:
        if self.rec is not None:
            self.rec.log(state, frame, det, jpeg)
        if self.live is not None:
            self.live.log(state, frame, det, jpeg)
        pt = state.pose_true or state.pose
        for k, v in (("t", state.t), ("x", pt.x), ("y", pt.y), ("yaw", pt.yaw)):
            self.log[k].append(float(v))
        self.log["behaviour"].append(state.behaviour.value)
        self.log["fsm"].append(state.fsm_state or "")
        self.log["row"].append(state.row_index)
        p = state.perception
        for k, v in (("t", state.t), ("dtheta_deg", p.dtheta_deg), ("dl_px", p.dl_px), ("w", state.cmd.w)):
            self.series[k].append(None if v is None or not math.isfinite(v) else round(float(v), 4))
        if state.event and state.event != self._last_event:
            self._last_event = state.event
            self.events.append({"t": round(state.t, 2), "event": state.event, "mode": state.mode.value})
            del self.events[:-EVENTS_KEPT]
        if state.warning and state.warning != self._last_warning:
            self.warnings.append({"t": round(state.t, 2), "warning": state.warning})
            del self.warnings[:-EVENTS_KEPT]
        self._last_warning = state.warning
        self._thumbnails(state, jpeg)
        if state.latency_ms is not None and state.frame is not None and state.frame != self._latency_frame:
            self.latencies.append(state.latency_ms)  # once per frame steered on
            self._latency_frame = state.frame
        if time.monotonic() - self._meta_written >= META_EVERY_S:  # the list shows a run under way growing
            self.store.write_meta(self.id, self.meta(outcome="running", rows_done=state.rows_done, **self.ledger.progress(state)))
            self._meta_written = time.monotonic()

    def _thumbnails(self, state, jpeg: bytes | None) -> None:
        """The camera frame of each new alert, for the review page's list (``alerts/ID.jpg``)."""
        for a in state.alerts:
            if a.id not in self.alert_ids:
                self.alert_ids.add(a.id)
                if jpeg is not None:
                    (self.folder / "alerts").mkdir(exist_ok=True)
                    (self.folder / "alerts" / f"{a.id}.jpg").write_bytes(jpeg)

    def discard(self) -> None:
        """A start refused: the run never was (its folder goes)."""
        if self.rec is not None:
            with contextlib.suppress(Exception):
                self.rec.close()
        self.rec = self.live = None  # the live stream is the process's: left open
        self.store.delete(self.id)

    def note_intervention(self, kind: str, by: str, t: float | None) -> None:
        """An operator's act on the run (takeover, release, pause, resume, e-stop, stop)."""
        wall = time.strftime("%Y-%m-%dT%H:%M:%S")
        self.interventions.append({"t": None if t is None else round(t, 2), "wall": wall, "kind": kind, "by": by})

    def review(self, skipped_rows: list[int] | None) -> dict:
        """What the review page draws beyond the summary: the track, the plotted errors and the
        field, thinned to at most REVIEW_POINTS samples."""
        from navigator.presentation.palette import field_map

        n = len(self.log["t"])
        k = max(1, math.ceil(n / REVIEW_POINTS))
        track = [[round(x, 3), round(y, 3)] for x, y in zip(self.log["x"][::k], self.log["y"][::k])]
        field = field_map(self.field) if self.field is not None else None
        rows_done = None
        if field is not None and skipped_rows is not None:
            rows_done = [i not in set(skipped_rows) for i in field["row_ids"]]
        return {
            "track": track,
            "track_t": [round(t, 2) for t in self.log["t"][::k]],
            "series": {key: v[::k] for key, v in self.series.items()},
            "field": field,
            "rows_done": rows_done,
        }

    def end(self, state, alerts: list | None = None) -> dict:
        """The run's end: its outcome written at once (the recording is closed and the figures
        computed after, by ``with_figures``: a run cut off meanwhile still says how it ended)."""
        # a run that ends idle was stopped by someone (the cause says who); one still under way
        # when the navigator shuts down was interrupted; the other ends are the final mode
        from navigator.core.messages import Mode

        outcome, cause = state.mode.value, state.cause
        if state.mode is Mode.IDLE:
            outcome = "stopped"
        elif state.mode in (Mode.AUTO, Mode.PAUSED, Mode.MANUAL):
            outcome, cause = "interrupted", f"the supervisor shut down during the run ({state.mode.value})"
        extra = {}
        if self.latencies:
            extra["latency_median_ms"] = round(float(np.median(self.latencies)), 1)
            extra["latency_p95_ms"] = round(float(np.percentile(self.latencies, 95)), 1)
        if self.damaged is not None:
            extra["crop_damage"] = len(self.damaged) - self.damaged_before
        meta = self.meta(outcome=outcome, cause=cause, rows_done=state.rows_done, **self.ledger.progress(state), **extra)
        alerts = [{**a, "thumbnail": (self.folder / "alerts" / f"{a['id']}.jpg").exists()} for a in alerts or []]
        meta.update(events=self.events, interventions=self.interventions, warnings=self.warnings, alerts=alerts)
        self.store.write_meta(self.id, meta)
        self.ledger.learn(meta)
        return meta

    def with_figures(self, meta: dict, state) -> dict:
        """The run's figures added to its summary: seconds for a long field, so never on the
        navigator's step (``NavigatorLink`` computes them on a thread)."""
        final = {}
        if self.rec is not None:
            final["recording_final"] = self.rec.close()  # flushing and finalising a long run's recording take a while too
            self.rec = None
        figures = {}
        try:
            figures = self.figures(state) if self.field is not None else {}
            figures.update(self.ledger.combined(figures))
        except Exception as exc:  # the figures are a report, never a reason to lose the run
            figures = {"figures_error": str(exc)}
        meta = {**meta, **final, **figures, **self.ledger.links()}
        with contextlib.suppress(Exception):  # the review's extra data never costs the run its summary
            self.store.write_review(self.id, self.review(figures.get("skipped_rows")))
        self.store.write_meta(self.id, meta)
        return meta

    def finish(self, state) -> dict:
        return self.with_figures(self.end(state), state)

    def figures(self, state) -> dict:
        from navigator.core.messages import Behaviour
        from navigator.evaluate.trial import evaluate_track

        switching = Behaviour.ROW_SWITCHING.value
        ev = evaluate_track(self.log, [], self.field, self.robot_length, self.c_distance)
        cov, xte = ev.coverage, ev.xte
        return {
            "coverage_pct": round(cov["coverage_pct"], 1),
            "rows_traversed": cov["rows_traversed"],
            "rows_total": cov["rows_total"],
            "xte_median_cm": round(100 * float(np.median(xte)), 2) if xte.size else None,
            "heading_median_deg": round(math.degrees(float(np.median(ev.heading))), 2) if xte.size else None,
            "skipped_rows": cov["skipped_rows"],
            "switches": sum(1 for b0, b1 in zip(self.log["behaviour"], self.log["behaviour"][1:]) if b0 != switching and b1 == switching),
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


class NavigatorLink:
    """The navigator's side of the channel: commands in before each step, the state, the
    annotated frame and the run's end out after it."""

    def __init__(self, conn, session, cfg: NavProcConfig, store, live_stream, stop: asyncio.Event) -> None:
        self.conn, self.session, self.cfg, self.store, self.live, self.stop = conn, session, cfg, store, live_stream, stop
        self.nav = session.navigator
        self.run: RunRecorder | None = None
        self._send_lock = threading.Lock()  # the step and the figures thread share the channel
        self.finishing: list[threading.Thread] = []
        self.held: tuple | None = None  # (message id, Start, deadline): a start waiting for the robot's sensors
        self.clock = time.monotonic  # what the start's grace is counted on
        self._fps_t, self._fps_n, self.fps = time.monotonic(), 0, 0.0

    def new_run(self, job=None) -> RunRecorder:
        """A run's recorder, begun now (its run.json says it is under way)."""
        sw = self.session.config.navigation.switch
        run = RunRecorder(self.store, self.session.field, self.cfg, self.nav.robot, sw.robot_length + sw.clearance, self.live, job)
        world = self.session.world
        run.damaged = world.damaged if world is not None else None  # the simulator's truth; None on a real robot
        run.damaged_before = len(run.damaged) if run.damaged is not None else 0
        return run

    def alert_records(self) -> list[dict]:
        """Every alert of the run and what became of it."""
        return [r.as_json() for r in self.nav.watch.board.records]

    def send(self, msg: dict) -> None:
        with self._send_lock:
            self.conn.send(msg)

    def end_run(self, state) -> None:
        """End the run under way: its outcome at once, its figures on a thread (the step goes on),
        then the summary to the supervisor."""
        run, self.run = self.run, None
        if run is None:
            return
        meta = run.end(state, self.alert_records())

        def figures() -> None:
            with contextlib.suppress(OSError, BrokenPipeError, EOFError):
                self.send(run_msg(run.with_figures(meta, state)))

        t = threading.Thread(target=figures, daemon=True, name="rownav-run-figures")
        t.start()
        self.finishing.append(t)

    def take_commands(self) -> None:
        from navigator.core.messages import Start

        self.check_start()
        while self.conn.poll():
            msg = self.conn.recv()
            if msg.get("kind") == "shutdown":
                nav = self.nav
                if self.run is not None and nav.state is not None:
                    meta = self.run.end(nav.state, self.alert_records())  # the outcome now; the figures if there is time before the kill
                    self.run.with_figures(meta, nav.state)
                self.stop.set()
                return
            if msg.get("kind") != "command":
                continue
            mid, cmd = read_command(msg)
            if self.held is not None:
                self.answer_held(cmd)
            if isinstance(cmd, Start) and self.fresh_start() and self.nav.robot.link.awaiting():
                self.hold_start(mid, cmd)  # answered once the sensors are heard, or refused past the grace
                continue
            self.send(result_msg(mid, self.apply(cmd)))

    def fresh_start(self) -> bool:
        from navigator.core.messages import Mode

        return self.nav.mode not in (Mode.AUTO, Mode.PAUSED, Mode.MANUAL, Mode.ESTOP)

    def apply(self, cmd):
        """A command to the navigator; a fresh start begins a run (its recording, its run.json)."""
        from navigator.core.messages import Start

        nav = self.nav
        fresh = isinstance(cmd, Start) and self.fresh_start()
        if fresh:
            if self.run is not None and nav.state is not None:
                self.end_run(nav.state)
            self.run = self.new_run(cmd.job)
        result = nav.submit(cmd)
        if fresh and not result.accepted:
            self.run.discard()
            self.run = None
        elif fresh:
            self.run.ledger.link_resumed()
        elif result.accepted and self.run is not None and cmd.type in INTERVENTIONS:
            self.run.note_intervention(cmd.type, cmd.source, nav.state.t if nav.state is not None else None)
        return result

    # -- a start that waits for the robot's sensors ------------------------------------------------
    def hold_start(self, mid: int, cmd) -> None:
        """Discovery is not a fault: a robot on the wire whose camera or odometry has not been heard
        yet (a navigator just respawned, a node still starting) is not driven, and the start waits
        up to the robot's grace for their first samples."""
        link = self.nav.robot.link
        self.held = (mid, cmd, self.clock() + link.start_grace_s)
        self.nav.note(f"start waits for the robot's sensors (up to {link.start_grace_s:g} s): {'; '.join(link.awaiting())}")

    def check_start(self) -> None:
        """The held start: begun once every required sensor is heard, refused past the grace."""
        if self.held is None:
            return
        mid, cmd, deadline = self.held
        missing = self.nav.robot.link.awaiting()
        if missing and self.clock() < deadline:
            return
        self.held = None
        if missing:
            from navigator.core.messages import CommandResult

            message = f"not started: after {self.nav.robot.link.start_grace_s:g} s, {'; '.join(missing)}"
            self.nav.note(message)
            self.send(result_msg(mid, CommandResult(accepted=False, mode=self.nav.mode, message=message)))
            return
        self.send(result_msg(mid, self.apply(cmd)))

    def answer_held(self, cmd) -> None:
        """A stop or e-stop while a start waits: the start is refused (the command itself follows)."""
        from navigator.core.messages import CommandResult, EStop, Start, Stop

        if isinstance(cmd, (Stop, EStop, Start)):
            mid, held, _ = self.held
            self.held = None
            why = "another start came" if isinstance(cmd, Start) else f"{cmd.type} by {cmd.source}"
            self.send(result_msg(mid, CommandResult(accepted=False, mode=self.nav.mode, message=f"not started: {why} while it waited")))

    def publish(self, state) -> None:
        from navigator.core.messages import Mode

        nav = self.nav
        frame = nav.last_frame
        jpeg = encode_frame(frame.rgb, nav.last_detection, state, self.cfg.jpeg_quality) if frame is not None else None
        if self.run is not None:
            self.run.log_state(state, frame, nav.last_detection, jpeg)
            if state.mode in (Mode.DONE, Mode.FAULT, Mode.IDLE, Mode.ESTOP):
                self.end_run(state)
        self._fps_n += 1
        now = time.monotonic()
        if now - self._fps_t >= 1.0:
            self.fps, self._fps_t, self._fps_n = self._fps_n / (now - self._fps_t), now, 0
        self.send(state_msg(state, time.time(), self.fps, self.run.id if self.run is not None else None, jpeg))


def _live_stream(cfg: NavProcConfig, nav):
    """The live rerun stream for the web viewer (optional: the run goes on without it)."""
    try:
        import rerun as rr

        from navigator.presentation.record import blueprint

        stream = rr.RecordingStream("rownav", recording_id="live")
        sink = rr.GrpcServerSink(bind_ip=cfg.rerun_host, port=cfg.rerun_grpc_port, server_memory_limit=LIVE_MEMORY_LIMIT)
        stream.set_sinks(sink, default_blueprint=blueprint())
        return stream
    except Exception as exc:  # noqa: BLE001
        nav.note(f"live rerun stream unavailable: {exc}")
        return None


def make_session(cfg: NavProcConfig):
    """The robot this process drives, of the configured kind, with its navigator."""
    from navigator.robot.kinds import RobotJob
    from navigator.runtime.session import navigator_config, open_session

    job = RobotJob(field=cfg.field, seed=cfg.seed, corner=cfg.corner, camera=cfg.camera, look=cfg.look)
    config = navigator_config(cfg.fps, cfg.direction, cfg.rows, always_capture=True, speed=cfg.speed)
    return open_session(cfg.robot_kind(), job, cfg.robot_options, config)


def warm_up(nav) -> None:
    """Load the network and everything a run's start needs before the first step, not inside
    the start command: importing rerun alone takes 0.9 s, and on a loaded machine a start that
    did so stalled the state stream past the supervisor's 1 s heartbeat (killed at its start)."""
    _ = nav.detector
    import rerun  # noqa: F401  (navigator.presentation.record imports it only when a recorder is made)

    import navigator.evaluate.trial  # noqa: F401
    import navigator.perception.similarity  # noqa: F401  (made by the field behaviour at a start)
    import navigator.presentation.record  # noqa: F401
    import navigator.robot.robot  # noqa: F401


async def _serve(conn, cfg: NavProcConfig) -> None:
    from server.runs import RunStore

    session = make_session(cfg)
    nav = session.navigator
    warm_up(nav)
    live = _live_stream(cfg, nav) if cfg.rerun_grpc_port else None
    robot = nav.robot
    k = robot.camera.intrinsics
    conn.send(
        {
            "kind": "hello",
            "pid": os.getpid(),
            "field": session.field.config.model_dump() if session.field is not None else None,
            "seed": cfg.seed,
            "camera": [k.width, k.height],
            "robot_kind": robot.name,
            "robot": {
                "length": robot.length,
                "width": robot.width,
                "max_linear": robot.max_linear,
                "max_angular": robot.max_angular,
                "camera_mount": dataclasses.asdict(robot.camera.mount),
                "camera_vfov_deg": math.degrees(2 * math.atan(k.height / (2 * k.fy))),
                "camera_aspect": k.width / k.height,
            },
            "teleop_timeout_s": session.config.teleop_timeout,
            "start_grace_s": robot.link.start_grace_s,
            "alerts": dataclasses.asdict(session.config.deviation),  # the deviation monitor's thresholds
        }
    )
    stop = asyncio.Event()
    link = NavigatorLink(conn, session, cfg, RunStore(Path(cfg.data)), live, stop)
    await nav.run(realtime=True, stop=stop, before_step=link.take_commands, after_step=link.publish)
