"""Safety that lives in the supervisor, not only in the navigator child: its own DDS writer on
the robot's velocity topic, which sends zero velocity when the child exits or goes silent, on
e-stop, when the teleop dead-man fires and when the supervisor shuts down. Whatever happens to
the child, a ROS 2 base hears a stop from the process the operator talks to."""

from __future__ import annotations

import threading
import time

from navigator.robot.protocols import VelocityCommand

ZERO_REPEATS = 5  # zero commands per stop, ZERO_SPACING_S apart (a lost sample is not a lost stop)
ZERO_SPACING_S = 0.05


class ZeroVelocity:
    def __init__(self, profile, domain_id: int = 0, interface: str | None = None) -> None:
        from navigator.robot.ros2 import dds, msgs

        self.profile = profile
        c = profile.topics.cmd_vel
        self._dp = dds.participant(domain_id, interface)
        self._writer = dds.Writer(self._dp, c.topic, msgs.BY_ROS_NAME[c.type], c.qos.reliability, c.qos.depth)
        self._lock = threading.Lock()
        self.stops: list[tuple[float, str]] = []  # (time.time(), why): what the supervisor stopped, for the log and tests

    def stop(self, why: str, wait: bool = False) -> None:
        """Send zero velocity now (the first sample at once, repeats on a thread)."""
        self.stops.append((time.time(), why))
        self._write_zero()
        t = threading.Thread(target=self._repeat, daemon=True, name="rownav-zero-velocity")
        t.start()
        if wait:
            t.join()

    def _repeat(self) -> None:
        for _ in range(ZERO_REPEATS - 1):
            time.sleep(ZERO_SPACING_S)
            self._write_zero()

    def _write_zero(self) -> None:
        from navigator.robot.ros2.bridge import write_command

        with self._lock:
            try:
                write_command(self._writer, self.profile, VelocityCommand.stop())
            except Exception:  # noqa: BLE001  the stop is retried by the repeats; never raise into the supervisor
                pass
