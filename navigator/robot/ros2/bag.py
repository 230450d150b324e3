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


def bag_topics(path: Path) -> dict[str, str]:
    """Topic -> ROS type of a rosbag2 folder (or MCAP / db3 file)."""
    from rosbags.highlevel import AnyReader

    try:
        with AnyReader([Path(path)]) as reader:
            return {c.topic: c.msgtype for c in reader.connections}
    except Exception as exc:  # noqa: BLE001  rosbags raises many kinds; each is a bad bag to the user
        raise BagError(f"{path}: not a readable rosbag2 ({exc})") from exc


def read_bag(path: Path, topics: list[str]) -> Iterator[BagMessage]:
    """The messages on ``topics`` in time order, decoded; a message that does not decode or a
    truncated file ends the iteration with a ``BagError`` after what was read."""
    from rosbags.highlevel import AnyReader

    try:
        reader = AnyReader([Path(path)])
        reader.open()
    except Exception as exc:  # noqa: BLE001
        raise BagError(f"{path}: not a readable rosbag2 ({exc})") from exc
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
