"""What every robot profile says, whatever carries its data: where the camera sits, its
intrinsics when the robot does not send them, the body and the limits. A transport adds its
own part (``navigator.robot.ros2.profile``: topics and QoS). Profiles are TOML validated by
pydantic; an error is one line naming the file and the field."""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

import tomllib
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from navigator.core.geometry import CameraIntrinsics, CameraMount
from navigator.robot.body import HEXMAN, RobotBody


class ProfileError(ValueError):
    """A profile that cannot be read or is invalid: one line naming the file and the field."""


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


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
    length: float = Field(HEXMAN.length, gt=0, le=10)  # m
    width: float = Field(HEXMAN.width, gt=0, le=10)  # m
    wheel_track: float = Field(0.42, gt=0, le=10)  # m, left-right wheel centre distance

    def robot_body(self) -> RobotBody:
        return RobotBody(self.length, self.width)


class Limits(Strict):
    max_linear: float = Field(1.0, gt=0, le=10)  # m/s
    max_angular: float = Field(1.5, gt=0, le=10)  # rad/s
    max_linear_accel: float = Field(0.8, gt=0, le=50)  # m/s^2
    max_angular_accel: float = Field(3.0, gt=0, le=100)  # rad/s^2


class RobotProfile(Strict):
    """What every robot has: its camera's mount (and intrinsics, where the robot sends none),
    its body and its limits."""

    name: str
    description: str = ""
    mount: Mount = Mount()
    intrinsics: Intrinsics | None = None  # used when the robot sends no camera calibration
    body: Body = Body()
    limits: Limits = Limits()


def first_error(exc: ValidationError) -> str:
    """A pydantic error as one line: the field's dotted path and what is wrong with it."""
    e = exc.errors()[0]
    loc = ".".join(str(p) for p in e["loc"])
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        return f"{loc}: unknown key"
    got = e.get("input")
    shown = f" (got {got!r})" if got is not None and not isinstance(got, dict) and e["type"] != "value_error" else ""
    return f"{loc}: {msg}{shown}" if loc else msg


P = TypeVar("P", bound=RobotProfile)


def load_profile_file(schema: type[P], name_or_path: str, shipped: Path) -> P:
    """A profile of ``schema``: a shipped one by name (a TOML file in ``shipped``) or a TOML file."""
    path = Path(name_or_path)
    if not path.suffix:
        path = shipped / f"{name_or_path}.toml"
        if not path.exists():
            names = ", ".join(sorted(p.stem for p in shipped.glob("*.toml")))
            raise ProfileError(f"unknown robot profile {name_or_path!r}; shipped profiles: {names}")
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
        return schema(**data)
    except ValidationError as exc:
        raise ProfileError(f"{path}: {first_error(exc)}") from exc
