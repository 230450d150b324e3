"""What rownav says and hears on a ROS 2 robot beyond the sensors and the velocity command, so
that a ROS user sees and stops it with their own tools: ``/diagnostics`` at 1 Hz (the navigator
and each input), the switch's planned path as ``nav_msgs/Path``, and an e-stop input
(``std_msgs/Bool``: true latches rownav's e-stop; only the dashboard or the API resets it).
Topic names and QoS come from the profile; a topic set to none is neither sent nor heard."""

from __future__ import annotations

import math
import threading
import time

from navigator.core.messages import Mode, NavigatorState
from navigator.robot.ros2 import convert, dds, msgs

DIAGNOSTICS_PERIOD_S = 1.0
PATH_PERIOD_S = 1.0  # the planned path is sent when it changes, and at least this often
OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs/DiagnosticStatus levels
STATUS_LEVEL = {"ok": OK, "waiting": WARN, "silent": ERROR}


def _stamp(t: float) -> msgs.Time:
    sec, ns = convert.stamp_parts(t)
    return msgs.Time(sec, ns)


def _values(**kv) -> list[msgs.KeyValue]:
    return [msgs.KeyValue(k, "" if v is None else str(v)) for k, v in kv.items()]


def navigator_status(state: NavigatorState) -> msgs.DiagnosticStatus:
    """The navigator as one diagnostic status: its mode, what it does, the row, and the cause."""
    if state.mode in (Mode.FAULT, Mode.ESTOP):
        level = ERROR
    elif state.mode is Mode.PAUSED or state.sensor_fault or state.notice is not None:
        level = WARN
    else:
        level = OK
    message = state.cause or state.sensor_fault or (state.notice.message if state.notice else "") or state.event
    values = _values(
        mode=state.mode.value,
        behaviour=state.behaviour.value,
        switch_state=state.fsm_state,
        row=state.row_index + 1,
        rows_done=state.rows_done,
        cause=state.cause,
        sensor_fault=state.sensor_fault,
        latency_ms=None if state.latency_ms is None else round(state.latency_ms, 1),
    )
    return msgs.DiagnosticStatus(level=level, name="rownav: navigator", message=message[:200], hardware_id="rownav", values=values)


def sensor_statuses(state: NavigatorState) -> list[msgs.DiagnosticStatus]:
    """Each input of the robot: its rate and age, and whether it is waiting, ok or silent."""
    out = []
    for s in state.sensors or []:
        values = _values(topic=s.topic, rate_hz=s.rate_hz, age_s=s.age_s, publishers=s.publishers, status=s.status)
        out.append(msgs.DiagnosticStatus(level=STATUS_LEVEL.get(s.status, WARN), name=f"rownav: input {s.name}", message=s.status,
                                         hardware_id="rownav", values=values))  # fmt: skip
    return out


def path_message(state: NavigatorState, now: float) -> msgs.Path:
    frame = "odom" if state.pose_true is None else "field"  # the planned path is in the frame the robot is drawn in
    header = msgs.Header(stamp=_stamp(now), frame_id=frame)
    poses = []
    pts = state.planned_path or []
    for i, (x, y) in enumerate(pts):
        nx, ny = pts[min(i + 1, len(pts) - 1)] if len(pts) > 1 else (x + 1.0, y)
        if i == len(pts) - 1 and i > 0:
            nx, ny = 2 * x - pts[i - 1][0], 2 * y - pts[i - 1][1]
        yaw = math.atan2(ny - y, nx - x)
        pose = msgs.Pose(position=msgs.Point(x=x, y=y), orientation=msgs.Quaternion(z=math.sin(yaw / 2), w=math.cos(yaw / 2)))
        poses.append(msgs.PoseStamped(header=header, pose=pose))
    return msgs.Path(header=header, poses=poses)


class RosOutputs:
    """The diagnostics and planned-path writers, and the e-stop reader, of one participant."""

    def __init__(self, dp, topics) -> None:
        def writer(t):
            return dds.Writer(dp, t.topic, msgs.BY_ROS_NAME[t.type], t.qos.reliability, t.qos.depth) if t is not None else None

        self.diagnostics, self.path = writer(topics.diagnostics), writer(topics.planned_path)
        self.estop_topic = topics.estop.topic if topics.estop is not None else None
        self._estop_wanted = threading.Event()  # a true came (and is not yet acted on)
        self._estop = None
        if topics.estop is not None:
            self._estop = dds.LatestReader(dp, topics.estop.topic, msgs.Bool, topics.estop.qos.depth, on_samples=self._on_estop)
        self._diag_t = self._path_t = -math.inf
        self._last_path: list | None = None

    def _on_estop(self, samples) -> None:
        if any(bool(m.data) for m in samples):  # every true counts, even one followed by a false at once
            self._estop_wanted.set()

    def estop_request(self) -> str | None:
        """The cause, once, when a ``true`` came on the e-stop topic since the last call."""
        if not self._estop_wanted.is_set():
            return None
        self._estop_wanted.clear()
        return f"ROS topic {self.estop_topic}"

    def publish(self, state: NavigatorState) -> None:
        now = time.time()
        try:
            if self.diagnostics is not None and now - self._diag_t >= DIAGNOSTICS_PERIOD_S:
                self._diag_t = now
                status = [navigator_status(state), *sensor_statuses(state)]
                self.diagnostics.write(msgs.DiagnosticArray(header=msgs.Header(stamp=_stamp(now)), status=status))
            path = state.planned_path or []
            if self.path is not None and (path != self._last_path or now - self._path_t >= PATH_PERIOD_S):
                self._path_t, self._last_path = now, path
                self.path.write(path_message(state, now))
        except Exception:  # noqa: BLE001  what rownav tells ROS never stops the robot's loop
            pass
