"""Files: bounded reads of regular files, and atomic writes of outputs.

Reading: :func:`read_file_bytes` and its text and streaming forms take a regular file only
(a device, FIFO, socket or folder is refused from ``os.stat``, before any open) and at most a
limit of bytes named in the refusal, so no user-given path can block or exhaust memory.

Writing: every file rcmcal writes goes through :func:`atomic_write`: the content lands in a
temporary file beside the target and is moved onto it only once complete, so a failure (full
disk, interrupt) never leaves a half-written file; a command's several outputs go through one
:class:`OutputTransaction`, all of them written or none. ``OSError`` while writing becomes an
:class:`~rcmcal.errors.OutputError` that names the path (the CLI prints it as one line, exit 2).
The documents read and written through these live in :mod:`rcmcal.documents`.
"""

from __future__ import annotations

import contextlib
import csv
import os
import re
import shutil
import stat
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, NoReturn, TextIO

from rcmcal.errors import OutputError


def check_outputs(outputs: Iterable[str | os.PathLike | None], inputs: Iterable[Any] = ()) -> None:
    """Refuse outputs that would destroy an input or each other, before anything is computed.

    Args:
        outputs: the paths a command will write (``None`` entries are ignored).
        inputs: the files it reads (``None`` and non-path entries are ignored).

    Raises:
        OutputError: two outputs are the same file, an output is one of the inputs, or an
            output is something no file can replace (:func:`output_target`: a directory, a
            FIFO, a socket, a block device).
    """
    seen: dict[Path, str] = {}
    read = {_identity(p): str(p) for p in inputs if isinstance(p, str | os.PathLike) and p}
    for out in outputs:
        if out is None or out == "":
            continue
        target = output_target(out)
        key = _identity(out)
        if target.in_place:
            continue  # /dev/null twice, or /dev/stdout beside a file, is fine
        if key in seen or target.path in seen:
            raise OutputError(
                f"two outputs name the same file: {seen.get(key, seen.get(target.path))} and {out}"
            )
        if key in read or target.path in read:
            raise OutputError(
                f"output {out} is also an input ({read.get(key, read.get(target.path))}); give another name"
            )
        seen[key] = seen[target.path] = str(out)


#: Paths that name this process's own streams: written in place whatever they lead to (a
#: pipe, a terminal, the file a shell redirected to), so ``-o /dev/stdout`` prints.
_STREAM_PATH = re.compile(r"^/dev/(stdout|stderr|fd/\d+)$|^/proc/self/fd/\d+$")


class OutputTarget:
    """Where an output path leads and how it is written (see :func:`output_target`).

    Attributes:
        path: the file that is written: the path itself, or the file a symlink leads to.
        in_place: True for a character device or one of the process's own streams
            (``/dev/null``, ``/dev/stdout``): opened and written, never renamed over.
    """

    def __init__(self, path: Path, in_place: bool) -> None:
        self.path, self.in_place = path, in_place


def output_target(path: str | os.PathLike) -> OutputTarget:
    """How an output at ``path`` is written, refusing a path no file can replace.

    - absent or a regular file: a new file is staged beside it and renamed onto it (atomic);
    - a symlink: followed; the file it leads to is replaced (the link stays a link), a
      dangling link's target is created;
    - a character device (``/dev/null``, ``/dev/full``, a terminal) or ``/dev/stdout``,
      ``/dev/stderr``, ``/dev/fd/N``: written in place, never replaced;
    - a directory, FIFO, socket or block device: refused.

    Raises:
        OutputError: the path is one of the refused kinds (one line, naming it).
    """
    given = os.fspath(path)
    expanded = os.path.expanduser(given)
    if _STREAM_PATH.match(os.path.abspath(expanded)):
        return OutputTarget(Path(expanded), in_place=True)
    resolved = Path(os.path.realpath(expanded))
    try:
        mode = os.stat(resolved).st_mode
    except FileNotFoundError:
        return OutputTarget(resolved, in_place=False)
    except OSError as exc:
        raise OutputError(f"cannot write {given}: {exc.strerror or exc}") from None
    if stat.S_ISREG(mode):
        return OutputTarget(resolved, in_place=False)
    if stat.S_ISCHR(mode):
        return OutputTarget(resolved, in_place=True)
    kind = (
        "a directory; give a file name"
        if stat.S_ISDIR(mode)
        else "a FIFO"
        if stat.S_ISFIFO(mode)
        else "a socket"
        if stat.S_ISSOCK(mode)
        else "a block device"
        if stat.S_ISBLK(mode)
        else "not a regular file"
    )
    raise OutputError(f"output {given} is {kind}; it is left as it is and nothing was run")


