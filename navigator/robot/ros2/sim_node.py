"""The simulator as a ROS 2 robot (``rownav sim robot --ros2``): the simulated field and base in
real time, publishing on the ``sim-ros2`` profile's topics (colour, aligned depth, CameraInfo,
odometry, IMU, and its true pose) and obeying its velocity topic with a base's watchdog: no
command for ``watchdog_s`` and it stops. The bridge drives it exactly as a real robot."""

from __future__ import annotations

import math
import threading
import time

import numpy as np

from navigator.robot.protocols import VelocityCommand
from navigator.robot.ros2 import convert, dds, msgs
from navigator.robot.ros2.profile import Ros2Profile

ODOM_HZ = 50.0


def header(t: float, frame_id: str) -> msgs.Header:
    sec, ns = convert.stamp_parts(t)
    return msgs.Header(stamp=msgs.Time(sec, ns), frame_id=frame_id)


def image_message(rgb: np.ndarray, t: float) -> msgs.Image:
    h, w = rgb.shape[:2]
    return msgs.Image(
        header=header(t, "camera_color_optical_frame"),
        height=h,
        width=w,
        encoding="rgb8",
        step=3 * w,
        data=np.ascontiguousarray(rgb).tobytes(),
    )


def depth_message(depth: np.ndarray, t: float, encoding: str) -> msgs.Image:
    h, w = depth.shape
    if encoding == "16UC1":
        mm = np.where(np.isfinite(depth), np.clip(np.rint(depth * 1000), 0, 65535), 0).astype("<u2")
        data, step = mm.tobytes(), 2 * w
    else:
        encoding, data, step = "32FC1", np.ascontiguousarray(depth, dtype="<f4").tobytes(), 4 * w
    return msgs.Image(header=header(t, "camera_color_optical_frame"), height=h, width=w, encoding=encoding, step=step, data=data)


def camera_info_message(k, t: float) -> msgs.CameraInfo:
    K = [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0]
    P = [k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msgs.CameraInfo(
        header=header(t, "camera_color_optical_frame"), height=k.height, width=k.width, distortion_model="plumb_bob",
        d=[0.0] * 5, k=K, r=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], p=P,
    )  # fmt: skip


def odometry_message(pose, linear: float, angular: float, t: float, frame_id: str = "odom") -> msgs.Odometry:
    qx, qy, qz, qw = convert.quaternion_parts(pose.yaw)
    return msgs.Odometry(
        header=header(t, frame_id),
        child_frame_id="base_link",
        pose=msgs.PoseWithCovariance(pose=msgs.Pose(position=msgs.Point(pose.x, pose.y, 0.0), orientation=msgs.Quaternion(qx, qy, qz, qw))),
        twist=msgs.TwistWithCovariance(twist=msgs.Twist(linear=msgs.Vector3(x=linear), angular=msgs.Vector3(z=angular))),
    )


def imu_message(yaw: float | None, angular: float, t: float) -> msgs.Imu:
    if yaw is None:  # no orientation (REP 145: covariance[0] = -1)
        return msgs.Imu(header=header(t, "imu_link"), orientation_covariance=[-1.0] + [0.0] * 8, angular_velocity=msgs.Vector3(z=angular))
    qx, qy, qz, qw = convert.quaternion_parts(yaw)
    return msgs.Imu(header=header(t, "imu_link"), orientation=msgs.Quaternion(qx, qy, qz, qw), angular_velocity=msgs.Vector3(z=angular))


class SimRobotNode:
    """A ``SimWorld`` on DDS. ``run`` steps it in real time until ``stop`` is set."""

    def __init__(
        self, world, profile: Ros2Profile, domain_id: int = 0, fps: float = 10.0, watchdog_s: float = 0.5, interface: str | None = None
    ) -> None:
        self.world, self.profile, self.fps, self.watchdog_s = world, profile, fps, watchdog_s
        self.dp = dds.participant(domain_id, interface)
        t = profile.topics

        def writer(spec):
            return (
                dds.Writer(self.dp, spec.topic, msgs.BY_ROS_NAME[spec.type], spec.qos.reliability, max(spec.qos.depth, 1)) if spec else None
            )

        self.color, self.depth, self.info = writer(t.color), writer(t.depth), writer(t.camera_info)
        self.odom, self.imu, self.truth = writer(t.odom), writer(t.imu), writer(t.ground_truth)
        c = t.cmd_vel
        self.cmd = dds.LatestReader(self.dp, c.topic, msgs.BY_ROS_NAME[c.type], c.qos.depth)  # any writer's commands
        self.frames = 0
        self.commands_obeyed = 0
        self.watchdog_stops = 0
        self.camera_on = threading.Event()
        self.camera_on.set()  # cleared by a test to make the camera fall silent

    def _command(self) -> VelocityCommand:
        s = self.cmd.latest
        if s is None or time.monotonic() - s.received > self.watchdog_s:
            return VelocityCommand.stop()
        m = s.value
        return convert.command_of(m.twist if isinstance(m, msgs.TwistStamped) else m)

    def run(self, stop: threading.Event, seconds: float | None = None) -> None:
        from navigator.robot.sim.world import SimCamera

        w, camera = self.world, SimCamera(self.world)
        k = camera.intrinsics
        t0 = time.monotonic()
        next_frame = t0
        last = t0
        moving = False
        while not stop.is_set() and (seconds is None or time.monotonic() - t0 < seconds):
            now = time.monotonic()
            cmd = self._command()
            if (
                moving
                and cmd == VelocityCommand.stop()
                and self.cmd.latest is not None
                and now - self.cmd.latest.received > self.watchdog_s
            ):
                self.watchdog_stops += 1
            moving = cmd != VelocityCommand.stop()
            w.robot.set_command(cmd)
            w.step(min(max(now - last, 1e-4), 0.1))
            last = now
            stamp = time.time()
            b = w.robot
            self.odom.write(odometry_message(b.odom_pose, b.meas_linear, b.meas_angular, stamp))
            if self.imu is not None:
                self.imu.write(imu_message(b.imu_yaw(), b.meas_angular, stamp))
            if self.truth is not None:
                self.truth.write(odometry_message(b.pose, b.linear, b.angular, stamp, frame_id="field"))
            if now >= next_frame:
                next_frame += 1.0 / self.fps
                if now - next_frame > 0.5:
                    next_frame = now + 1.0 / self.fps  # far behind: do not burst
                if self.camera_on.is_set():
                    frame = camera.capture()
                    stamp = time.time()
                    self.color.write(image_message(frame.rgb, stamp))
                    if self.depth is not None and frame.depth is not None:
                        self.depth.write(depth_message(frame.depth, stamp, self.profile.depth_encoding))
                    if self.info is not None:
                        self.info.write(camera_info_message(k, stamp))
                    self.frames += 1
            time.sleep(max(0.0, 1.0 / ODOM_HZ - (time.monotonic() - now)))

    @property
    def distance(self) -> float:
        return self.world.robot.distance

    def summary(self) -> dict:
        p = self.world.robot.pose
        return {
            "frames": self.frames,
            "distance_m": round(self.distance, 3),
            "pose": [round(p.x, 3), round(p.y, 3), round(math.degrees(p.yaw), 2)],
            "damaged": len(self.world.damaged),
        }
