"""For the ROS 2 tests and benchmarks: a DDS domain of their own (loopback only), a test subscriber
on the velocity topic, and the simulated robot as a separate process."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def own_domain() -> int:
    """A DDS domain per test process, so that two runs on one machine do not hear each other."""
    return 100 + os.getpid() % 100


class CommandLog:
    """Every velocity command on the topic, with its arrival time."""

    def __init__(self, domain: int, topic: str = "/cmd_vel") -> None:
        from navigator.robot.ros2 import dds, msgs

        self.samples: list[tuple[float, float, float]] = []  # (time.monotonic(), v, w)
        self._lock = threading.Lock()
        dp = dds.participant(domain)
        self._topic = topic
        self._type = msgs.Twist
        from cyclonedds.core import Listener
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        self._reader = DataReader(
            dp,
            Topic(dp, dds.dds_topic_name(topic), msgs.Twist),
            qos=dds.qos("reliable", 100),
            listener=Listener(on_data_available=self._on),
        )

    def _on(self, reader) -> None:
        now = time.monotonic()
        for s in reader.take(N=100):
            if not isinstance(s, self._type):
                continue  # the InvalidSample of a writer gone
            with self._lock:
                self.samples.append((now, float(s.linear.x), float(s.angular.z)))

    def since(self, t: float) -> list[tuple[float, float, float]]:
        with self._lock:
            return [s for s in self.samples if s[0] >= t]


class SimRobotProcess:
    """``rownav sim robot --ros2`` in a child process."""

    def __init__(self, domain: int, field: str = "tiny", log_dir: Path | None = None, extra: list[str] | None = None) -> None:
        args = [sys.executable, "-m", "navigator.cli", "sim", "robot", "--ros2", "--field", field, "--domain-id", str(domain)]
        args += extra or []
        log = open((log_dir or Path("/tmp")) / f"simrobot-{domain}.log", "w")  # noqa: SIM115
        self.proc = subprocess.Popen(
            args, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=dict(os.environ, PYTHONUNBUFFERED="1")
        )

    def close(self) -> None:
        from harness.serve import stop_group

        stop_group(self.proc)
