"""The two motions of the headland: hold a line of the row frame, and turn on the spot."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from navigator.robot.protocols import Pose2D, VelocityCommand, wrap_angle

if TYPE_CHECKING:
    from navigator.behaviour.switch.plan import RowSwitchConfig


def hold_line_command(
    pose: Pose2D, heading: float, lateral_error: float, v: float, heading_gain: float = 1.5, lateral_gain: float = 1.5
) -> VelocityCommand:
    """Drive along a line in direction ``heading``; ``lateral_error`` is the signed distance of
    the robot left of the line (seen facing ``heading``). Steers against both errors."""
    correction = max(-0.35, min(0.35, lateral_gain * lateral_error))
    err = wrap_angle(heading - correction - pose.yaw)
    return VelocityCommand(v, max(-0.5, min(0.5, heading_gain * err)))


def turn_command(pose: Pose2D, target: float, c: RowSwitchConfig) -> tuple[VelocityCommand, bool]:
    """Turn on the spot towards heading ``target``; True once within the tolerance."""
    err = wrap_angle(target - pose.yaw)
    if abs(err) < math.radians(c.turn_tolerance_deg):
        return VelocityCommand.stop(), True
    w = max(-c.turn_rate, min(c.turn_rate, c.turn_gain * err))
    if abs(w) < c.turn_min_rate:
        w = math.copysign(c.turn_min_rate, err)
    return VelocityCommand(0.0, w), False
