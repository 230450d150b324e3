"""rosbag2 files (MCAP or sqlite3) through ``rosbags``, the pure-Python reader and writer: the
container only. Message bytes are CDR, read and written with the same IDL types as the DDS
bridge (they serialise byte for byte as ROS 2 Humble's), so what a robot records is what
the bridge receives."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from navigator.robot.ros2 import msgs


class BagError(ValueError):
    """A bag that cannot be read: one line naming the bag and why."""


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


class BagWriter:
    """A rosbag2 (MCAP by default) written message by message."""

    def __init__(self, path: Path, storage: str = "mcap") -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self.writer = Writer(Path(path), version=9, storage_plugin=plugin)
        self.writer.open()
        self._typestore = _typestore()
        self._connections: dict[str, object] = {}
        self.count = 0

    def write(self, topic: str, ros_type: str, stamp: float, msg) -> None:
        c = self._connections.get(topic)
        if c is None:
            c = self._connections[topic] = self.writer.add_connection(topic, ros_type, typestore=self._typestore)
        self.writer.write(c, int(round(stamp * 1e9)), msg.serialize())
        self.count += 1

    def close(self) -> None:
        self.writer.close()


@dataclass(frozen=True)
class BagMessage:
    topic: str
    stamp: float  # the bag's receive time, seconds
    msg: object  # the IDL struct


def _mcap_file(path: Path) -> Path | None:
    path = Path(path)
    if path.suffix == ".mcap":
        return path
    files = sorted(path.glob("*.mcap")) if path.is_dir() else []
    return files[0] if len(files) == 1 else None


def _stream_mcap(path: Path, topics: list[str] | None) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, ROS type, log time ns, CDR bytes) of an MCAP read front to back, without its
    summary: a recording cut short (power lost in the field) reads up to where it stops."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    with open(path, "rb") as fh:
        for rec in StreamReader(fh).records:
            if isinstance(rec, Schema):
                schemas[rec.id] = rec.name
            elif isinstance(rec, Channel):
                channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, ""))
            elif isinstance(rec, Message):
                topic, ros_type = channels.get(rec.channel_id, ("", ""))
                if topics is None or topic in topics:
                    yield topic, ros_type, rec.log_time, rec.data


def _truncated(exc: Exception) -> bool:
    text = str(exc).lower()
    return "magic" in text or "end of file" in text or "truncat" in text or "footer" in text


def bag_topics(path: Path) -> dict[str, str]:
    """Topic -> ROS type of a rosbag2 folder (or MCAP / db3 file)."""
    from rosbags.highlevel import AnyReader

    try:
        with AnyReader([Path(path)]) as reader:
            return {c.topic: c.msgtype for c in reader.connections}
    except Exception as exc:  # noqa: BLE001  rosbags raises many kinds; each is a bad bag to the user
        mcap = _mcap_file(path)
        if mcap is None or not _truncated(exc):
            raise BagError(f"{path}: not a readable rosbag2 ({exc})") from exc
    found: dict[str, str] = {}
    try:  # a cut-short MCAP: its channels come before their first messages
        for n, (topic, ros_type, _, _) in enumerate(_stream_mcap(mcap, None)):
            found.setdefault(topic, ros_type)
            if n > 2000:
                break
    except Exception:  # noqa: BLE001  the end of what was written
        pass
    if not found:
        raise BagError(f"{path}: not a readable rosbag2 (no messages before the file ends)")
    return found


def read_bag(path: Path, topics: list[str]) -> Iterator[BagMessage]:
    """The messages on ``topics`` in time order, decoded; a message that does not decode or a
    truncated file ends the iteration with a ``BagError`` after what was read."""
    from rosbags.highlevel import AnyReader

    try:
        reader = AnyReader([Path(path)])
        reader.open()
    except Exception as exc:  # noqa: BLE001
        mcap = _mcap_file(path)
        if mcap is None or not _truncated(exc):
            raise BagError(f"{path}: not a readable rosbag2 ({exc})") from exc
        yield from _read_cut_short(path, mcap, topics)
        return
    try:
        conns = [c for c in reader.connections if c.topic in topics]
        for c in conns:
            if c.msgtype not in msgs.BY_ROS_NAME:
                raise BagError(f"{path}: topic {c.topic} has type {c.msgtype}, which rownav does not read")
        try:
            for conn, t_ns, raw in reader.messages(connections=conns):
                try:
                    msg = msgs.BY_ROS_NAME[conn.msgtype].deserialize(bytes(raw))
                except Exception as exc:  # noqa: BLE001
                    raise BagError(f"{path}: a {conn.msgtype} message on {conn.topic} does not decode ({exc})") from exc
                yield BagMessage(conn.topic, t_ns * 1e-9, msg)
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001  a truncated or corrupt file
            raise BagError(f"{path}: the bag ends early or is corrupt ({exc})") from exc
    finally:
        try:
            reader.close()
        except Exception:  # noqa: BLE001
            pass


def _read_cut_short(path: Path, mcap: Path, topics: list[str]) -> Iterator[BagMessage]:
    n = 0
    try:
        for topic, ros_type, t_ns, raw in _stream_mcap(mcap, topics):
            cls = msgs.BY_ROS_NAME.get(ros_type)
            if cls is None:
                raise BagError(f"{path}: topic {topic} has type {ros_type}, which rownav does not read")
            try:
                msg = cls.deserialize(bytes(raw))
            except Exception as exc:  # noqa: BLE001
                raise BagError(f"{path}: a {ros_type} message on {topic} does not decode ({exc})") from exc
            n += 1
            yield BagMessage(topic, t_ns * 1e-9, msg)
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001  where the writing stopped
        raise BagError(f"{path}: the bag ends early (cut short after {n} messages: {exc or type(exc).__name__})") from exc
    raise BagError(f"{path}: the bag ends early (cut short after {n} messages, no summary)")
