"""Writing bags with ``rosbags``: a single ROS 2 MCAP file, or a ROS 1 ``.bag``.

:class:`BagWriter` takes messages one at a time (from any thread) and builds them from plain
values (:mod:`rcmcal.ros.messages`), so callers never touch a typestore. The file is written
in a hidden sibling folder and moved into place by :meth:`BagWriter.close` (on success and on
failure alike: a session log is the record of what happened); :meth:`BagWriter.discard`
leaves nothing. The MCAP is the one file of a ``rosbags`` ROS 2 bag (profile ``ros2``, CDR,
schemas embedded), so ``ros2 bag play``, Foxglove, rerun and the ``mcap`` tools read it as is.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import threading
from pathlib import Path
from typing import Any

from rcmcal.errors import OutputError
from rcmcal.files import output_target, publish_file
from rcmcal.ros import require

#: ``format`` names: ROS 2 MCAP and ROS 1 bag.
FORMATS = ("mcap", "bag")


class BagWriter:
    """A bag being written to ``path`` (see the module docstring); ``fmt``: ``mcap`` or
    ``bag``. Times are ns of the log clock (``time.time_ns()`` unless given)."""

    def __init__(self, path: str | os.PathLike, fmt: str = "mcap") -> None:
        if fmt not in FORMATS:
            raise OutputError(f"bag format {fmt!r} is not one of {', '.join(FORMATS)}")
        require("rosbags", "writing a bag")
        from rosbags.typesys import Stores, get_typestore

        self.path, self.format = Path(path), fmt
        self.typestore = get_typestore(Stores.ROS2_HUMBLE if fmt == "mcap" else Stores.ROS1_NOETIC)
        self.counts: dict[str, int] = {}
        self._lock = threading.Lock()
        self._connections: dict[str, Any] = {}
        target = output_target(self.path)
        try:
            if target.in_place:  # /dev/null: staged in the temporary folder, never in /dev
                self._staging = Path(tempfile.mkdtemp(prefix=".rcmcal-bag.", suffix=".part"))
            else:
                target.path.parent.mkdir(parents=True, exist_ok=True)
                self._staging = Path(
                    tempfile.mkdtemp(
                        prefix=f".{target.path.name}.", suffix=".part", dir=target.path.parent
                    )
                )
        except OSError as exc:
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        self._writer = self._open()

    def _open(self) -> Any:
        if self.format == "mcap":
            from rosbags.rosbag2 import StoragePlugin, Writer

            writer = Writer(self._staging / "bag", version=9, storage_plugin=StoragePlugin.MCAP)
        else:
            from rosbags.rosbag1 import Writer

            writer = Writer(self._staging / "bag.bag")
        writer.open()
        return writer

    def declare(self, topic: str, msgtype: str) -> None:
        """List ``topic`` (of ``msgtype``) in the bag even if no message comes for it."""
        with self._lock:
            if self._writer is not None:
                self._connection(topic, msgtype)

    def _connection(self, topic: str, msgtype: str) -> Any:
        connection = self._connections.get(topic)
        if connection is None:
            connection = self._writer.add_connection(topic, msgtype, typestore=self.typestore)
            self._connections[topic] = connection
        return connection

    def write(self, topic: str, msgtype: str, msg: Any, time_ns: int) -> None:
        """Add one message (a ``rosbags`` object of ``msgtype``) at log time ``time_ns``."""
        with self._lock:
            if self._writer is None:
                return  # closed (an interrupt ends the run while a thread still delivers)
            connection = self._connection(topic, msgtype)
            if self.format == "mcap":
                data = self.typestore.serialize_cdr(msg, msgtype)
            else:
                data = self.typestore.serialize_ros1(msg, msgtype)
            self._writer.write(connection, int(time_ns), data)
            self.counts[topic] = self.counts.get(topic, 0) + 1

    def close(self) -> Path:
        """Finish the file and move it to ``path`` (replacing what was there)."""
        with self._lock:
            writer, self._writer = self._writer, None
        if writer is None:
            return self.path
        try:
            writer.close()
            written = self._staging / ("bag/bag.mcap" if self.format == "mcap" else "bag.bag")
            publish_file(written, self.path)
        except OSError as exc:
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        finally:
            shutil.rmtree(self._staging, ignore_errors=True)
        return self.path

    def discard(self) -> None:
        """Stop writing and leave nothing behind."""
        with self._lock:
            writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.close()
            except Exception:  # noqa: BLE001 - it is removed anyway
                pass
        shutil.rmtree(self._staging, ignore_errors=True)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, kind: type[BaseException] | None, *rest: object) -> None:
        if kind is None:
            self.close()
        else:
            self.discard()
