"""rosbag2 bags (MCAP or sqlite3) with sts_monitor's messages, read and written without ROS.

rosbags serialises CDR itself, so offline commands (simulate, fit, evaluate, replay) never need
rclpy (DESIGN.md §1). Our custom types are registered from the ``.msg`` text of ``msg_defs``,
so the type hashes in a bag equal the ones rosidl generates for the live nodes.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from rosbags.interfaces import ConnectionExtRosbag2, Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_types_from_msg, get_typestore as _rosbags_typestore
from rosbags.typesys.store import Typestore

from sts_monitor.errors import StsMonitorError
from sts_monitor.messages.qos import DURABILITIES, HISTORIES, RELIABILITIES, QosSpec, offered_qos

MSG_PACKAGE = "sts_monitor_msgs"
MSG_NAMES = ("MarkerSet", "ComState", "BalanceState", "RiskAlert", "TrialEvent", "PerturbationCommand")
STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
#: The ROS distribution our bags are written for (rosbags would write "rosbags").
ROS_DISTRO = "jazzy"


class BagError(StsMonitorError):
    """A bag cannot be read or written; the message names the bag, topic or type."""


def msg_dirs() -> list[Path]:
    """Candidate folders holding ``sts_monitor_msgs``' ``.msg`` files, in search order.

    ``STS_MONITOR_MSG_DIR`` first, then this checkout's ``msg_defs/msg``, then the
    ``share/sts_monitor_msgs/msg`` of this interpreter's prefix and of every
    ``AMENT_PREFIX_PATH`` entry (a stock ROS 2 install or a colcon workspace).
    """
    dirs: list[Path] = []
    if os.environ.get("STS_MONITOR_MSG_DIR"):
        dirs.append(Path(os.environ["STS_MONITOR_MSG_DIR"]))
    dirs.append(Path(__file__).resolve().parents[2] / "msg_defs" / "msg")
    prefixes = [sys.prefix] + [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs.extend(Path(p) / "share" / MSG_PACKAGE / "msg" for p in prefixes)
    return dirs


def find_msg_dir() -> Path:
    """The first folder of :func:`msg_dirs` that holds every message of the contract."""
    for d in msg_dirs():
        if all((d / f"{name}.msg").is_file() for name in MSG_NAMES):
            return d
    searched = ", ".join(str(d) for d in msg_dirs())
    raise BagError(f"The {MSG_PACKAGE} .msg files were not found; searched: {searched} "
                   "(set STS_MONITOR_MSG_DIR to the folder holding MarkerSet.msg etc.)")


@lru_cache(maxsize=1)
def get_typestore() -> Typestore:
    """A ROS 2 Jazzy typestore with the ``sts_monitor_msgs`` types registered from their .msg text."""
    store = _rosbags_typestore(Stores.ROS2_JAZZY)
    d = find_msg_dir()
    types: dict[str, Any] = {}
    for name in MSG_NAMES:
        types.update(get_types_from_msg((d / f"{name}.msg").read_text(), f"{MSG_PACKAGE}/msg/{name}"))
    store.register(types)
    return store


def time_from_ns(ns: int) -> Any:
    """``builtin_interfaces/msg/Time`` for an integer time in nanoseconds."""
    ns = int(ns)
    return get_typestore().types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ns_from_time(t: Any) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/msg/Time``."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def header(stamp_ns: int, frame_id: str = "world") -> Any:
    """``std_msgs/msg/Header`` with the given stamp (ns) and frame."""
    return get_typestore().types["std_msgs/msg/Header"](stamp=time_from_ns(stamp_ns), frame_id=frame_id)


def point(x: float, y: float, z: float) -> Any:
    """``geometry_msgs/msg/Point``."""
    return get_typestore().types["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z))


def vector3(x: float, y: float, z: float) -> Any:
    """``geometry_msgs/msg/Vector3``."""
    return get_typestore().types["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


def new_msg(msgtype: str, **fields: Any) -> Any:
    """Build a message of ``msgtype`` (e.g. ``"sts_monitor_msgs/msg/TrialEvent"``) from its fields."""
    try:
        cls = get_typestore().types[msgtype]
    except KeyError:
        raise BagError(f"Unknown message type {msgtype!r}") from None
    return cls(**fields)


def _qos_time(ns: int) -> QosTime:
    return QosTime(sec=int(ns) // 1_000_000_000, nsec=int(ns) % 1_000_000_000)


def rosbags_qos(spec: QosSpec) -> Qos:
    """The rosbags ``Qos`` record of a :class:`QosSpec` (what ``metadata.yaml`` stores per profile)."""
    return Qos(history=QosHistory[spec.history.upper()], depth=int(spec.depth),
               reliability=QosReliability[spec.reliability.upper()],
               durability=QosDurability[spec.durability.upper()],
               deadline=_qos_time(spec.deadline_ns), lifespan=_qos_time(spec.lifespan_ns),
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_qos_time(spec.liveliness_lease_ns),
               avoid_ros_namespace_conventions=False)


def qos_spec(q: Qos) -> QosSpec | None:
    """A rosbags ``Qos`` read from a bag as a :class:`QosSpec`; None when its reliability or
    durability is not one a publisher can offer (system default, unknown)."""
    rel, dur = RELIABILITIES.get(q.reliability.name.lower()), DURABILITIES.get(q.durability.name.lower())
    if rel is None or dur is None:
        return None
    return QosSpec(rel, dur, int(q.depth), HISTORIES.get(q.history.name.lower(), "unknown"),
                   q.deadline.sec * 1_000_000_000 + q.deadline.nsec, q.lifespan.sec * 1_000_000_000 + q.lifespan.nsec,
                   q.liveliness_lease_duration.sec * 1_000_000_000 + q.liveliness_lease_duration.nsec)


def _jazzy_metadata(text: str) -> str:
    """rosbags' bag metadata with the ROS distribution it is written for instead of ``rosbags``."""
    return text.replace("ros_distro: rosbags", f"ros_distro: {ROS_DISTRO}")


