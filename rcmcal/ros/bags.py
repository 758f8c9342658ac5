"""Reading bags: ROS 1 ``.bag``, ROS 2 sqlite3 and MCAP, with ``rosbags`` (no ROS needed).

A bag is given as:

- a ROS 1 ``.bag`` file;
- a ROS 2 bag folder (``metadata.yaml`` beside its ``.db3`` or ``.mcap`` files), or one of
  those files inside it;
- a single ``.mcap`` file (as ``ros2 bag record -s mcap``, Foxglove or ``mcap`` write them; its
  schemas define the types).

:class:`Bag` lists the topics and yields messages in log-time order, deserialised into
``rosbags`` message objects. Times are ns of the bag's log clock; :meth:`Bag.messages` takes a
window relative to the bag's first message. A file that is no bag is one line
(:class:`BagError`).
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from rcmcal.documents import Field, Schema
from rcmcal.errors import RcmcalError
from rcmcal.files import check_regular_file
from rcmcal.ros import require

#: What a path must end with to be read as a bag (a folder: holding ``metadata.yaml``).
BAG_SUFFIXES = (".bag", ".mcap", ".db3")
#: Largest bag file read, bytes (hours of two cameras' frames; beyond it, not a recording).
MAX_BAG_BYTES = 1 << 40
#: Largest ``metadata.yaml`` of a ROS 2 bag folder read, bytes (a few kB).
MAX_METADATA_BYTES = 1 << 20
#: What rcmcal reads of a ROS 2 bag's ``metadata.yaml`` (the files it names: each is checked
#: before the reader opens it); the rest is the reader's (``rosbags``).
METADATA = Schema((Field("rosbag2_bagfile_information", "mapping", default={}),), others=True)
BAG_INFORMATION = Schema(
    (Field("relative_file_paths", "list", default=[], most=100_000),), others=True
)
_FILE = Field("file", "text", nonempty=True)


class BagError(RcmcalError):
    """A bag that cannot be read, or lacks what was asked of it (a topic, messages)."""


def is_bag(path: str | os.PathLike) -> bool:
    """True for a path :class:`Bag` reads (a bag file, or a ROS 2 bag folder)."""
    p = Path(path)
    if p.is_dir():
        return (p / "metadata.yaml").is_file()
    return p.suffix.lower() in BAG_SUFFIXES


def _regular(path: Path, what: str, limit: int) -> None:
    """Refuse ``path`` unless it is a regular file of at most ``limit`` bytes (from ``os.stat``:
    a FIFO would block the reader forever, a device would feed it without end)."""
    size = check_regular_file(path, what, BagError).st_size
    if size > limit:
        shown = next(
            f"{limit >> s} {u}" for s, u in ((30, "GiB"), (20, "MiB"), (0, "B")) if limit >> s
        )
        raise BagError(f"{what} {path} is larger than {shown}: not a bag rcmcal reads")


def check_bag_files(path: Path) -> None:
    """Check, before any is opened, every file a reader of the bag ``path`` would open: a bag
    file, or a ROS 2 folder's ``metadata.yaml`` and the storage files in it and it names.

    Raises:
        BagError: one line naming the file: not a regular file, or over :data:`MAX_BAG_BYTES`
            (:data:`MAX_METADATA_BYTES` for the metadata).
    """
    if not path.is_dir():
        _regular(path, "bag", MAX_BAG_BYTES)
        if (
            path.suffix.lower() not in (".db3", ".mcap")
            or not (path.parent / "metadata.yaml").exists()
        ):
            return
        path = path.parent  # a file of a ROS 2 bag: the folder is read
    metadata = path / "metadata.yaml"
    if not metadata.exists():
        return  # refused by the reader as "no ROS 2 bag"
    _regular(metadata, "bag metadata", MAX_METADATA_BYTES)
    from rcmcal.documents import At, read_yaml_file

    document = read_yaml_file(metadata, "bag metadata", BagError, limit=MAX_METADATA_BYTES)
    at = At(f"bag metadata {metadata}", BagError)
    info = METADATA.read(document, at)["rosbag2_bagfile_information"]
    at = at.child("rosbag2_bagfile_information")
    named = BAG_INFORMATION.read(info, at)["relative_file_paths"]
    files = {f for f in path.iterdir() if f.suffix.lower() in (".db3", ".mcap")}
    files |= {path / _FILE.check(n, at, f"relative_file_paths[{i}]") for i, n in enumerate(named)}
    for file in sorted(files):
        _regular(file, "bag file", MAX_BAG_BYTES)


@dataclass(frozen=True)
class BagMessage:
    """One message: its topic, type (``sensor_msgs/msg/Image``), log time (ns), content."""

    topic: str
    msgtype: str
    time_ns: int
    msg: Any


class Bag:
    """One bag, open for reading (a context manager; see the module docstring)."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"bag {self.path} does not exist")
        check_bag_files(self.path)
        self._reader: Any = None
        self._mcap: Any = None
        self._typestore: Any = None
        self._connections: list[Any] = []

    def __enter__(self) -> Bag:
        self.open()
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def _target(self) -> tuple[str, Path]:
        """(``any`` or ``mcap``, the path to open)."""
        p = self.path
        if (
            p.is_file()
            and p.suffix.lower() in (".db3", ".mcap")
            and (p.parent / "metadata.yaml").is_file()
        ):
            return "any", p.parent
        if p.is_file() and p.suffix.lower() == ".mcap":
            return "mcap", p
        if p.is_dir() and not (p / "metadata.yaml").is_file():
            raise BagError(f"{p} is a folder without metadata.yaml: not a ROS 2 bag")
        if p.is_file() and p.suffix.lower() == ".db3":
            raise BagError(f"{p}: a ROS 2 sqlite3 bag is read from its folder (metadata.yaml)")
        return "any", p

    def open(self) -> None:
        """Open the bag and read its topics and message types."""
        require("rosbags", "reading a bag")
        kind, target = self._target()
        try:
            if kind == "mcap":
                self._open_mcap(target)
            else:
                from rosbags.highlevel import AnyReader

                self._reader = AnyReader([target])
                self._reader.open()
                self._connections = list(self._reader.connections)
        except (OSError, KeyError, ValueError, AssertionError) as exc:
            raise BagError(f"bag {self.path} cannot be read: {exc}") from None
        except Exception as exc:  # noqa: BLE001 - rosbags' own reader and type errors
            if isinstance(exc, RcmcalError):
                raise
            raise BagError(f"bag {self.path} cannot be read: {exc}") from None

    def _open_mcap(self, path: Path) -> None:
        from rosbags.interfaces import MessageDefinitionFormat
        from rosbags.rosbag2.storage_mcap import McapReader
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        self._mcap = McapReader(path)
        self._mcap.open()
        self._connections = list(self._mcap.connections)
        typestore = get_typestore(Stores.ROS2_HUMBLE)
        types: dict = {}
        for connection in self._connections:
            if connection.msgdef.format == MessageDefinitionFormat.MSG and connection.msgdef.data:
                types.update(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        typestore.register(types)
        self._typestore = typestore

    def close(self) -> None:
        for reader in (self._reader, self._mcap):
            if reader is not None:
                reader.close()
        self._reader = self._mcap = None

    @property
    def topics(self) -> dict[str, str]:
        """``{topic: message type}``."""
        return {c.topic: c.msgtype for c in self._connections}

    @property
    def start_ns(self) -> int:
        """The log time of the bag's first message (ns)."""
        owner = self._reader if self._reader is not None else self._mcap
        return int(owner.metadata.start_time if self._mcap is not None else owner.start_time)

    def count(self, topic: str) -> int:
        return sum(c.msgcount for c in self._connections if c.topic == topic)

    def log_times_ns(self, topics: Sequence[str]) -> list[int]:
        """The log times (ns) of the messages of ``topics``, in order, none deserialised."""
        connections = [c for c in self._connections if c.topic in topics]
        if not connections:
            return []
        owner = self._mcap if self._mcap is not None else self._reader
        try:
            return [int(time_ns) for _, time_ns, _ in owner.messages(connections)]
        except RcmcalError:
            raise
        except Exception as exc:  # noqa: BLE001 - a corrupt chunk or record deep in rosbags
            raise BagError(f"bag {self.path}: a message cannot be read: {exc}") from None

    def messages(
        self,
        topics: Sequence[str],
        start_s: float | None = None,
        end_s: float | None = None,
    ) -> Iterator[BagMessage]:
        """The messages of ``topics`` in log-time order, within ``[start_s, end_s)`` s from
        the bag's first message (None: from the start, to the end)."""
        connections = [c for c in self._connections if c.topic in topics]
        if not connections:
            return
        start = None if start_s is None else self.start_ns + round(start_s * 1e9)
        stop = None if end_s is None else self.start_ns + round(end_s * 1e9)
        try:
            if self._mcap is not None:
                for connection, time_ns, raw in self._mcap.messages(connections, start, stop):
                    msg = self._typestore.deserialize_cdr(raw, connection.msgtype)
                    yield BagMessage(connection.topic, connection.msgtype, time_ns, msg)
                return
            for connection, time_ns, raw in self._reader.messages(connections, start, stop):
                msg = self._reader.deserialize(raw, connection.msgtype)
                yield BagMessage(connection.topic, connection.msgtype, time_ns, msg)
        except RcmcalError:
            raise
        except Exception as exc:  # noqa: BLE001 - a corrupt chunk or record deep in rosbags
            raise BagError(f"bag {self.path}: a message cannot be read: {exc}") from None
