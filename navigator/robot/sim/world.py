"""The simulated robot in its field: one object stepping physics on a simulated clock, and
the camera / odometry / drive twins that perception and behaviours talk to."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from navigator.core.clock import SimClock
from navigator.core.geometry import CameraIntrinsics, CameraMount
from navigator.robot.link import NullLink
from navigator.robot.protocols import CameraFrame, OdometryReading, Pose2D, VelocityCommand
from navigator.robot.robot import Robot
from navigator.robot.sim.field import Field, FieldConfig, generate_field
from navigator.robot.sim.kinematics import RobotConfig, SkidSteerRobot, SlipConfig
from navigator.robot.sim.render import FieldRenderer, RenderedFrame, default_intrinsics


@dataclass
class SimWorld:
    field: Field
    robot: SkidSteerRobot
    renderer: FieldRenderer
    clock: SimClock = field(default_factory=SimClock)
    physics_dt: float = 1 / 60
    damaged: set[tuple[int, int]] = field(default_factory=set)
    frame_index: int = 0
    last_render: RenderedFrame | None = None
    disturber: object | None = None  # navigator.robot.sim.disturb.Disturber, when disturbances are asked for
    damage_times: dict = field(default_factory=dict)  # (row, slot) -> the world's time the plant was first touched

    @classmethod
    def create(
        cls,
        config: FieldConfig,
        seed: int = 0,
        start: Pose2D | None = None,
        intrinsics: CameraIntrinsics | None = None,
        mount: CameraMount | None = None,
        robot: RobotConfig | None = None,
        slip: SlipConfig | None = None,
        look: str = "stylised",
    ) -> SimWorld:
        f = generate_field(config, seed)
        if slip is None:
            u = config.uneven_headland
            slip = SlipConfig(turn_drift=0.05 * u.strength if u.enabled else 0.0)
        pose = start or start_pose(f)
        bot = SkidSteerRobot(pose=pose, config=robot or RobotConfig(), slip=slip, seed=seed)
        return cls(f, bot, FieldRenderer(f, intrinsics or default_intrinsics(), mount, look=look))

    # -- physics -------------------------------------------------------------------------
    def step(self, dt: float) -> None:
        """Advance the world by dt seconds in physics sub-steps."""
        n = max(1, int(np.ceil(dt / self.physics_dt - 1e-9)))
        h = dt / n
        u = self.field.config.uneven_headland
        for _ in range(n):
            on_headland = self.field.in_headland(self.robot.pose.x)
            before = self.robot.pose
            self.robot.step(h, on_headland, u.strength if u.enabled else 0.0)
            if self.disturber is not None:
                self.disturber.after_substep(before, h)
            self._count_damage()
            self.clock.advance(h)

    def _count_damage(self) -> None:
        f, c = self.field, self.robot.config
        wheels = self.robot.wheel_positions()
        i = f.nearest_row(wheels[:, 0], wheels[:, 1])
        j0 = np.rint(wheels[:, 0] / f.config.seed_spacing).astype(int)
        slots = f.plant_x.shape[1]
        reach = c.wheel_width / 2 + 0.015
        for w in range(len(wheels)):
            for dj in (-1, 0, 1):
                j = j0[w] + dj
                if not (0 <= j < slots) or not f.present[i[w], j]:
                    continue
                px = f.plant_x[i[w], j]
                py = f.row_y(i[w], px) + f.plant_dy[i[w], j]
                if np.hypot(wheels[w, 0] - px, wheels[w, 1] - py) < reach:
                    self.damaged.add((int(i[w]), int(j)))
                    self.damage_times.setdefault((int(i[w]), int(j)), self.clock.now())

    # -- sensing -------------------------------------------------------------------------
    def render(self) -> RenderedFrame:
        self.last_render = self.renderer.render(self.robot.pose, self.frame_index)
        self.frame_index += 1
        return self.last_render

    def ground_truth_row(self) -> tuple[float | None, float | None, float | None]:
        return self.renderer.ground_truth(self.robot.pose)


CORNERS = ("S1", "S2", "S3", "S4")


def corner_start(f, corner: str) -> Pose2D:
    """The robot's start at a corner (S1: first row, start end; S2: last row, start end; S3:
    last row, far end; S4: first row, far end), facing into the row, 0.3 m before it."""
    c = f.config
    last = f.rows - 1
    row, at_start = {"S1": (0, True), "S2": (last, True), "S3": (last, False), "S4": (0, False)}[corner]
    x = -0.3 if at_start else c.row_length + 0.3
    xr = 0.0 if at_start else c.row_length
    return Pose2D(x, float(f.row_y(row, xr)), 0.0 if at_start else math.pi)


def row_start(f, corner: str, row: int) -> Pose2D:
    """The start of the field run's ``row``-th row (1-based, sown rows only) from ``corner``: rows
    are driven from the corner's edge across the field, each the other way from the last, and
    the robot stands 0.3 m before the row, facing into it (row 1: ``corner_start``)."""
    sown = f.sown_rows
    if not 1 <= row <= len(sown):
        raise ValueError(f"row {row}: the field has {len(sown)} rows to drive")
    first = corner_start(f, corner)
    from_low = corner in ("S1", "S4")
    i = sown[row - 1] if from_low else sown[len(sown) - row]
    at_start = (corner in ("S1", "S2")) == (row % 2 == 1)
    c = f.config
    x = -0.3 if at_start else c.row_length + 0.3
    xr = 0.0 if at_start else c.row_length
    pose = Pose2D(x, float(f.row_y(i, xr)), 0.0 if at_start else math.pi)
    return first if row == 1 else pose


def start_pose(f: Field, row: int = 0, x: float = -0.3, heading: float = 0.0, lateral: float = 0.0) -> Pose2D:
    """A pose on row ``row``'s centre line at ``x`` (default: just before the row starts)."""
    return Pose2D(x, float(f.row_y(row, max(0.0, x))) + lateral, heading)