def bag_folder(path: Path | str) -> Path:
    """The folder a bag written to ``path`` is: a rosbag2 bag is a folder (``metadata.yaml`` beside
    its storage file), so ``out.mcap`` (or ``out.db3``) names the folder ``out`` holding ``out.mcap``,
    not ``out.mcap/out.mcap.mcap``."""
    p = Path(path)
    return p.with_suffix("") if p.suffix in (".mcap", ".db3") else p


@dataclass
class BagWriter:
    """Write messages to a new rosbag2 bag (a folder, :func:`bag_folder` of ``path``) as a context manager.

    Connections are added on first use of a topic; a topic keeps the type it was first written with.
    Each connection records the QoS its publisher offers (``offered_qos_profiles``): the one given
    with the first message, else sts_monitor's own for the topic (:mod:`sts_monitor.messages.qos`),
    so ``ros2 bag play`` offers what the live node did. The metadata (``metadata.yaml`` and the
    MCAP's own copy) says ``ros_distro: jazzy``.
    ``compression="zstd"`` compresses the storage's chunks (MCAP: about threefold for 480 Hz markers);
    readers decompress transparently.
    """

    path: Path | str
    storage: str = "mcap"
    compression: str | None = None
    _writer: Writer | None = field(default=None, init=False, repr=False)
    _connections: dict[str, Any] = field(default_factory=dict, init=False, repr=False)
    #: written into the metadata's ``custom_data`` on close (string keys and values)
    custom_data: dict[str, str] = field(default_factory=dict, init=False)

    def __enter__(self) -> "BagWriter":
        if self.storage not in STORAGES:
            raise BagError(f"Unknown storage {self.storage!r}; use one of {sorted(STORAGES)}")
        path = self.path = bag_folder(self.path)
        if path.exists():
            raise BagError(f"The bag {path} already exists; remove it or choose another path")
        self._writer = Writer(path, version=9, storage_plugin=STORAGES[self.storage])
        if self.compression is not None:
            if self.compression != "zstd":
                raise BagError(f"Unknown compression {self.compression!r}; use 'zstd' or None")
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        storage = self._writer.storage
        if storage is not None:  # the metadata the storage embeds (MCAP "rosbag2" record, sqlite3 table)
            close = storage.close
            # wrapped on this instance only (rosbags has no hook for the distro it writes; its storage
            # classes declare close as a method, hence the untyped handle)
            patched: Any = storage
            patched.close = lambda version, metadata: close(version, _jazzy_metadata(metadata))
        return self

    def __exit__(self, *exc: object) -> None:
        if self._writer is not None:
            for k, v in self.custom_data.items():
                self._writer.set_custom_data(k, str(v))
            self._writer.close()
            self._writer = None
            meta = Path(self.path) / "metadata.yaml"
            meta.write_text(_jazzy_metadata(meta.read_text()))

    @property
    def is_open(self) -> bool:
        """Between ``__enter__`` and ``__exit__``."""
        return self._writer is not None

    def _connection(self, topic: str, msgtype: str, qos: list[QosSpec] | None) -> Any:
        assert self._writer is not None
        if qos is None:
            own = offered_qos(topic)
            qos = [own] if own is not None else []
        conn = self._writer.add_connection(topic, msgtype, typestore=get_typestore(),
                                           offered_qos_profiles=[rosbags_qos(q) for q in qos])
        self._connections[topic] = conn
        return conn

    def write(self, topic: str, msgtype: str, stamp_ns: int, msg: Any, qos: list[QosSpec] | None = None) -> None:
        """Serialise ``msg`` (a rosbags message of ``msgtype``) and write it at ``stamp_ns``.

        ``qos``: the profiles the topic's publishers offered (used with the topic's first message;
        default: sts_monitor's own for the topic).
        """
        if self._writer is None:
            raise BagError(f"The bag {self.path} is not open; use BagWriter as a context manager")
        store = get_typestore()
        conn = self._connections.get(topic)
        if conn is None:
            if msgtype not in store.types:
                raise BagError(f"Unknown message type {msgtype!r} for topic {topic}")
            conn = self._connection(topic, msgtype, qos)
        elif conn.msgtype != msgtype:
            raise BagError(f"Topic {topic} was opened as {conn.msgtype}, not {msgtype}")
        self._writer.write(conn, int(stamp_ns), store.serialize_cdr(msg, msgtype))

    def write_raw(self, topic: str, msgtype: str, stamp_ns: int, data: bytes, qos: list[QosSpec] | None = None) -> None:
        """Write already serialised CDR bytes (e.g. from ``rclpy.serialization``); ``qos`` as in :meth:`write`."""
        if self._writer is None:
            raise BagError(f"The bag {self.path} is not open; use BagWriter as a context manager")
        conn = self._connections.get(topic)
        if conn is None:
            conn = self._connection(topic, msgtype, qos)
        self._writer.write(conn, int(stamp_ns), data)


