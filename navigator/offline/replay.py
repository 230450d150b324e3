"""Recorded field data through the navigator in shadow mode (``rownav replay``), and simulator
drives written as the bags a robot records (``rownav sim record-bag``).

A replay steps the navigator once per recorded colour frame, on the recording's own clock,
as fast as the CPU allows; nothing is driven. Odometry (and IMU) come from the bag when it
has them; a video or a folder of images has none, so the navigator's own commands are
integrated as if the robot had obeyed them. Every frame's row, EOR, turn vote and the
command the navigator would have sent go to ``replay.csv``; the run's recording to
``replay.rrd``; the figures to ``summary.json``.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from navigator.core.clock import SimClock
from navigator.core.geometry import CameraIntrinsics
from navigator.core.messages import Start
from navigator.robot.protocols import CameraFrame, OdometryReading, Pose2D, VelocityCommand, wrap_angle
from navigator.robot.robot import Robot
from navigator.runtime.navigator import Navigator, NavigatorConfig

CSV_COLUMNS = ["stamp", "top_x", "bottom_x", "angle_deg", "offset_px", "eor_y", "turn", "v", "w", "fsm_state"]
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".webm", ".m4v", ".mpg", ".mpeg")


class ReplayError(ValueError):
    """A recording that cannot be replayed (or stopped being readable): one line naming it."""


@dataclass
class RecordedFrame:
    stamp: float
    rgb: np.ndarray
    depth: np.ndarray | None = None
    intrinsics: CameraIntrinsics | None = None
    odometry: OdometryReading | None = None
    recorded_cmd: VelocityCommand | None = None  # what the robot was commanded then (a bag with cmd_vel)


@dataclass
class Recording:
    """Frames in time order; ``error`` is set when reading stopped early (frames so far kept)."""

    kind: str  # bag, video, images
    path: Path
    frames: Iterator[RecordedFrame]
    total: int | None  # frames expected, for the progress bar (None: unknown)
    fps: float
    error: str | None = None


# -- sources ---------------------------------------------------------------------------------
def open_recording(
    path: Path, profile=None, camera_topic: str | None = None, depth_topic: str | None = None, fps: float | None = None
) -> Recording:
    path = Path(path)
    if not path.exists():
        raise ReplayError(f"{path}: no such file or folder")
    if path.is_dir() and (path / "metadata.yaml").exists() or path.suffix in (".mcap", ".db3"):
        return _bag_recording(path, profile, camera_topic, depth_topic)
    if path.is_file() and path.suffix.lower() in VIDEO_SUFFIXES:
        return _video_recording(path, fps)
    if path.is_dir():
        return _image_recording(path, fps or 10.0)
    raise ReplayError(f"{path}: not a rosbag2 folder, a video ({', '.join(VIDEO_SUFFIXES)}) or a folder of images")


def _video_recording(path: Path, fps: float | None) -> Recording:
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise ReplayError(f"{path}: OpenCV cannot open this video")
    rate = fps or cap.get(cv2.CAP_PROP_FPS) or 10.0
    total = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) or None
    rec = Recording("video", path, iter(()), total, float(rate))

    def frames() -> Iterator[RecordedFrame]:
        i = 0
        try:
            while True:
                ok, bgr = cap.read()
                if not ok:
                    if total is not None and i < total - 1:
                        rec.error = f"{path}: the video ends early or is corrupt after frame {i}"
                    return
                yield RecordedFrame(i / rec.fps, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
                i += 1
        finally:
            cap.release()

    rec.frames = frames()
    return rec


def _image_recording(path: Path, fps: float) -> Recording:
    files = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise ReplayError(f"{path}: no images ({', '.join(IMAGE_SUFFIXES)}) in this folder")
    rec = Recording("images", path, iter(()), len(files), fps)

    def frames() -> Iterator[RecordedFrame]:
        for i, f in enumerate(files):
            bgr = cv2.imread(str(f), cv2.IMREAD_COLOR)
            if bgr is None:
                rec.error = f"{f}: not a readable image"
                return
            yield RecordedFrame(i / fps, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))

    rec.frames = frames()
    return rec


def _nearest(items: deque, stamp: float, window: float, at_or_before: bool = False):
    best, best_d = None, math.inf
    for t, v in items:
        if at_or_before and t > stamp + 1e-6:
            continue
        d = abs(t - stamp)
        if d < best_d:
            best, best_d = v, d
    return best if best_d <= window else None


def _bag_recording(path: Path, profile, camera_topic: str | None, depth_topic: str | None) -> Recording:
    from navigator.robot.ros2 import convert, msgs
    from navigator.robot.ros2.bag import BagError, bag_topics, read_bag
    from navigator.robot.ros2.profile import load_profile

    profile = profile or load_profile("hexman")
    t = profile.topics
    try:
        have = bag_topics(path)
    except BagError as exc:
        raise ReplayError(str(exc)) from exc
    color = camera_topic or t.color.topic
    depth = depth_topic or (t.depth.topic if t.depth else None)
    if color not in have:
        images = [k for k, v in have.items() if v in ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")]
        raise ReplayError(f"{path}: no camera topic {color}; its image topics: {', '.join(images) or 'none'} (use --camera-topic)")
    if depth_topic and depth_topic not in have:
        raise ReplayError(f"{path}: no depth topic {depth_topic}")
    wanted = {"color": color}
    for name, topic in (
        ("depth", depth),
        ("info", t.camera_info.topic if t.camera_info else None),
        ("odom", t.odom.topic),
        ("imu", t.imu.topic if t.imu else None),
        ("cmd", t.cmd_vel.topic),
    ):
        if topic and topic in have:
            wanted[name] = topic
    by_topic = {v: k for k, v in wanted.items()}
    rec = Recording("bag", path, iter(()), None, 10.0)
    try:
        from rosbags.highlevel import AnyReader

        with AnyReader([path]) as r:
            n = sum(c.msgcount for c in r.connections if c.topic == color)
            rec.total = n or None
            dur = (r.end_time - r.start_time) * 1e-9
            if n > 1 and dur > 0:
                rec.fps = round((n - 1) / dur, 2)
    except Exception:  # noqa: BLE001  the counts are for the progress bar only
        pass

    def frames() -> Iterator[RecordedFrame]:
        recent: dict[str, deque] = {k: deque(maxlen=64) for k in ("depth", "odom", "imu", "cmd")}
        info = None
        pending = None  # (stamp, colour msg): emitted once what came with it has arrived

        def emit(stamp: float, msg) -> RecordedFrame:
            rgb = convert.compressed_rgb(msg) if isinstance(msg, msgs.CompressedImage) else convert.image_rgb(msg)
            d = _nearest(recent["depth"], stamp, 0.1)
            dm = None
            if d is not None:
                try:
                    dm = convert.depth_metres(d, profile.depth_encoding)
                except convert.MessageError:
                    dm = None
                if dm is not None and dm.shape != rgb.shape[:2]:
                    dm = None
            k = None
            if info is not None:
                try:
                    k = convert.intrinsics_of(info)
                except convert.MessageError:
                    k = None
            od = _nearest(recent["odom"], stamp, 1.0, at_or_before=True)
            imu = _nearest(recent["imu"], stamp, 1.0, at_or_before=True)
            cmd = _nearest(recent["cmd"], stamp, 0.2, at_or_before=True)
            return RecordedFrame(
                stamp, rgb, dm, k,
                convert.odometry_reading(od, imu) if od is not None else None,
                convert.command_of(cmd.twist if isinstance(cmd, msgs.TwistStamped) else cmd) if cmd is not None else None,
            )  # fmt: skip

        try:
            for m in read_bag(path, list(wanted.values())):
                kind = by_topic[m.topic]
                stamp = convert.stamp_seconds(m.msg.header) if hasattr(m.msg, "header") else m.stamp
                if kind == "color":
                    if pending is not None:
                        yield emit(*pending)
                    pending = (stamp, m.msg)
                elif kind == "info":
                    info = m.msg
                else:
                    recent[kind].append((stamp, m.msg))
            if pending is not None:
                yield emit(*pending)
        except (BagError, convert.MessageError) as exc:
            rec.error = str(exc)

    rec.frames = frames()
    return rec


# -- the shadow robot --------------------------------------------------------------------------
class ReplayCamera:
    def __init__(self, mount, intrinsics: CameraIntrinsics | None) -> None:
        self.mount = mount
        self._k = intrinsics
        self.frame: RecordedFrame | None = None
        self.index = -1

    @property
    def intrinsics(self) -> CameraIntrinsics:
        f = self.frame
        k = (f.intrinsics if f is not None else None) or self._k
        if f is not None:
            h, w = f.rgb.shape[:2]
            if k is None:
                return CameraIntrinsics.from_fov(w, h, 69.0, 42.0)  # a D435i's field of view
            if (k.width, k.height) != (w, h):
                return k.scaled(w, h)
        return k or CameraIntrinsics.from_fov(640, 480, 69.0, 42.0)

    def capture(self) -> CameraFrame:
        f = self.frame
        if f is None:
            raise RuntimeError("no recorded frame")
        return CameraFrame(self.index, f.stamp, f.rgb, f.depth, self.intrinsics)


class ShadowDrive:
    """Takes the navigator's commands and drives nothing."""

    def __init__(self) -> None:
        self.command = VelocityCommand.stop()

    def send(self, command: VelocityCommand) -> None:
        self.command = command

    def stop(self) -> None:
        self.command = VelocityCommand.stop()


