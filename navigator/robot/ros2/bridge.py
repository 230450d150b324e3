"""The ROS 2 twin of the robot protocols: ``Camera``, ``Odometry``, ``Drive`` and ``Clock`` over
DDS, for a profile's topics. Each input keeps only its latest sample, with its stamp; the
navigator steps on each new colour frame and never steers on one older than the profile
allows. The drive publishes at the profile's command rate while engaged (auto, paused,
manual: a base's watchdog wants a steady stream) and nothing while idle."""

from __future__ import annotations

import math
import threading
import time
from collections import deque

import numpy as np

from navigator.core.clock import WallClock
from navigator.core.geometry import CameraIntrinsics, CameraMount
from navigator.robot.link import NullLink
from navigator.robot.protocols import CameraFrame, OdometryReading, Pose2D, VelocityCommand
from navigator.robot.robot import Robot
from navigator.robot.ros2 import convert, dds, msgs
from navigator.robot.ros2.outputs import RosOutputs
from navigator.robot.ros2.profile import Ros2Profile

# what a RealSense D435i's colour camera sees, for a robot with neither CameraInfo nor [intrinsics]
DEFAULT_HFOV_DEG, DEFAULT_VFOV_DEG = 69.0, 42.0
DEPTH_PAIRING_S = 0.1  # a depth image within this of the colour stamp belongs to its frame
ZERO_BURST = 3  # zero commands sent when the drive disengages, before it falls silent


class StaleFrameError(RuntimeError):
    """No colour frame fresh enough to steer on."""


class Ros2Participant:
    """One DDS participant with a reader per input topic of a profile and the command writer."""

    INPUTS = ("color", "depth", "camera_info", "odom", "imu", "ground_truth")

    def __init__(self, profile: Ros2Profile, domain_id: int = 0, interface: str | None = None) -> None:
        self.profile = profile
        self.dp = dds.participant(domain_id, interface)
        self.started = time.monotonic()
        self.readers: dict[str, dds.LatestReader] = {}
        for name in self.INPUTS:
            t = getattr(profile.topics, name)
            if t is not None:
                self.readers[name] = dds.LatestReader(self.dp, t.topic, msgs.BY_ROS_NAME[t.type], t.qos.depth)
        c = profile.topics.cmd_vel
        self.cmd = dds.Writer(self.dp, c.topic, msgs.BY_ROS_NAME[c.type], c.qos.reliability, c.qos.depth)
        self.outputs = RosOutputs(self.dp, profile.topics)

    def latest(self, name: str):
        r = self.readers.get(name)
        s = r.latest if r is not None else None
        return None if s is None else s.value

    def _timeout(self, name: str) -> float | None:
        t = self.profile.timeouts
        return {"color": t.camera_s, "odom": t.odom_s, "depth": t.camera_s, "imu": t.imu_s}.get(name)

    REQUIRED = (("color", "camera"), ("odom", "odometry"))  # a run cannot start or go on without them

    def status(self, name: str, now: float | None = None) -> str:
        """An input's state: ``waiting`` (never heard: no publisher found yet, or no sample from
        it), ``ok``, or ``silent`` (heard, then quiet for longer than its timeout)."""
        r, limit = self.readers[name], self._timeout(name)
        age = r.age(time.monotonic() if now is None else now)
        if age is None:
            return "waiting"
        return "ok" if limit is None or age <= limit else "silent"

    def silent(self) -> str | None:
        """Why the robot cannot be driven: the camera or odometry, heard once, quiet for longer
        than its timeout. Never heard is not silent: discovery may take seconds (``awaiting``)."""
        now = time.monotonic()
        for name, label in self.REQUIRED:
            if self.status(name, now) == "silent":
                return f"{label} {self.readers[name].ros_topic} silent for {self._timeout(name):g} s"
        return None

    def awaiting(self) -> list[str]:
        """The required inputs that are not ok now, in words: what a start waits for."""
        now, out = time.monotonic(), []
        for name, label in self.REQUIRED:
            r, status = self.readers[name], self.status(name, now)
            if status == "silent":
                out.append(f"{label} {r.ros_topic}: silent for {self._timeout(name):g} s")
            elif status == "waiting":
                out.append(f"{label} {r.ros_topic}: " + ("publisher found, no sample yet" if r.publishers() else "no publisher found"))
        return out

    def sensors(self) -> list[dict]:
        now = time.monotonic()
        out = []
        for name, r in self.readers.items():
            age, status = r.age(now), self.status(name, now)
            ok = status == "ok" if name in ("color", "odom") else status != "silent"
            out.append(
                {
                    "name": name,
                    "topic": r.ros_topic,
                    "rate_hz": round(r.rate(now), 2),
                    "age_s": None if age is None else round(age, 3),
                    "ok": bool(ok),
                    "status": status,
                    "publishers": r.publishers(),
                }
            )
        return out

    def ground_truth(self) -> Pose2D | None:
        m = self.latest("ground_truth")
        if m is None:
            return None
        p = m.pose.pose.position
        return Pose2D(float(p.x), float(p.y), convert.yaw_of(m.pose.pose.orientation))