@dataclass
class BagReader:
    """Read a rosbag2 bag (MCAP or sqlite3) as a context manager; messages come deserialised."""

    path: Path | str
    _reader: Reader | None = field(default=None, init=False, repr=False)

    def __enter__(self) -> "BagReader":
        path = Path(self.path)
        if not path.exists() and bag_folder(path).is_dir():  # X.mcap names the folder X, as for BagWriter's users
            path = bag_folder(path)
        if not path.exists():
            raise BagError(f"The bag {path} does not exist")
        try:
            self._reader = Reader(path)
            self._reader.open()
        except Exception as exc:  # rosbags raises several types; name the bag in every case
            raise BagError(f"The bag {path} cannot be opened: {exc}") from exc
        return self

    def __exit__(self, *exc: object) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    @property
    def topics(self) -> dict[str, str]:
        """Topic name → message type of every connection in the bag."""
        assert self._reader is not None, "BagReader is not open"
        return {c.topic: c.msgtype for c in self._reader.connections}

    def offered_qos(self, topic: str) -> list[QosSpec]:
        """The QoS profiles the bag says ``topic``'s publishers offered (empty when it does not say)."""
        assert self._reader is not None, "BagReader is not open"
        out: list[QosSpec] = []
        for c in self._reader.connections:
            if c.topic == topic and isinstance(c.ext, ConnectionExtRosbag2):
                out.extend(q for q in map(qos_spec, c.ext.offered_qos_profiles) if q is not None)
        return out

    @property
    def ros_distro(self) -> str | None:
        """The ``ros_distro`` of the bag's metadata."""
        assert self._reader is not None, "BagReader is not open"
        return self._reader.ros_distro

    @property
    def message_counts(self) -> dict[str, int]:
        """Topic name → number of messages."""
        assert self._reader is not None, "BagReader is not open"
        counts: dict[str, int] = {}
        for c in self._reader.connections:
            counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
        return counts

    def _read(self, conns: list[Any]) -> Iterator[tuple[Any, int, bytes]]:
        """The reader's messages; a damaged file (a bad chunk, a bit flip, a truncated file: rosbags
        raises zstd, lz4, struct or its own errors) is a :class:`BagError` naming the bag and where."""
        assert self._reader is not None, "BagReader is not open"
        it = self._reader.messages(connections=conns)
        last = None
        while True:
            try:
                conn, stamp, data = next(it)
            except StopIteration:
                return
            except Exception as exc:
                where = "before its first message" if last is None else f"after the message at {last} ns"
                raise BagError(f"The bag {self.path} is damaged {where}: {type(exc).__name__}: {exc}") from exc
            last = stamp
            yield conn, stamp, data

    def messages(self, topics: Iterable[str] | None = None, raw: bool = False) -> Iterator[tuple[str, str, int, Any]]:
        """Yield ``(topic, msgtype, stamp_ns, msg)`` in bag time order (``msg`` is bytes if ``raw``).

        Raises :class:`BagError` naming the missing topics when ``topics`` asks for absent ones.
        """
        assert self._reader is not None, "BagReader is not open"
        conns = list(self._reader.connections)
        if topics is not None:
            wanted = set(topics)
            missing = sorted(wanted - {c.topic for c in conns})
            if missing:
                raise BagError(f"The bag {self.path} lacks the topic(s): {', '.join(missing)}")
            conns = [c for c in conns if c.topic in wanted]
        store = get_typestore()
        for conn, stamp, data in self._read(conns):
            if raw:
                yield conn.topic, conn.msgtype, stamp, bytes(data)
                continue
            try:
                msg = store.deserialize_cdr(data, conn.msgtype)
            except Exception as exc:
                raise BagError(f"The bag {self.path}: a {conn.msgtype} message on {conn.topic} at "
                               f"{stamp} ns cannot be decoded: {exc}") from exc
            yield conn.topic, conn.msgtype, stamp, msg
