"""The DDS edge: a participant on the configured network, QoS from a profile, and readers that
keep only the latest sample of their topic.

By default DDS stays on this machine: interface ``lo``, multicast off, the one peer
127.0.0.1, participant index auto, and the participant announced every second: a node that
starts later and discovers by multicast (Fast DDS's default), which ``lo`` does not carry,
hears of rownav only from these announcements (Cyclone's default is every 30 s). ``CYCLONEDDS_URI``, when set, overrides this, as it does
for every ROS 2 node on Cyclone; an interface name picks the robot's network instead (with
Cyclone's default discovery on it).

Every configuration, a user's own too, has Cyclone ignore the XTypes type information that
Fast DDS (eProsima, vendor 1.15) sends: Cyclone rejects Fast DDS 3's type objects for every
type with strings, sequences or arrays, and then matches none of a stock ROS 2 Kilted node's
sensor topics; without them, readers and writers match by type name, as ROS 2 does. A user's
``CYCLONEDDS_URI`` gets the fragment appended (Cyclone reads comma-separated sources in
order); ``ROWNAV_KEEP_TYPE_INFORMATION=1`` leaves it out.

Readers are best effort: a best-effort reader takes samples from reliable and best-effort
writers alike (a reliable one only from reliable writers), and rownav wants each topic's
newest sample only.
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
<Peers><Peer address="127.0.0.1"/></Peers><SPDPInterval>1s</SPDPInterval></Discovery>
<Internal><SocketReceiveBufferSize min="default" max="4MB"/></Internal>
{compatibility}
</Domain></CycloneDDS>"""

INTERFACE_CONFIG = """<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">
<General><Interfaces><NetworkInterface name="{name}"/></Interfaces></General>
<Internal><SocketReceiveBufferSize min="default" max="4MB"/></Internal>
{compatibility}
</Domain></CycloneDDS>"""


FASTDDS_VENDOR = "1.15"  # eProsima's vendor id: its type information is ignored
COMPATIBILITY = f"<Compatibility><IgnoreTypeInformation>{FASTDDS_VENDOR}</IgnoreTypeInformation></Compatibility>"
COMPATIBILITY_CONFIG = f'<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">{COMPATIBILITY}</Domain></CycloneDDS>'
KEEP_TYPE_INFORMATION = "ROWNAV_KEEP_TYPE_INFORMATION"  # =1: a user's own configuration is used as it is


def dds_topic_name(ros_topic: str) -> str:
    """``/camera/color/image_raw`` -> ``rt/camera/color/image_raw``."""
    return f"{ROS_TOPIC_PREFIX}/{ros_topic.lstrip('/')}"


def dds_config(interface: str | None = None) -> str:
    """The Cyclone configuration to use: the user's ``CYCLONEDDS_URI`` with the compatibility
    fragment after it (unless they opt out), else loopback or the named interface's."""
    user = os.environ.get("CYCLONEDDS_URI")
    if user:
        return user if os.environ.get(KEEP_TYPE_INFORMATION) == "1" else f"{user},{COMPATIBILITY_CONFIG}"
    if interface and interface != "lo":
        return INTERFACE_CONFIG.format(name=interface, compatibility=COMPATIBILITY)
    return LOOPBACK_CONFIG.format(compatibility=COMPATIBILITY)


_domains: dict[int, Domain] = {}
_participants: list[DomainParticipant] = []


def participant(domain_id: int = 0, interface: str | None = None) -> DomainParticipant:
    """A participant on ``domain_id``; the domain's configuration is set once per process."""
    if domain_id not in _domains:
        _domains[domain_id] = Domain(domain_id, dds_config(interface))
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

    def __init__(self, dp: DomainParticipant, ros_topic: str, msg_type: type, depth: int = 1, on_samples=None) -> None:
        self.ros_topic = ros_topic
        self.on_samples = on_samples  # called with every batch of good samples (on DDS's thread)
        self.msg_type = msg_type
        self._lock = threading.Lock()
        self._new = threading.Condition(self._lock)
        self.latest: Sample | None = None
        self.count = 0
        self.bad = 0
        self._arrivals: deque[float] = deque(maxlen=256)
        self.topic = Topic(dp, dds_topic_name(ros_topic), msg_type)
        # best effort: it takes from reliable and best-effort writers alike
        self.reader = DataReader(dp, self.topic, qos=qos("best_effort", depth), listener=Listener(on_data_available=self._on_data))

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
        if self.on_samples is not None:
            self.on_samples(good)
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

    def publishers(self) -> int:
        """How many writers this reader has found on its topic (0 until discovery finds one)."""
        try:
            return len(self.reader.get_matched_publications())
        except Exception:  # noqa: BLE001  a reader being deleted
            return 0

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
