"""The row switching machine driven by scripted perception and an ideal robot."""

from __future__ import annotations

import math

from navigator.behaviour.switch.machine import RowSwitcher
from navigator.behaviour.switch.plan import SwitchInput, SwitchPlan
from navigator.core.messages import RowSwitchState
from navigator.robot.protocols import Pose2D

S = RowSwitchState
DT = 0.1


def plan(**kw) -> SwitchPlan:
    """A switch whose row ended where the earlier row on its headland did (the usual case)."""
    base = dict(side="left", row_heading=0.0, origin=(0.0, 0.0), eor_along=6.0, bottom_view=1.24, headland_end=6.0)
    base.update(kw)
    return SwitchPlan(**base)


class IdealRobot:
    """Unicycle that does exactly what it is told."""

    def __init__(self, pose: Pose2D) -> None:
        self.pose = pose

    def apply(self, cmd, dt=DT) -> Pose2D:
        p = self.pose
        yaw = p.yaw + cmd.angular * dt
        self.pose = Pose2D(p.x + cmd.linear * dt * math.cos(yaw), p.y + cmd.linear * dt * math.sin(yaw), yaw)
        return self.pose


def run(sw: RowSwitcher, robot: IdealRobot, script, max_steps=2000):
    """Step the machine; ``script(state, pose)`` returns the SwitchInput extras for that step."""
    states, events = [sw.state], []
    for _ in range(max_steps):
        extra = script(sw.state, robot.pose)
        out = sw.step(SwitchInput(DT, robot.pose, **extra))
        events.extend(e for e in (out.event, out.warning) if e)
        if states[-1] != out.state:
            states.append(out.state)
        if not sw.active:
            break
        robot.apply(out.cmd)
    return states, events


def good_script(next_row_y=0.6, similarity_drop_x=4.76):
    """R of the next row at the EOR; similarity falls once the robot centre passes the point
    where the EOR leaves the image; the row shows up again in G."""

    def script(state, pose):
        if state is S.A_EOR_DETECTED:
            return {"row_found": True, "reentry": (6.0, next_row_y)}
        if state is S.B_EXIT_ROW:
            return {"similarity": 0.02 if pose.x >= similarity_drop_x else 0.6}
        if state is S.G_REENTER:
            return {"row_found": True, "steer": 0.0}
        return {}

    return script
