"""Recorded field data as frames in time order: rosbag2 folders (MCAP or sqlite3, read with
``rosbags``), videos and folders of images. A bag gives each colour frame its depth, camera
calibration, odometry, IMU and the command recorded with it; a video or images give pixels only."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from navigator.core.geometry import CameraIntrinsics
from navigator.robot.protocols import OdometryReading, VelocityCommand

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


def _bag_topics(path: Path, profile, camera_topic: str | None, depth_topic: str | None) -> dict[str, str]:
    """What to read of a bag, by role (color, depth, info, odom, imu, cmd): the profile's topics
    that the bag has, the camera's and depth's as given."""
    from navigator.robot.ros2.bag import BagError, bag_topics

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
    return wanted


def _count_frames(rec: Recording, color: str) -> None:
    """The bag's colour frames and their rate, for the progress bar."""
    try:
        from rosbags.highlevel import AnyReader

        with AnyReader([rec.path]) as r:
            n = sum(c.msgcount for c in r.connections if c.topic == color)
            rec.total = n or None
            dur = (r.end_time - r.start_time) * 1e-9
            if n > 1 and dur > 0:
                rec.fps = round((n - 1) / dur, 2)
    except Exception:  # noqa: BLE001  the counts are for the progress bar only
        pass


def _bag_frame(stamp: float, msg, recent: dict[str, deque], info, profile) -> RecordedFrame:
    """A colour frame with what was recorded with it: the depth within 0.1 s, the calibration,
    the odometry and IMU at or before it, and the command of the last 0.2 s."""
    from navigator.robot.ros2 import convert, msgs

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


def _bag_recording(path: Path, profile, camera_topic: str | None, depth_topic: str | None) -> Recording:
    from navigator.robot.ros2 import convert
    from navigator.robot.ros2.bag import BagError, read_bag
    from navigator.robot.ros2.profile import load_profile

    profile = profile or load_profile("hexman")
    wanted = _bag_topics(path, profile, camera_topic, depth_topic)
    by_topic = {v: k for k, v in wanted.items()}
    rec = Recording("bag", path, iter(()), None, 10.0)
    _count_frames(rec, wanted["color"])

    def frames() -> Iterator[RecordedFrame]:
        recent: dict[str, deque] = {k: deque(maxlen=64) for k in ("depth", "odom", "imu", "cmd")}
        info = None
        pending = None  # (stamp, colour msg): emitted once what came with it has arrived
        try:
            for m in read_bag(path, list(wanted.values())):
                kind = by_topic[m.topic]
                stamp = convert.stamp_seconds(m.msg.header) if hasattr(m.msg, "header") else m.stamp
                if kind == "color":
                    if pending is not None:
                        yield _bag_frame(*pending, recent, info, profile)
                    pending = (stamp, m.msg)
                elif kind == "info":
                    info = m.msg
                else:
                    recent[kind].append((stamp, m.msg))
            if pending is not None:
                yield _bag_frame(*pending, recent, info, profile)
        except (BagError, convert.MessageError) as exc:
            rec.error = str(exc)

    rec.frames = frames()
    return rec
