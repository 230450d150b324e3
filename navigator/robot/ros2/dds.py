"""The DDS edge: a participant on the configured network, QoS from a profile, and readers that
keep only the latest sample of their topic.

By default DDS stays on this machine: interface ``lo``, multicast off, the one peer
127.0.0.1, participant index auto. ``CYCLONEDDS_URI``, when set, overrides this, as it does
for every ROS 2 node on Cyclone; an interface name picks the robot's network instead (with
Cyclone's default discovery on it).
"""

from __future__ import annotations

import atexit
import os
import threading
import time
from collections import deque
from dataclasses import dataclass

from cyclonedds.core import Listener, Qos
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

ROS_TOPIC_PREFIX = "rt"  # ROS 2 puts its topics under rt/ on DDS

LOOPBACK_CONFIG = """<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">
<General><Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast></General>
<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>
<Peers><Peer address="127.0.0.1"/></Peers></Discovery>
<Internal><SocketReceiveBufferSize min="default" max="4MB"/></Internal>
</Domain></CycloneDDS>"""

INTERFACE_CONFIG = """<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">
<General><Interfaces><NetworkInterface name="{name}"/></Interfaces></General>
<Internal><SocketReceiveBufferSize min="default" max="4MB"/></Internal>
</Domain></CycloneDDS>"""


def dds_topic_name(ros_topic: str) -> str:
    """``/camera/color/image_raw`` -> ``rt/camera/color/image_raw``."""
    return f"{ROS_TOPIC_PREFIX}/{ros_topic.lstrip('/')}"


def dds_config(interface: str | None = None) -> str | None:
    """The Cyclone configuration to use, or None where ``CYCLONEDDS_URI`` decides."""
    if os.environ.get("CYCLONEDDS_URI"):
        return None
    if interface and interface != "lo":
        return INTERFACE_CONFIG.format(name=interface)
    return LOOPBACK_CONFIG


_domains: dict[int, Domain] = {}
_participants: list[DomainParticipant] = []


def participant(domain_id: int = 0, interface: str | None = None) -> DomainParticipant:
    """A participant on ``domain_id``; the domain's configuration is set once per process."""
    config = dds_config(interface)
    if config is not None and domain_id not in _domains:
        _domains[domain_id] = Domain(domain_id, config)
    dp = DomainParticipant(domain_id)
    if not _participants:
        atexit.register(close_all)
    _participants.append(dp)
    return dp


def close_all() -> None:
    """Delete every participant (and its readers, writers and listeners) while the interpreter
    still runs: left to the interpreter's own end, a listener waiting for the GIL hangs the exit."""
    while _participants:
        dp = _participants.pop()
        ref = getattr(dp, "_ref", None)
        if ref is not None and ref in dp._entities:
            del dp._entities[ref]
            dp._delete(ref)
    for d in list(_domains.values()):
        ref = getattr(d, "_ref", None)
        if ref is not None and ref in d._entities:
            del d._entities[ref]
            d._delete(ref)
    _domains.clear()


def qos(reliability: str, depth: int) -> Qos:
    rel = (
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
        if reliability == "reliable"
        else Policy.Reliability.BestEffort
    )
    return Qos(rel, Policy.History.KeepLast(depth), Policy.Durability.Volatile)


@dataclass
class Sample:
    value: object
    received: float  # time.monotonic() on arrival


class LatestReader:
    """Subscribes to one topic and keeps only its newest sample, with an arrival rate. Samples
    that do not decode (a peer with another layout) are counted, never raised."""

    RATE_WINDOW_S = 2.0

    def __init__(self, dp: DomainParticipant, ros_topic: str, msg_type: type, reliability: str = "best_effort", depth: int = 1) -> None:
        self.ros_topic = ros_topic
        self.msg_type = msg_type
        self._lock = threading.Lock()
        self._new = threading.Condition(self._lock)
        self.latest: Sample | None = None
        self.count = 0
        self.bad = 0
        self._arrivals: deque[float] = deque(maxlen=256)
        self.topic = Topic(dp, dds_topic_name(ros_topic), msg_type)
        self.reader = DataReader(dp, self.topic, qos=qos(reliability, depth), listener=Listener(on_data_available=self._on_data))

    def _on_data(self, reader) -> None:
        try:
            samples = reader.take(N=8)
        except Exception:  # noqa: BLE001  a sample that does not decode
            self.bad += 1
            return
        good = [s for s in samples if isinstance(s, self.msg_type)]  # not the InvalidSample of a writer gone
        if not good:
            return
        now = time.monotonic()
        with self._lock:
            self.latest = Sample(good[-1], now)
            self.count += len(good)
            self._arrivals.append(now)
            self._new.notify_all()

    def wait_newer(self, count: int, timeout: float) -> bool:
        """Block until more than ``count`` samples have arrived, or ``timeout`` seconds."""
        with self._lock:
            return self._new.wait_for(lambda: self.count > count, timeout)

    def rate(self, now: float | None = None) -> float:
        now = time.monotonic() if now is None else now
        with self._lock:
            recent = [t for t in self._arrivals if now - t <= self.RATE_WINDOW_S]
        if len(recent) < 2:
            return 0.0
        return (len(recent) - 1) / max(recent[-1] - recent[0], 1e-6)

    def age(self, now: float | None = None) -> float | None:
        now = time.monotonic() if now is None else now
        s = self.latest
        return None if s is None else now - s.received


class Writer:
    """A writer on one ROS topic."""

    def __init__(self, dp: DomainParticipant, ros_topic: str, msg_type: type, reliability: str = "reliable", depth: int = 10) -> None:
        self.ros_topic = ros_topic
        self.topic = Topic(dp, dds_topic_name(ros_topic), msg_type)
        self.writer = DataWriter(dp, self.topic, qos=qos(reliability, depth))

    def write(self, msg) -> None:
        self.writer.write(msg)

    def matched(self) -> int:
        """How many readers this writer has found."""
        return len(self.writer.get_matched_subscriptions())