class RosCamera:
    def __init__(self, link: Ros2Participant) -> None:
        self.link = link
        self.profile = link.profile
        self._seen = 0  # colour samples already stepped on
        self.last_stamp: float | None = None  # stamp of the frame last captured

    @property
    def mount(self) -> CameraMount:
        return self.profile.mount.camera_mount()

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """CameraInfo's K when it arrives, else the profile's, else a D435i's field of view;
        scaled to the colour images' size where that differs."""
        k = None
        info = self.link.latest("camera_info")
        if info is not None:
            try:
                k = convert.intrinsics_of(info)
            except convert.MessageError:
                k = None
        if k is None and self.profile.intrinsics is not None:
            k = self.profile.intrinsics.camera_intrinsics()
        img = self.link.latest("color")
        size = (int(img.width), int(img.height)) if img is not None and hasattr(img, "width") else None
        if k is None:
            w, h = size or ((self.profile.intrinsics.width, self.profile.intrinsics.height) if self.profile.intrinsics else (640, 480))
            return CameraIntrinsics.from_fov(w, h, DEFAULT_HFOV_DEG, DEFAULT_VFOV_DEG)
        if size is not None and size != (k.width, k.height) and size[0] > 0 and size[1] > 0:
            return k.scaled(*size)
        return k

    def wait_frame(self, timeout: float) -> bool:
        return self.link.readers["color"].wait_newer(self._seen, timeout)

    def capture(self) -> CameraFrame:
        r = self.link.readers["color"]
        sample = r.latest
        if sample is None:
            raise StaleFrameError(f"no frame yet on {r.ros_topic}")
        msg = sample.value
        stamp = convert.stamp_seconds(msg.header)
        age = time.time() - stamp
        limit = self.profile.timeouts.frame_max_age_s
        if age > limit:
            raise StaleFrameError(f"frame on {r.ros_topic} is {age:.2f} s old (more than {limit:g} s): not steered on")
        self._seen = r.count
        rgb = convert.compressed_rgb(msg) if isinstance(msg, msgs.CompressedImage) else convert.image_rgb(msg)
        depth = None
        d = self.link.latest("depth")
        if d is not None and abs(convert.stamp_seconds(d.header) - stamp) <= DEPTH_PAIRING_S:
            try:
                depth = convert.depth_metres(d, self.profile.depth_encoding)
            except convert.MessageError:
                depth = None  # a frame without depth: the switch waits for one that has it
            if depth is not None and depth.shape != rgb.shape[:2]:
                depth = None
        self.last_stamp = stamp
        return CameraFrame(r.count, stamp, rgb, depth, self.intrinsics)


class RosOdometry:
    def __init__(self, link: Ros2Participant) -> None:
        self.link = link

    def read(self) -> OdometryReading:
        odom = self.link.latest("odom")
        if odom is None:
            return OdometryReading(0.0, Pose2D(0.0, 0.0, 0.0), 0.0, 0.0)
        imu = self.link.latest("imu")
        if imu is not None:
            age = self.link.readers["imu"].age()
            if age is None or age > self.link.profile.timeouts.imu_s:
                imu = None
        return convert.odometry_reading(odom, imu)


