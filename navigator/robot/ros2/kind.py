"""A ROS 2 robot as a robot kind: the robot protocols over DDS for a profile's topics, and the
supervisor's own zero-velocity writer on its velocity topic. Importing this module needs no
DDS; making the robot does (``cyclonedds``)."""

from __future__ import annotations

from typing import Any

from navigator.robot.kinds import KindOption, KindOptionError, RobotJob, RobotSetup, SafetyWriter, check_profile

DEFAULT_PROFILE = "sim-ros2"  # what a robot of this kind is when no profile is named (the simulator on DDS)


def profile_of(options: dict[str, Any]):
    """The options' robot profile (a ``Ros2Profile``)."""
    from navigator.robot.ros2.profile import load_profile

    return load_profile(options.get("robot_config") or DEFAULT_PROFILE)


class Ros2Kind:
    name = "ros2"
    help = "a ROS 2 robot over DDS"
    servable = True
    simulated_camera = False
    options = (
        KindOption(
            "--robot-config",
            {"metavar": "FILE", "default": None, "help": "ROS 2 robot profile: a TOML file or a shipped name (hexman, sim-ros2)"},
        ),
        KindOption("--domain-id", {"type": int, "default": 0, "help": "DDS domain (ROS_DOMAIN_ID, default 0)"}),
        KindOption(
            "--dds-interface",
            {
                "metavar": "NAME",
                "default": None,
                "help": "network interface of the robot (default: loopback only; $CYCLONEDDS_URI overrides)",
            },
        ),
    )

    @property
    def profile_schema(self) -> type:
        from navigator.robot.ros2.profile import Ros2Profile

        return Ros2Profile

    def check(self, options: dict[str, Any]) -> None:
        if options.get("robot_config") is None:
            raise KindOptionError("--robot ros2 needs --robot-config FILE.toml (or a shipped profile: hexman, sim-ros2)")
        if not 0 <= options.get("domain_id", 0) <= 232:
            raise KindOptionError("--domain-id must be 0-232 (ROS_DOMAIN_ID)")
        check_profile(profile_of, options, "the ROS 2 bridge")

    def describe(self, options: dict[str, Any]) -> str:
        return f"ROS 2 robot {options.get('robot_config') or DEFAULT_PROFILE}, DDS domain {options.get('domain_id', 0)}"

    def has_field_map(self, options: dict[str, Any]) -> bool:
        """A ROS 2 robot that publishes its true pose is the simulator: its field is the map."""
        return profile_of(options).topics.ground_truth is not None

    def make(self, job: RobotJob, options: dict[str, Any]) -> RobotSetup:
        from navigator.robot.ros2.bridge import ros2_robot

        profile = profile_of(options)
        robot, _ = ros2_robot(profile, options.get("domain_id", 0), options.get("dds_interface"))
        field = None
        if profile.topics.ground_truth is not None:
            from navigator.robot.sim.field import generate_field, load_field_config

            field = generate_field(load_field_config(job.field), job.seed)
        return RobotSetup(robot, field=field, close=robot.drive.close)

    def safety(self, options: dict[str, Any]) -> SafetyWriter:
        from navigator.robot.ros2.safety import ZeroVelocity

        return ZeroVelocity(profile_of(options), options.get("domain_id", 0), options.get("dds_interface"))


KIND = Ros2Kind()
