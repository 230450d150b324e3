"""What the navigator will not steer on: frames that are black, saturated, flat or of the
wrong size, depth with no returns, odometry that stopped changing while the robot is driven,
and a camera with no frames. Pure checks, and the watch that turns a problem lasting
``pause_after`` seconds into a pause the operator resumes from."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from navigator.core.messages import Sensor
from navigator.robot.protocols import CameraFrame, OdometryReading, VelocityCommand


class SensorProblem(str):
    """What is wrong with a sensor, as people read it ("camera: black frames"), and which sensor
    it is: the lamps and the pause name the sensor by this, never by the text."""

    sensor: Sensor

    def __new__(cls, text: str, sensor: Sensor) -> SensorProblem:
        obj = super().__new__(cls, text)
        obj.sensor = sensor
        return obj

    @classmethod
    def of(cls, sensor: Sensor, what: str) -> SensorProblem:
        return cls(f"{sensor.value}: {what}", sensor)


def camera_problem(what: str) -> SensorProblem:
    return SensorProblem.of(Sensor.CAMERA, what)


def frame_problem(frame: CameraFrame) -> SensorProblem | None:
    """Why a colour frame is not a picture of the field, or None."""
    rgb, k = frame.rgb, frame.intrinsics
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        return camera_problem("not a colour image")
    h, w = rgb.shape[:2]
    if (w, h) != (k.width, k.height):
        return camera_problem(f"frames of the wrong size ({w}x{h}, the camera's is {k.width}x{k.height})")
    sample = rgb[::8, ::8].astype(np.float32)
    mean, spread = float(sample.mean()), float(sample.std())
    if mean < 10 and spread < 6:
        return camera_problem("black frames")
    if mean > 245 and spread < 6:
        return camera_problem("saturated frames")
    if spread < 2:
        return camera_problem("flat frames (no picture)")
    return None


def depth_problem(frame: CameraFrame) -> SensorProblem | None:
    d = frame.depth
    if d is None:
        return None
    sample = d[::8, ::8]
    if float(np.mean(np.isfinite(sample) & (sample > 0))) < 0.01:
        return SensorProblem.of(Sensor.DEPTH, "no returns (all NaN or zero)")
    return None


@dataclass
class SensorWatch:
    """Tracks the current sensor problem and since when. The navigator does not steer on a bad
    frame, halves its speed while a problem lasts, and pauses once it has lasted ``pause_after``."""

    pause_after: float = 0.5  # s of robot time
    frozen_after: float = 0.5  # s of unchanged odometry while driven
    problem: SensorProblem | None = None
    since: float | None = None
    _odom_key: tuple | None = None
    _odom_since: float | None = None

    def odometry_problem(self, now: float, reading: OdometryReading, commanded: VelocityCommand) -> SensorProblem | None:
        key = (reading.stamp, reading.pose.x, reading.pose.y, reading.pose.yaw)
        if key != self._odom_key or abs(commanded.linear) < 0.05:
            self._odom_key, self._odom_since = key, now
            return None
        if self._odom_since is not None and now - self._odom_since >= self.frozen_after:
            return SensorProblem.of(Sensor.ODOMETRY, "frozen (no change while driving)")
        return None

    def update(self, now: float, problem: SensorProblem | None) -> bool:
        """Note this step's problem; True when it has lasted long enough to pause."""
        if problem is None:
            self.problem, self.since = None, None
            return False
        if problem != self.problem or self.since is None:
            self.problem, self.since = problem, now
        return now - self.since >= self.pause_after - 1e-9

    def reset(self) -> None:
        self.problem, self.since = None, None
        self._odom_key = self._odom_since = None


def slowed(cmd: VelocityCommand, factor: float = 0.5) -> VelocityCommand:
    return VelocityCommand(cmd.linear * factor, cmd.angular * factor) if math.isfinite(cmd.linear) else VelocityCommand.stop()


@dataclass
class Sight:
    """One step's look through the camera: the frame steered on (None: none, or a bad one), its
    detection, the sensor problem seen, and what capture and perception took."""

    frame: CameraFrame | None = None
    det: object | None = None  # navigator.perception.pipeline.Detection
    problem: SensorProblem | None = None
    capture_ms: float = 0.0
    perception_ms: float = 0.0


def look(camera, detector, watch: SensorWatch, note) -> Sight:
    """Capture a frame and detect in it; a bad frame (or none) is never steered on, depth with
    no returns is dropped, and a camera or perception error is an event, never a crash.
    ``detector()`` gives the detector (loaded on first use)."""
    t0 = time.perf_counter()
    sight = Sight()
    try:
        frame = camera.capture()
    except Exception as exc:  # a bad frame is not a crash: the behaviour sees no frame
        sight.problem = camera_problem("no frames")
        if watch.problem != sight.problem:
            note(f"camera error: {exc}")
        frame = None
    if frame is not None:
        sight.problem = frame_problem(frame)
        if sight.problem is not None:
            frame = None  # never steered on
        elif (problem := depth_problem(frame)) is not None:
            sight.problem, frame = problem, replace(frame, depth=None)
    t1 = time.perf_counter()
    if frame is not None:
        try:
            sight.det = detector()(frame.rgb)
        except Exception as exc:
            note(f"perception error on frame {frame.index}: {exc}")
    sight.frame = frame
    sight.capture_ms, sight.perception_ms = (t1 - t0) * 1000, (time.perf_counter() - t1) * 1000
    return sight
