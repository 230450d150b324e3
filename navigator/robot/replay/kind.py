"""A recording as a robot kind: the shadow robot that plays recorded frames to the navigator
and drives nothing (``rownav replay``). Its profile gives the camera mount, the body and, for
a bag, the topics; a video or a folder of images needs none."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from navigator.robot.kinds import InProcessSafety, KindOption, KindOptionError, RobotJob, RobotSetup, SafetyWriter, check_profile

BAG_PROFILE = "hexman"  # the topics a bag is read with when no profile is named


def is_bag(path: Path) -> bool:
    return path.is_dir() and (path / "metadata.yaml").exists() or path.suffix in (".mcap", ".db3")


def profile_of(options: dict[str, Any]):
    """The options' profile: the one named, else hexman's for a bag (its topics), else none."""
    name, path = options.get("robot_config"), options.get("path")
    if name is None and not (path is not None and is_bag(Path(path))):
        return None
    from navigator.robot.ros2.profile import load_profile

    return load_profile(name or BAG_PROFILE)


class ReplayKind:
    name = "replay"
    help = "a recording (rosbag2, video, images) played to the navigator, driving nothing"
    servable = False
    simulated_camera = False
    options = (
        KindOption(
            "--robot-config",
            {"default": None, "metavar": "FILE", "help": "robot profile: topics, camera mount, depth encoding (default: hexman)"},
        ),
        KindOption("--camera-topic", {"default": None, "metavar": "T", "help": "colour image topic in the bag (default: the profile's)"}),
        KindOption("--depth-topic", {"default": None, "metavar": "T", "help": "aligned depth topic in the bag (default: the profile's)"}),
        KindOption(
            "--fps",
            {
                "type": float,
                "default": None,
                "help": "frame rate of a folder of images, or to override a video's (default 10 / the video's)",
            },
        ),
    )

    @property
    def profile_schema(self) -> type:
        from navigator.robot.ros2.profile import Ros2Profile

        return Ros2Profile

    def check(self, options: dict[str, Any]) -> None:
        fps = options.get("fps")
        if fps is not None and not 0.5 <= fps <= 120:
            raise KindOptionError("--fps must be between 0.5 and 120")
        check_profile(profile_of, options, "replaying a bag")

    def describe(self, options: dict[str, Any]) -> str:
        return f"replay of {options.get('path')}"

    def has_field_map(self, options: dict[str, Any]) -> bool:
        return False

    def make(self, job: RobotJob, options: dict[str, Any]) -> RobotSetup:
        from navigator.robot.replay.shadow import shadow_robot

        return RobotSetup(shadow_robot(profile_of(options)))

    def safety(self, options: dict[str, Any]) -> SafetyWriter:
        return InProcessSafety()  # it drives nothing


KIND = ReplayKind()