class RosDrive:
    """Velocity commands on the profile's topic: clamped to its speed limits and ramped to its
    acceleration limits, sent at once and then repeated at the command rate while engaged."""

    def __init__(self, link: Ros2Participant, camera: RosCamera | None = None) -> None:
        self.link = link
        self.profile = link.profile
        self.camera = camera
        self._lock = threading.Lock()
        self._target = VelocityCommand.stop()
        self._out = VelocityCommand.stop()
        self._last_pub = time.monotonic()
        self._engaged = False
        self._zeros_left = 0
        self.sent = 0
        self.latencies: deque[float] = deque(maxlen=2000)  # ms, camera stamp to command on the wire
        self._latency_stamp: float | None = None  # the frame whose command is not yet on the wire
        self.last_latency_ms: float | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._repeat, daemon=True, name="rownav-cmd-vel")
        self._thread.start()

    def engage(self, on: bool) -> None:
        with self._lock:
            if self._engaged and not on:
                self._target = VelocityCommand.stop()
                self._zeros_left = ZERO_BURST
            self._engaged = on

    def send(self, command: VelocityCommand) -> None:
        lim = self.profile.limits
        cmd = VelocityCommand(
            float(np.clip(command.linear, -lim.max_linear, lim.max_linear)),
            float(np.clip(command.angular, -lim.max_angular, lim.max_angular)),
        )
        if not (math.isfinite(cmd.linear) and math.isfinite(cmd.angular)):
            cmd = VelocityCommand.stop()
        stamp = self.camera.last_stamp if self.camera is not None else None
        with self._lock:
            self._target = cmd
            if stamp is not None and stamp != self._latency_stamp:
                self._latency_stamp = stamp
                self._publish_locked(stamp)
            elif self._engaged or self._zeros_left:
                self._publish_locked(None)

    def stop(self) -> None:
        with self._lock:
            self._target = self._out = VelocityCommand.stop()
            self._zeros_left = max(self._zeros_left, ZERO_BURST)
            self._publish_locked(None)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)

    def _repeat(self) -> None:
        period = 1.0 / self.profile.command_rate_hz
        while not self._stop.wait(period / 4):
            with self._lock:
                if (self._engaged or self._zeros_left) and time.monotonic() - self._last_pub >= period:
                    self._publish_locked(None)

    def _publish_locked(self, frame_stamp: float | None) -> None:
        if not self._engaged and not self._zeros_left:
            return
        now = time.monotonic()
        dt = min(max(now - self._last_pub, 0.0), 0.2)
        lim = self.profile.limits
        if self._engaged:
            v = self._out.linear + float(
                np.clip(self._target.linear - self._out.linear, -lim.max_linear_accel * dt, lim.max_linear_accel * dt)
            )
            w = self._out.angular + float(
                np.clip(self._target.angular - self._out.angular, -lim.max_angular_accel * dt, lim.max_angular_accel * dt)
            )
            self._out = VelocityCommand(v, w)
        else:
            self._out = VelocityCommand.stop()  # disengaging: a stop is never ramped
            self._zeros_left -= 1
        write_command(self.link.cmd, self.profile, self._out, self._latency_stamp if self._engaged else None)
        self._last_pub = now
        self.sent += 1
        if frame_stamp is not None:
            ms = (time.time() - frame_stamp) * 1000
            self.latencies.append(ms)
            self.last_latency_ms = ms


def command_message(profile: Ros2Profile, cmd: VelocityCommand, frame_stamp: float | None = None):
    """A Twist, or a TwistStamped whose stamp is that of the camera frame the command answers
    (so that a robot can tell which frame each command comes from, and its latency); a
    command that answers no frame (a stop from the supervisor) is stamped now."""
    twist = msgs.Twist(linear=msgs.Vector3(x=cmd.linear), angular=msgs.Vector3(z=cmd.angular))
    if not profile.command_stamped:
        return twist
    sec, ns = convert.stamp_parts(time.time() if frame_stamp is None else frame_stamp)
    return msgs.TwistStamped(header=msgs.Header(stamp=msgs.Time(sec, ns), frame_id=profile.command_frame_id), twist=twist)


def write_command(writer: dds.Writer, profile: Ros2Profile, cmd: VelocityCommand, frame_stamp: float | None = None) -> None:
    writer.write(command_message(profile, cmd, frame_stamp))


class Ros2RobotLink(NullLink):
    """The ``Link`` of a ROS 2 robot: the loop steps on each colour frame, the camera and
    odometry must not fall silent, the drive publishes while engaged, and each command's
    latency from its frame's stamp is measured."""

    frame_paced = True

    def __init__(self, participant: Ros2Participant, camera: RosCamera, drive: RosDrive) -> None:
        self.participant, self.camera, self.drive = participant, camera, drive
        self._truth = "ground_truth" in participant.readers

    def ground_truth(self) -> Pose2D | None:
        return self.participant.ground_truth() if self._truth else None

    def wait_frame(self, timeout: float) -> bool:
        return self.camera.wait_frame(timeout)

    def health(self) -> str | None:
        return self.participant.silent()

    def awaiting(self) -> list[str]:
        return self.participant.awaiting()

    @property
    def start_grace_s(self) -> float:
        return self.participant.profile.timeouts.discovery_s

    def sensors(self) -> list[dict] | None:
        return self.participant.sensors()

    def engage(self, on: bool) -> None:
        self.drive.engage(on)

    def latency_ms(self) -> float | None:
        return self.drive.last_latency_ms

    def publish(self, state) -> None:
        self.participant.outputs.publish(state)

    def estop_request(self) -> str | None:
        return self.participant.outputs.estop_request()


def ros2_robot(profile: Ros2Profile, domain_id: int = 0, interface: str | None = None) -> tuple[Robot, Ros2Participant]:
    """The ROS 2 twin of a robot for ``profile``, with the participant behind it (to close, to watch)."""
    participant = Ros2Participant(profile, domain_id, interface)
    camera = RosCamera(participant)
    drive = RosDrive(participant, camera)
    lim, body = profile.limits, profile.body
    robot = Robot(
        camera=camera,
        odometry=RosOdometry(participant),
        drive=drive,
        clock=WallClock(),
        max_linear=lim.max_linear,
        max_angular=lim.max_angular,
        length=body.length,
        width=body.width,
        link=Ros2RobotLink(participant, camera, drive),
        name="ros2",
    )
    return robot, participant