def _write_in_place(staged: Path, target: Path) -> None:
    """Copy ``staged`` into the device or stream ``target``, which is opened, never created
    or replaced (appending, so a stream redirected to a file keeps what came before)."""
    sys.stdout.flush()
    sys.stderr.flush()
    fd = os.open(target, os.O_WRONLY | os.O_APPEND)
    try:
        with open(staged, "rb") as source:
            while chunk := source.read(1 << 20):
                view = memoryview(chunk)
                while view:
                    view = view[os.write(fd, view) :]
    finally:
        os.close(fd)


def publish_file(staged: str | os.PathLike, path: str | os.PathLike) -> Path:
    """Move a complete ``staged`` file onto the output ``path`` (:func:`output_target`'s
    rules: renamed onto a file, copied into a device or stream). ``staged`` is gone after.

    Raises:
        OutputError: the path is refused, or the write or move fails (naming the path).
    """
    target = output_target(path)
    try:
        if target.in_place:
            _write_in_place(Path(staged), target.path)
        else:
            os.replace(staged, target.path)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(staged)
    return Path(path)


def _staging_file(target: OutputTarget, shown: str | os.PathLike) -> Path:
    """A new empty file to write ``target``'s content into: beside it for a file (so the
    rename is atomic), in the temporary folder for a device (never a file in ``/dev``)."""
    name = target.path.name or "output"
    try:
        if target.in_place:
            fd, tmp = tempfile.mkstemp(prefix=f".rcmcal-{name}.", suffix=".part")
        else:
            target.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".part", dir=target.path.parent)
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual permissions
    except OSError as exc:
        raise OutputError(f"cannot write {shown}: {exc.strerror or exc}") from None
    return Path(tmp)


def _identity(path: str | os.PathLike) -> Path:
    return Path(os.path.abspath(os.path.expanduser(os.fspath(path))))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _replace_empty(staging: Path, target: Path) -> None:
    if target.exists():
        target.rmdir()  # an empty folder (callers check first)
    os.replace(staging, target)


@contextlib.contextmanager
def staged_folder(
    target: str | os.PathLike, publish: Callable[[Path, Path], None] = _replace_empty
) -> Iterator[Path]:
    """A temporary sibling folder of ``target`` to write a set of files into; when the block
    ends without an error, ``publish(staging, target)`` moves them into place (by default the
    whole folder, onto a ``target`` that is absent or empty). On any error nothing is left.

    Raises:
        OutputError: the folder cannot be made or written (read-only, full disk, ...).
    """
    target = Path(target)
    if os.path.lexists(target) and not target.is_dir():
        raise OutputError(f"output {target} exists and is not a folder; give a new or empty folder")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(
            tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
        )
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
    try:
        yield staging
        os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes 0700; give the usual permissions
        publish(staging, target)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)


