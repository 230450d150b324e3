"""The navigator's state messages built from one step: plain functions of what the step saw."""

from __future__ import annotations

import math

from navigator.core.messages import PerceptionMsg, PoseMsg
from navigator.robot.protocols import Pose2D


def num(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def pose_msg(p: Pose2D) -> PoseMsg:
    return PoseMsg(x=p.x, y=p.y, yaw=p.yaw)


def _row_fields(line, eor_y, height: int) -> dict:
    return dict(
        row_found=True,
        A=(num(line.anchor_x), num(line.anchor_y)),
        P_r=(num(line.bottom_x), float(height - 1)),
        top_x=num(line.top_x),
        dtheta_deg=num(line.angle_deg),
        dl_px=num(line.offset_px),
        eor_y=num(eor_y),
    )


def perception_msg(det, status, row_spacing: float | None) -> PerceptionMsg:
    """This step's perception: the frame's own detection, or, with an automation, the row its
    behaviour trusts (TSM's, or tracked when TSM jumped to a neighbour), and what it measured."""
    fields: dict = {}
    if det is not None:
        o_f = det.turn.o_f
        fields.update(o_f=num(o_f) if math.isfinite(o_f) else None, turn=det.turn.turn, image_size=(det.width, det.height))
        if status is None and det.line.found:
            fields.update(_row_fields(det.line, det.eor_y, det.height))
        elif status is None:
            fields.update(eor_y=num(det.eor_y))
        elif status.view is not None:
            fields.update(_row_fields(status.view.line, status.view.eor_y, det.height), row_source=status.view.source)
    if status is not None:
        fields.update(
            eor_distance_m=status.eor_distance if det is not None else None,
            eor_doubted=status.eor_doubted,
            lateral_m=status.lateral_m if det is not None else None,
            heading_error_deg=status.heading_error_deg if det is not None else None,
            reentry=status.reentry_px,
            d_r=status.d_r,
            row_spacing_m=row_spacing,
            similarity=status.similarity,
        )
    return PerceptionMsg(**fields)


def in_frame_of(points: list[tuple[float, float]], pose: Pose2D, truth: Pose2D | None) -> list[tuple[float, float]]:
    """Points of the odometry frame in the frame the views draw the robot in: the true one when
    simulated (moved by the current odometry error), else the odometry frame itself."""
    if truth is None:
        return [(float(x), float(y)) for x, y in points]
    dyaw = truth.yaw - pose.yaw
    c, s = math.cos(dyaw), math.sin(dyaw)
    return [(truth.x + c * (x - pose.x) - s * (y - pose.y), truth.y + s * (x - pose.x) + c * (y - pose.y)) for x, y in points]
