"""Robot profiles: what rownav must know of a ROS 2 robot, in one TOML file validated by
pydantic. ``hexman`` (the paper's robot) and ``sim-ros2`` (the simulator as a ROS 2 robot)
ship with rownav; ``docs/ROBOTS.md`` explains every field."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import tomllib
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from navigator.core.geometry import CameraIntrinsics, CameraMount

PROFILE_DIR = Path(__file__).parent / "profiles"

COLOUR_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
COMMAND_TYPES = ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped")


class ProfileError(ValueError):
    """A profile that cannot be read or is invalid: one line naming the file and the field."""


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TopicQos(Strict):
    reliability: Literal["best_effort", "reliable"] = "best_effort"
    depth: int = Field(1, ge=1, le=100)


class Topic(Strict):
    topic: str
    type: str
    qos: TopicQos = TopicQos()

    @field_validator("topic")
    @classmethod
    def _ros_name(cls, v: str) -> str:
        parts = v.split("/")
        if not v.startswith("/") or len(v) < 2 or any(not p or not all(c.isalnum() or c == "_" for c in p) for p in parts[1:]):
            raise ValueError(f"{v!r} is not a ROS topic name (/a/b_c: letters, digits, _)")
        return v


def _topic(topic: str, type_: str, reliability: str = "best_effort", depth: int = 1) -> Topic:
    return Topic(topic=topic, type=type_, qos=TopicQos(reliability=reliability, depth=depth))


class Topics(Strict):
    color: Topic = _topic("/camera/color/image_raw", "sensor_msgs/msg/Image")
    depth: Topic | None = _topic("/camera/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image")
    camera_info: Topic | None = _topic("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo")
    odom: Topic = _topic("/odom", "nav_msgs/msg/Odometry")
    imu: Topic | None = _topic("/imu/data", "sensor_msgs/msg/Imu")
    cmd_vel: Topic = _topic("/cmd_vel", "geometry_msgs/msg/Twist", "reliable", 10)
    ground_truth: Topic | None = None  # simulator only: the true pose, for the figures of a run

    @model_validator(mode="after")
    def _types(self) -> Topics:
        checks = [
            ("color", self.color, COLOUR_TYPES),
            ("depth", self.depth, ("sensor_msgs/msg/Image",)),
            ("camera_info", self.camera_info, ("sensor_msgs/msg/CameraInfo",)),
            ("odom", self.odom, ("nav_msgs/msg/Odometry",)),
            ("imu", self.imu, ("sensor_msgs/msg/Imu",)),
            ("cmd_vel", self.cmd_vel, COMMAND_TYPES),
            ("ground_truth", self.ground_truth, ("nav_msgs/msg/Odometry",)),
        ]
        for name, t, allowed in checks:
            if t is not None and t.type not in allowed:
                raise ValueError(f"{name}.type {t.type!r} must be one of {', '.join(allowed)}")
        return self


class Mount(Strict):
    height: float = Field(0.75, gt=0, le=5)  # m, lens above the ground
    pitch_deg: float = Field(17.0, gt=0, lt=90)  # down from horizontal
    lateral: float = Field(0.0, ge=-2, le=2)  # m, left of the robot's centre line
    forward: float = Field(0.28, ge=-2, le=3)  # m, ahead of the robot's centre

    def camera_mount(self) -> CameraMount:
        return CameraMount(forward=self.forward, lateral=self.lateral, height=self.height, pitch_deg=self.pitch_deg)


class Intrinsics(Strict):
    width: int = Field(640, gt=0)
    height: int = Field(480, gt=0)
    fx: float = Field(gt=0)
    fy: float = Field(gt=0)
    cx: float
    cy: float

    def camera_intrinsics(self) -> CameraIntrinsics:
        return CameraIntrinsics(self.width, self.height, self.fx, self.fy, self.cx, self.cy)


class Body(Strict):
    length: float = Field(0.526, gt=0, le=10)  # m
    width: float = Field(0.507, gt=0, le=10)  # m
    wheel_track: float = Field(0.42, gt=0, le=10)  # m, left-right wheel centre distance


class Limits(Strict):
    max_linear: float = Field(1.0, gt=0, le=10)  # m/s
    max_angular: float = Field(1.5, gt=0, le=10)  # rad/s
    max_linear_accel: float = Field(0.8, gt=0, le=50)  # m/s^2
    max_angular_accel: float = Field(3.0, gt=0, le=100)  # rad/s^2


class Timeouts(Strict):
    camera_s: float = Field(0.5, gt=0, le=30)  # no frame for this long: stop, fault
    odom_s: float = Field(0.5, gt=0, le=30)
    imu_s: float = Field(1.0, gt=0, le=30)  # an IMU gone quiet is not a fault: its heading is not used
    frame_max_age_s: float = Field(0.5, gt=0, le=30)  # an older frame (by its stamp) is not steered on


class RobotProfile(Strict):
    name: str
    description: str = ""
    topics: Topics = Topics()
    mount: Mount = Mount()
    intrinsics: Intrinsics | None = None  # used when no CameraInfo arrives
    depth_encoding: Literal["auto", "16UC1", "32FC1"] = "auto"
    body: Body = Body()
    limits: Limits = Limits()
    command_rate_hz: float = Field(20.0, ge=1, le=200)
    command_frame_id: str = "base_link"  # header.frame_id of a TwistStamped
    timeouts: Timeouts = Timeouts()

    @property
    def command_stamped(self) -> bool:
        return self.topics.cmd_vel.type == "geometry_msgs/msg/TwistStamped"

    def with_topics(self, **overrides: str | None) -> RobotProfile:
        """This profile with some topic names replaced (``color="/cam/image"``)."""
        topics = self.topics.model_dump()
        for key, name in overrides.items():
            if name is None:
                continue
            if topics.get(key) is None:
                raise ProfileError(f"profile {self.name}: no {key} topic to rename")
            topics[key]["topic"] = name
        try:
            return self.model_copy(update={"topics": Topics(**topics)})
        except ValidationError as exc:
            raise ProfileError(f"profile {self.name}: {_first_error(exc)}") from exc


def profile_names() -> list[str]:
    return sorted(p.stem for p in PROFILE_DIR.glob("*.toml"))


def _first_error(exc: ValidationError) -> str:
    e = exc.errors()[0]
    loc = ".".join(str(p) for p in e["loc"])
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        return f"{loc}: unknown key"
    got = e.get("input")
    shown = f" (got {got!r})" if got is not None and not isinstance(got, dict) and e["type"] != "value_error" else ""
    return f"{loc}: {msg}{shown}" if loc else msg


def load_profile(name_or_path: str) -> RobotProfile:
    """A shipped profile by name (``hexman``, ``sim-ros2``) or a TOML file."""
    path = Path(name_or_path)
    if not path.suffix:
        path = PROFILE_DIR / f"{name_or_path}.toml"
        if not path.exists():
            raise ProfileError(f"unknown robot profile {name_or_path!r}; shipped profiles: {', '.join(profile_names())}")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise ProfileError(f"{path}: no such robot profile") from exc
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ProfileError(f"{path}: invalid TOML: {exc}") from exc
    except OSError as exc:
        raise ProfileError(f"{path}: cannot read: {exc.strerror}") from exc
    data.setdefault("name", path.stem)
    try:
        return RobotProfile(**data)
    except ValidationError as exc:
        raise ProfileError(f"{path}: {_first_error(exc)}") from exc