class ReplayOdometry:
    """The recording's odometry where it has some; else the navigator's own commands
    integrated, as if the robot had obeyed them."""

    def __init__(self, camera: ReplayCamera, drive: ShadowDrive, clock: SimClock) -> None:
        self.camera, self.drive, self.clock = camera, drive, clock
        self.pose = Pose2D(0.0, 0.0, 0.0)
        self._t: float | None = None

    def read(self) -> OdometryReading:
        f = self.camera.frame
        if f is not None and f.odometry is not None:
            return f.odometry
        now = self.clock.now()
        c = self.drive.command
        if self._t is not None:
            dt = max(0.0, now - self._t)
            mid = self.pose.yaw + 0.5 * c.angular * dt
            self.pose = Pose2D(
                self.pose.x + c.linear * math.cos(mid) * dt,
                self.pose.y + c.linear * math.sin(mid) * dt,
                wrap_angle(self.pose.yaw + c.angular * dt),
            )
        self._t = now
        return OdometryReading(now, self.pose, c.linear, c.angular)


@dataclass
class ReplayResult:
    summary: dict
    rows: list[dict] = field(default_factory=list)
    error: str | None = None


def _csv_row(state) -> dict:
    p = state.perception
    row = p.row_found and p.top_x is not None and p.P_r is not None
    return {
        "stamp": f"{state.t:.6f}",
        "top_x": f"{p.top_x:.2f}" if row else "",
        "bottom_x": f"{p.P_r[0]:.2f}" if row else "",
        "angle_deg": f"{p.dtheta_deg:.3f}" if row and p.dtheta_deg is not None else "",
        "offset_px": f"{p.dl_px:.2f}" if row and p.dl_px is not None else "",
        "eor_y": f"{p.eor_y:.1f}" if p.eor_y is not None else "",
        "turn": p.turn or "",
        "v": f"{state.cmd.v:.6f}",
        "w": f"{state.cmd.w:.6f}",
        "fsm_state": state.fsm_state or state.behaviour.value,
    }