def atomic_write(path: str | os.PathLike, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` then move the result onto ``path``: never a half-written file.
    A character device or ``/dev/stdout`` is written in place instead (:func:`output_target`).

    Raises:
        OutputError: the file cannot be written (read-only, full disk, a directory, a FIFO...).
    """
    target = output_target(path)
    tmp_path = _staging_file(target, path)
    try:
        write(tmp_path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp_path.unlink()
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
        raise
    return publish_file(tmp_path, path)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def unwritable_reason(folder: str | os.PathLike) -> str | None:
    """Why no file could be created in ``folder`` (or, when it does not exist yet, in its
    nearest existing parent, where the missing folders would be made); None when one can.
    Tried for real, with a file created and removed at once, so read-only mounts and access
    lists count as well as permissions."""
    path = Path(os.path.abspath(os.path.expanduser(os.fspath(folder))))
    while not path.exists() and path != path.parent:
        path = path.parent
    if not path.is_dir():
        return f"{path} is not a folder"
    try:
        with tempfile.TemporaryFile(dir=path, prefix=".rcmcal-check-"):
            pass
    except OSError as exc:
        return f"cannot write in {path} ({exc.strerror or exc})"
    return None


class OutputTransaction:
    """Several output files written all or none: each is staged beside its target, and only
    when every one is complete are they moved into place (an earlier version of a target is
    put back if a later move fails). Use as a context manager: an error in the block, or
    while staging, leaves no new file and every old one as it was.

    ``stage(path)`` gives the file to write ``path``'s content into (a writer that itself
    writes atomically may be handed it); ``write_text(path, text)`` stages text.

    Raises:
        OutputError: a target's folder cannot be written, or a move fails (naming the path).
    """

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path]] = []  # (staged file, target)

    def stage(self, path: str | os.PathLike) -> Path:
        staged = _staging_file(output_target(path), path)
        self._staged.append((staged, Path(path)))
        return staged

    def write_text(self, path: str | os.PathLike, text: str) -> Path:
        staged = self.stage(path)
        try:
            staged.write_text(text, encoding="utf-8")
        except OSError as exc:
            raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
        return Path(path)

    def __enter__(self) -> OutputTransaction:
        return self

    def __exit__(self, kind: type[BaseException] | None, *rest: object) -> None:
        try:
            if kind is None:
                self._publish()
        finally:
            for staged, _ in self._staged:
                with contextlib.suppress(OSError):
                    staged.unlink()

    def _publish(self) -> None:
        """Write the devices and streams, then move every staged file onto its target; on a
        failed move undo the moves made (a device's output cannot be taken back, so devices
        go first: a failure there leaves every file as it was)."""
        devices = [(s, t) for s, t in self._staged if output_target(t).in_place]
        files = [(s, output_target(t).path, t) for s, t in self._staged if (s, t) not in devices]
        for staged, target in devices:
            publish_file(staged, target)
        done: list[tuple[Path, Path | None]] = []  # (target, its earlier version kept aside)
        try:
            for staged, target, shown in files:
                failed = shown
                kept = None
                if target.exists():
                    kept = staged.with_name(staged.name + ".old")
                    os.replace(target, kept)
                done.append((target, kept))
                os.replace(staged, target)
        except OSError as exc:
            for target, kept in reversed(done):
                with contextlib.suppress(OSError):
                    if kept is not None:
                        os.replace(kept, target)
                    elif target.exists():
                        target.unlink()
            raise OutputError(f"cannot write {failed}: {exc.strerror or exc}") from None
        for _, kept in done:
            if kept is not None:
                with contextlib.suppress(OSError):
                    kept.unlink()


#: Largest document read by default, bytes (rcmcal's documents are a few kB; a protocol ~30 kB).
MAX_DOCUMENT_BYTES = 8 << 20

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def cut(text: str, limit: int = 120) -> str:
    """``text`` (a library's message, say) on one line, cut to ``limit`` characters."""
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def _refuse(error: Callable[[str], Exception], message: str) -> NoReturn:
    raise error(message) from None


def check_regular_file(
    path: str | os.PathLike, what: str, error: Callable[[str], Exception]
) -> os.stat_result:
    """``os.stat`` of ``path``, refusing anything but a regular file (never opened to check):
    ``error`` with one line naming ``what`` and the path."""
    try:
        info = os.stat(path)
    except OSError as exc:
        if isinstance(exc, FileNotFoundError):
            _refuse(error, f"cannot read {what} {os.fspath(path)}: not found")
        _refuse(error, f"cannot read {what} {os.fspath(path)}: {exc.strerror or exc}")
    for test, kind in _KINDS:
        if test(info.st_mode):
            _refuse(error, f"{what} {os.fspath(path)} is {kind}, not a regular file")
    if not stat.S_ISREG(info.st_mode):
        _refuse(error, f"{what} {os.fspath(path)} is not a regular file")
    return info


def open_regular_file(path: str | os.PathLike, what: str, error: Callable[[str], Exception]) -> int:
    """A read-only descriptor of the regular file ``path`` (``what``, e.g. "rig file", names
    it in errors). Devices, FIFOs, sockets and directories are refused from ``os.stat``,
    before any open; the open itself never blocks (``O_NONBLOCK``) and is checked again.

    Raises:
        ``error``: one line naming ``what`` and the path.
    """
    before = check_regular_file(path, what, error)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        _refuse(error, f"cannot read {what} {os.fspath(path)}: {exc.strerror or exc}")
    after = os.fstat(fd)
    if not stat.S_ISREG(after.st_mode) or (after.st_dev, after.st_ino) != (
        before.st_dev,
        before.st_ino,
    ):
        os.close(fd)
        _refuse(error, f"{what} {os.fspath(path)} changed while opened; not a regular file")
    return fd


def read_file_bytes(
    path: str | os.PathLike,
    what: str,
    error: Callable[[str], Exception],
    limit: int = MAX_DOCUMENT_BYTES,
) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them: ``limit + 1`` bytes
    are read whatever the file says its size is (``/proc`` files say 0), and more is refused."""
    fd = open_regular_file(path, what, error)
    chunks: list[bytes] = []
    left = limit + 1
    try:
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
    except OSError as exc:
        _refuse(error, f"cannot read {what} {os.fspath(path)}: {exc.strerror or exc}")
    finally:
        os.close(fd)
    if left <= 0:
        _refuse(error, f"{what} {os.fspath(path)} is larger than {_size(limit)}: not a {what}")
    return b"".join(chunks)


@contextlib.contextmanager
def open_text_file(
    path: str | os.PathLike, what: str, error: Callable[[str], Exception]
) -> Iterator[TextIO]:
    """The regular file ``path`` open as UTF-8 text for streaming (a CSV table: ``newline=""``).
    Binary data met while reading, and a CSV reader's complaint (a NUL byte, a field over its
    limit), become ``error`` with one line naming ``what`` and the path."""
    fd = open_regular_file(path, what, error)
    try:
        with open(fd, encoding="utf-8", newline="") as handle:
            yield handle
    except UnicodeDecodeError as exc:
        _refuse(
            error, f"{what} {os.fspath(path)} is not UTF-8 text (binary data? byte {exc.start})"
        )
    except csv.Error as exc:
        _refuse(error, f"{what} {os.fspath(path)}: not a CSV table ({cut(str(exc))})")


def _size(count: int) -> str:
    return f"{count >> 20} MiB" if count >= 1 << 20 else f"{count >> 10} kiB"


def read_text_file(
    path: str | os.PathLike,
    what: str,
    error: Callable[[str], Exception],
    limit: int = MAX_DOCUMENT_BYTES,
) -> str:
    """:func:`read_file_bytes` decoded as UTF-8 text (a byte order mark dropped); binary data
    (a NUL byte, invalid UTF-8) is refused in one line."""
    data = read_file_bytes(path, what, error, limit)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        _refuse(
            error,
            f"{what} {os.fspath(path)} is not UTF-8 text (binary data? byte {exc.start})",
        )
    if "\x00" in text:
        _refuse(error, f"{what} {os.fspath(path)} is not text (binary data: a NUL byte)")
    return text
