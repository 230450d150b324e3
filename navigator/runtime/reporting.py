"""The navigator's state messages built from one step: plain functions of what the step saw."""

from __future__ import annotations

import math

from navigator.core.messages import Behaviour, CmdMsg, Mode, NavigatorState, PerceptionMsg, PoseMsg, SensorMsg, TimingsMsg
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


def automation_fields(a, mode: Mode, det) -> dict:
    """The state's fields that the field automation reports (its status, its perception), or
    those of no automation: what the navigator is doing in its mode."""
    st = a.status if a is not None else None
    if mode is Mode.MANUAL:
        behaviour = Behaviour.MANUAL
    elif st is not None:
        behaviour = st.behaviour
    elif mode is Mode.DONE:
        behaviour = Behaviour.DONE
    else:
        behaviour = Behaviour.IDLE
    return {
        "behaviour": behaviour,
        "fsm_state": st.fsm_state if st is not None else None,
        "row_index": st.row_index if st is not None else 0,
        "direction": st.direction if st is not None else None,
        "direction_source": st.direction_source if st is not None else None,
        "perception": perception_msg(det, st, a.row_spacing if a is not None else None),
    }


def navigator_state(nav, now: float, sight, pose, odom, cmd, timings: TimingsMsg) -> NavigatorState:
    """The navigator's state after its step: what it did, saw and decided, for everyone who listens."""
    a, r, problem = nav.automation, nav.robot, nav.sensor_watch.problem
    gt = r.link.ground_truth()
    inputs = r.link.sensors()
    plan = a.planned_path(pose) if a is not None and nav.mode in (Mode.AUTO, Mode.PAUSED) else []
    return NavigatorState(
        t=now,
        frame=sight.frame.index if sight.frame is not None else None,
        mode=nav.mode,
        **automation_fields(a, nav.mode, sight.det),
        rows_done=nav.rows_done,
        pose=pose_msg(pose),
        pose_odom=pose_msg(odom),
        pose_true=pose_msg(gt) if gt is not None else None,
        cmd=CmdMsg(v=cmd.linear, w=cmd.angular),
        timings=timings,
        event=nav.last_event,
        warning=nav.warning,
        cause=nav.cause,
        manual_by=nav.manual_by,
        planned_path=in_frame_of(plan, pose, gt) if plan else None,
        robot=r.name,
        sensors=[SensorMsg(**s) for s in inputs] if inputs is not None else None,
        latency_ms=r.link.latency_ms(),
        sensor_fault=problem,
        fault_sensor=problem.sensor if problem is not None else None,
        notice=nav.notice,
        alerts=nav.watch.board.listed,
        progress=nav.progress.report(now, nav.rows_done, a),
    )
