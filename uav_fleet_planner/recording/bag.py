"""rosbag2 folders with MCAP storage, as ``ros2 bag record -s mcap`` writes them, via ``rosbags``.

:class:`BagWriter` takes messages already serialised as CDR (what an rclpy subscription with
``raw=True`` hands over) and writes them with their topic's type definition and offered QoS,
so that ``ros2 bag info``/``play`` and Foxglove read the folder (``metadata.yaml`` plus one
``.mcap`` file). :func:`read_bag` reads one back. The project's own interfaces
(``uav_fleet_msgs``) are registered from their installed ``.msg`` files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

MSG_PACKAGE = "uav_fleet_msgs"
_UNSET = QosTime(0, 0)


def typestore(msg_dir: Path | None) -> Typestore:
    """Jazzy's standard types plus every ``<msg_dir>/*.msg`` as ``uav_fleet_msgs/msg/<Name>``."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for path in sorted(Path(msg_dir).glob("*.msg")) if msg_dir else ():
        types.update(get_types_from_msg(path.read_text(), f"{MSG_PACKAGE}/msg/{path.stem}"))
    store.register(types)
    return store


def qos(latched: bool, depth: int) -> Qos:
    """A rosbag2 QoS record: RELIABLE, KEEP_LAST ``depth``, TRANSIENT_LOCAL when ``latched``."""
    return Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
               _UNSET, _UNSET, QosLiveliness.AUTOMATIC, _UNSET, False)


def free_bag_path(path: str | Path) -> Path:
    """``path`` when it does not exist, else the first free ``<path>_<n>`` (n = 1, 2, ...): where a
    recorder started again (respawned, or resuming its mission) writes the rest of the mission."""
    path = Path(path)
    n = 0
    while (candidate := path if n == 0 else path.with_name(f"{path.name}_{n}")).exists():
        n += 1
    return candidate


class BagWriter:
    """A rosbag2 folder being written; :meth:`close` writes ``metadata.yaml``."""

    def __init__(self, path: str | Path, store: Typestore) -> None:
        path = Path(path)
        if path.exists():
            raise FileExistsError(f"bag_path: {path} already exists")
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.store = store
        self._writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections: dict[str, object] = {}

    def add_topic(self, topic: str, msgtype: str, latched: bool, depth: int) -> None:
        """Declare ``topic`` of ``msgtype`` (``pkg/msg/Name``) with its publishers' QoS."""
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.store, offered_qos_profiles=[qos(latched, depth)])

    def write(self, topic: str, stamp_ns: int, cdr: bytes) -> None:
        """Append one CDR-serialised message of ``topic`` received at ``stamp_ns``."""
        self._writer.write(self._connections[topic], max(int(stamp_ns), 0), cdr)

    def close(self) -> None:
        """Finish the MCAP file and write ``metadata.yaml``."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None


@dataclass
class BagContents:
    """What a bag holds: per topic its type and messages (receive time in ns, decoded message)."""

    types: dict[str, str] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, object]]] = field(default_factory=dict)

    def count(self, topic: str) -> int:
        """Messages recorded on ``topic``."""
        return len(self.messages.get(topic, []))


def read_bag(path: str | Path, store: Typestore) -> BagContents:
    """Every message of the rosbag2 folder ``path``, decoded with ``store``."""
    out = BagContents()
    with Reader(Path(path)) as reader:
        for c in reader.connections:
            out.types[c.topic] = c.msgtype
            out.messages.setdefault(c.topic, [])
        for c, t, raw in reader.messages():
            out.messages[c.topic].append((t, store.deserialize_cdr(raw, c.msgtype)))
    return out