def summarise(rows: list[dict], seconds: float) -> dict:
    n = len(rows)
    found = [r for r in rows if r["angle_deg"] != ""]
    jumps = [
        abs(float(b["angle_deg"]) - float(a["angle_deg"])) for a, b in zip(rows, rows[1:]) if a["angle_deg"] != "" and b["angle_deg"] != ""
    ]
    eor_events = sum(1 for a, b in zip([{"eor_y": ""}, *rows], rows) if a["eor_y"] == "" and b["eor_y"] != "")
    votes = {"left": 0, "right": 0, "none": 0}
    for r in rows:
        if r["turn"] in votes:
            votes[r["turn"]] += 1
    return {
        "frames": n,
        "row_found_pct": round(100.0 * len(found) / n, 2) if n else 0.0,
        "jitter_deg": round(float(np.median(jumps)), 3) if jumps else None,
        "eor_events": eor_events,
        "turn_votes": votes,
        "fps": round(n / seconds, 2) if seconds > 0 else None,
    }


def replay(
    recording: Recording,
    out: Path,
    profile=None,
    direction: str | None = None,
    rows: int | None = None,
    detector: Callable | None = None,
    progress: Callable[[int, int | None], None] | None = None,
    record: bool = True,
    on_step: Callable[[object, RecordedFrame], None] | None = None,
) -> ReplayResult:
    """Run the navigator in shadow mode over ``recording``; write replay.csv, replay.rrd and
    summary.json in ``out``. A read error keeps the frames read so far (``result.error``)."""
    from navigator.behaviour.field import FieldNavigationConfig
    from navigator.presentation.record import RerunRecorder, encode_frame
    from navigator.robot.robot import RobotBody
    from navigator.robot.ros2.profile import Mount, RobotProfile

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    mount = profile.mount.camera_mount() if profile is not None else Mount().camera_mount()
    intrinsics = profile.intrinsics.camera_intrinsics() if profile is not None and profile.intrinsics else None
    body = profile.body if profile is not None else RobotProfile(name="default").body
    clock = SimClock()
    camera, drive = ReplayCamera(mount, intrinsics), ShadowDrive()
    odometry = ReplayOdometry(camera, drive, clock)
    robot = Robot(camera=camera, odometry=odometry, drive=drive, clock=clock, length=body.length, width=body.width, name="replay")
    if profile is not None:
        robot.max_linear, robot.max_angular = profile.limits.max_linear, profile.limits.max_angular
    config = NavigatorConfig(
        period=1.0 / recording.fps, always_capture=True, navigation=FieldNavigationConfig(initial_turn=direction or "auto", rows=rows)
    )
    recorder = (
        RerunRecorder(out / "replay.rrd", recording_id=f"replay-{out.name}", body=RobotBody(body.length, body.width)) if record else None
    )
    nav = Navigator(robot, config, detector=detector)
    result = ReplayResult({})
    t0 = time.perf_counter()
    n = 0
    with open(out / "replay.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, CSV_COLUMNS)
        w.writeheader()
        try:
            for f in recording.frames:
                if n == 0:
                    clock.advance(max(0.0, f.stamp))
                    camera.frame, camera.index = f, 0
                    nav.submit(Start(source="replay"))
                else:
                    clock.advance(max(0.0, f.stamp - clock.now()))
                    camera.frame, camera.index = f, n
                state = nav.step()
                row = _csv_row(state)
                w.writerow(row)
                result.rows.append(row)
                if recorder is not None:
                    jpeg = encode_frame(f.rgb, nav.last_detection, state, 75) if nav.last_frame is not None else None
                    recorder.log(state, nav.last_frame, nav.last_detection, jpeg)
                if on_step is not None:
                    on_step(state, f)
                n += 1
                if progress is not None:
                    progress(n, recording.total)
        except ReplayError as exc:
            recording.error = str(exc)
        finally:
            if recorder is not None:
                recorder.close()
    seconds = time.perf_counter() - t0
    result.error = recording.error
    result.summary = {**summarise(result.rows, seconds), "source": str(recording.path), "kind": recording.kind}
    if result.error:
        result.summary["error"] = result.error
    (out / "summary.json").write_text(json.dumps(result.summary, indent=1))
    return result


# -- simulator drives as bags -------------------------------------------------------------------


class _RecordedOdometry:
    """The odometry reading the navigator used at each step, kept for the bag (reading the
    simulated IMU again would draw from its noise and change the run)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.last = None

    def read(self):
        self.last = self.inner.read()
        return self.last


def record_sim_bag(field: str, seed: int, seconds: float, out, profile, corner: str = "S1", fps: float = 10.0, progress=None) -> dict:
    """Drive the simulator with the in-process navigator (lock-step, faster than real time) and
    write what a ROS 2 robot would have recorded, on the profile's topics: every camera frame
    (colour, aligned depth, CameraInfo), odometry, IMU and true pose, and the command
    the navigator sent (so a replay can be checked against it). Stamps are simulated seconds."""
    from navigator.robot.ros2 import msgs
    from navigator.robot.ros2.bag import BagWriter
    from navigator.robot.ros2.sim_node import camera_info_message, depth_message, image_message, imu_message, odometry_message
    from navigator.runtime.session import sim_session

    session = sim_session(field, seed, corner, fps=fps, always_capture=True)
    nav = session.navigator
    odo = _RecordedOdometry(nav.robot.odometry)
    nav.robot.odometry = odo
    world = session.world
    k = nav.robot.camera.intrinsics
    t = profile.topics
    bag = BagWriter(out)
    nav.submit(Start(source="record-bag"))
    steps = int(round(seconds * fps))
    try:
        for i in range(steps):
            state = nav.step()
            frame, r = nav.last_frame, odo.last
            stamp = frame.stamp if frame is not None else state.t
            if frame is not None:
                bag.write(t.color.topic, "sensor_msgs/msg/Image", stamp, image_message(frame.rgb, stamp))
                if t.depth is not None and frame.depth is not None:
                    bag.write(t.depth.topic, "sensor_msgs/msg/Image", stamp, depth_message(frame.depth, stamp, profile.depth_encoding))
                if t.camera_info is not None:
                    bag.write(t.camera_info.topic, "sensor_msgs/msg/CameraInfo", stamp, camera_info_message(k, stamp))
            bag.write(t.odom.topic, "nav_msgs/msg/Odometry", r.stamp, odometry_message(r.pose, r.linear, r.angular, r.stamp))
            if t.imu is not None:
                bag.write(t.imu.topic, "sensor_msgs/msg/Imu", r.stamp, imu_message(r.imu_yaw, r.angular, r.stamp))
            if t.ground_truth is not None:
                p = world.robot.pose
                bag.write(
                    t.ground_truth.topic,
                    "nav_msgs/msg/Odometry",
                    stamp,
                    odometry_message(p, world.robot.linear, world.robot.angular, stamp, "field"),
                )
            cmd = msgs.Twist(linear=msgs.Vector3(x=state.cmd.v), angular=msgs.Vector3(z=state.cmd.w))
            bag.write(t.cmd_vel.topic, "geometry_msgs/msg/Twist", stamp, cmd)
            if progress is not None:
                progress(i + 1, steps)
            nav.robot.advance(nav.config.period)
    finally:
        bag.close()
    return {"frames": steps, "messages": bag.count, "rows_done": nav.rows_done, "mode": nav.mode.value}
