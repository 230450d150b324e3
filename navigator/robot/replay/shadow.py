"""The replay's shadow robot: a camera that shows the recorded frame, a drive that drives
nothing, and odometry from the recording."""

from __future__ import annotations

from navigator.core.clock import SimClock
from navigator.core.geometry import CameraIntrinsics
from navigator.robot.profile import RobotProfile
from navigator.robot.protocols import CameraFrame, OdometryReading, Pose2D, VelocityCommand
from navigator.robot.replay.recordings import RecordedFrame
from navigator.robot.robot import Robot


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
    """The recording's odometry where it has some. Without (a video, a folder of images) nothing
    measures the robot's motion: the reading says so and stands still. The navigator's own
    commands were never carried out, so integrating them (as this once did) turned the expected
    row away from the real one and the row was refused on two frames of three."""

    def __init__(self, camera: ReplayCamera, drive: ShadowDrive, clock: SimClock) -> None:
        self.camera, self.drive, self.clock = camera, drive, clock

    def read(self) -> OdometryReading:
        f = self.camera.frame
        if f is not None and f.odometry is not None:
            return f.odometry
        return OdometryReading(self.clock.now(), Pose2D(0.0, 0.0, 0.0), 0.0, 0.0, motion_known=False)


def shadow_robot(profile: RobotProfile | None = None) -> Robot:
    """The shadow robot of a replay, with the camera mount, intrinsics (where the recording has
    none), body and limits of ``profile`` (a default robot's without one). Its clock is the
    recording's: the replay advances it to each frame's stamp."""
    p = profile or RobotProfile(name="default")
    clock = SimClock()
    camera, drive = ReplayCamera(p.mount.camera_mount(), p.intrinsics.camera_intrinsics() if p.intrinsics else None), ShadowDrive()
    robot = Robot(camera=camera, odometry=ReplayOdometry(camera, drive, clock), drive=drive, clock=clock, name="replay")
    robot.length, robot.width = p.body.length, p.body.width
    if profile is not None:
        robot.max_linear, robot.max_angular = p.limits.max_linear, p.limits.max_angular
    return robot
