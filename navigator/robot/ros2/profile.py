"""ROS 2 robot profiles: what every robot profile has (``navigator.robot.profile``) plus the
topics, their QoS and timeouts, in one TOML file validated by pydantic. ``hexman`` (the
paper's robot) and ``sim-ros2`` (the simulator as a ROS 2 robot) ship with rownav;
``docs/ROBOTS.md`` explains every field."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, ValidationError, field_validator, model_validator

from navigator.robot.profile import ProfileError, RobotProfile, Strict, first_error, load_profile_file

__all__ = ["COLOUR_TYPES", "COMMAND_TYPES", "ProfileError", "Ros2Profile", "Topic", "TopicQos", "Topics", "load_profile", "profile_names"]

PROFILE_DIR = Path(__file__).parent / "profiles"

COLOUR_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
COMMAND_TYPES = ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped")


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
    # rownav's own, so that a ROS user sees and stops it with their own tools
    diagnostics: Topic | None = _topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "reliable", 10)
    planned_path: Topic | None = _topic("/rownav/planned_path", "nav_msgs/msg/Path", "reliable", 1)
    estop: Topic | None = _topic("/rownav/estop", "std_msgs/msg/Bool", "reliable", 10)  # true latches the e-stop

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
            ("diagnostics", self.diagnostics, ("diagnostic_msgs/msg/DiagnosticArray",)),
            ("planned_path", self.planned_path, ("nav_msgs/msg/Path",)),
            ("estop", self.estop, ("std_msgs/msg/Bool",)),
        ]
        for name, t, allowed in checks:
            if t is not None and t.type not in allowed:
                raise ValueError(f"{name}.type {t.type!r} must be one of {', '.join(allowed)}")
        return self


class Timeouts(Strict):
    camera_s: float = Field(0.5, gt=0, le=30)  # no frame for this long: stop, fault
    odom_s: float = Field(0.5, gt=0, le=30)
    imu_s: float = Field(1.0, gt=0, le=30)  # an IMU gone quiet is not a fault: its heading is not used
    frame_max_age_s: float = Field(0.5, gt=0, le=30)  # an older frame (by its stamp) is not steered on
    discovery_s: float = Field(5.0, gt=0, le=60)  # a start waits this long for the first sample of the camera and odometry


class Ros2Profile(RobotProfile):
    """A ROS 2 robot: what every robot has, plus its topics and their QoS, the depth encoding,
    the command rate and frame, and the inputs' timeouts."""

    topics: Topics = Topics()
    depth_encoding: Literal["auto", "16UC1", "32FC1"] = "auto"
    command_rate_hz: float = Field(20.0, ge=1, le=200)
    command_frame_id: str = "base_link"  # header.frame_id of a TwistStamped
    timeouts: Timeouts = Timeouts()

    @property
    def command_stamped(self) -> bool:
        return self.topics.cmd_vel.type == "geometry_msgs/msg/TwistStamped"

    def with_topics(self, **overrides: str | None) -> Ros2Profile:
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
            raise ProfileError(f"profile {self.name}: {first_error(exc)}") from exc


def profile_names() -> list[str]:
    return sorted(p.stem for p in PROFILE_DIR.glob("*.toml"))


def load_profile(name_or_path: str) -> Ros2Profile:
    """A shipped profile by name (``hexman``, ``sim-ros2``) or a TOML file."""
    return load_profile_file(Ros2Profile, name_or_path, PROFILE_DIR)