class SimCamera:
    def __init__(self, world: SimWorld) -> None:
        self.world = world

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self.world.renderer.k

    @property
    def mount(self) -> CameraMount:
        return self.world.renderer.mount

    def capture(self) -> CameraFrame:
        idx = self.world.frame_index
        r = self.world.render()
        return CameraFrame(idx, self.world.clock.now(), r.rgb, r.depth, self.intrinsics)


class SimOdometry:
    def __init__(self, world: SimWorld) -> None:
        self.world = world

    def read(self) -> OdometryReading:
        b = self.world.robot
        return OdometryReading(self.world.clock.now(), b.odom_pose, b.meas_linear, b.meas_angular, b.imu_yaw())


class SimDrive:
    def __init__(self, world: SimWorld) -> None:
        self.world = world

    def send(self, command: VelocityCommand) -> None:
        self.world.robot.set_command(command)

    def stop(self) -> None:
        self.world.robot.set_command(VelocityCommand.stop())


class SimLink(NullLink):
    """The simulated robot's link: its world advances with the navigator's steps and knows the
    true pose; nothing is on a wire."""

    simulated = True

    def __init__(self, world: SimWorld, corner: str = "S1") -> None:
        self.world = world
        self.corner = corner  # the corner the field run starts from: row k is counted from it

    def advance(self, dt: float) -> None:
        self.world.step(dt)

    def ground_truth(self) -> Pose2D | None:
        return self.world.robot.pose

    def place(self, row: int) -> str | None:
        """The simulator's hand: the robot set down, standing, at the start of row ``row``."""
        try:
            pose = row_start(self.world.field, self.corner, row)
        except ValueError as exc:
            return str(exc)
        self.world.robot.place(pose)
        return None


def sim_robot(world: SimWorld, corner: str = "S1") -> Robot:
    """The simulated twin of a robot in a ``SimWorld``."""
    c = world.robot.config
    return Robot(
        camera=SimCamera(world),
        odometry=SimOdometry(world),
        drive=SimDrive(world),
        clock=world.clock,
        max_linear=c.max_linear,
        max_angular=c.max_angular,
        length=c.length,
        width=c.width,
        link=SimLink(world, corner),
        name="sim",
    )
