"""The I/O edge: atomic file writes, output-path checks, strict JSON and typed document fields.

Every file rcmcal writes goes through :func:`atomic_write`: the content lands in a temporary
file beside the target and is moved onto it only once complete, so a failure (full disk,
interrupt) never leaves a half-written file; a command's several outputs go through one
:class:`OutputTransaction`, all of them written or none. ``OSError`` while writing becomes an
:class:`~rcmcal.errors.OutputError` that names the path (the CLI prints it as one line, exit 2).
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import re
import shutil
import stat
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, NoReturn, TextIO

import numpy as np

from rcmcal.errors import OutputError


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def finite_or_none(document: Any) -> Any:
    """``document`` with every non-finite float (NaN, +-inf) replaced by ``None`` (JSON null):
    JSON has no NaN, and a reader must see "no value", not a number."""
    if isinstance(document, float | np.floating):
        return float(document) if math.isfinite(document) else None
    if isinstance(document, dict):
        return {k: finite_or_none(v) for k, v in document.items()}
    if isinstance(document, list | tuple):
        return [finite_or_none(v) for v in document]
    if isinstance(document, np.ndarray):
        return finite_or_none(document.tolist())
    return document


def to_json_text(document: Any) -> str:
    """Strict JSON text (non-finite numbers as null), indented, with a final newline."""
    return json.dumps(finite_or_none(document), indent=2, default=_jsonable, allow_nan=False) + "\n"


def print_json(document: Any) -> None:
    """Print exactly one JSON document on stdout."""
    sys.stdout.write(to_json_text(document))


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


@contextlib.contextmanager
def quiet_fd(fd: int) -> Iterator[None]:
    """Send what C and C++ libraries write to file descriptor ``fd`` (1: stdout, 2: stderr) to
    the null device while the block runs, then restore it. Python's own ``sys.stdout`` is
    flushed first, so nothing of ours is lost."""
    (sys.stdout if fd == 1 else sys.stderr).flush()
    try:
        saved = os.dup(fd)
    except OSError:  # no such descriptor (a daemon): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


# -- reading: one reader for every document -------------------------------------------------

#: Largest document read by default, bytes (rcmcal's documents are a few kB; a protocol ~30 kB).
MAX_DOCUMENT_BYTES = 8 << 20
#: Deepest nesting of lists and mappings in a document (rcmcal's own go 6 deep).
MAX_DEPTH = 64
#: Most nodes a YAML document may hold once its aliases are expanded (a protocol: ~4000).
MAX_NODES = 200_000
#: Longest prefix of a value quoted in an error message, characters.
QUOTE_CHARS = 60

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def quote(value: Any, limit: int = QUOTE_CHARS) -> str:
    """``repr(value)`` cut to ``limit`` characters, in time bounded by ``limit`` whatever the
    value's size (a list of a billion entries, a 10**400 integer, a shared-alias tree)."""
    parts: list[str] = []
    budget = [limit + 4]

    def put(text: str) -> bool:
        parts.append(text[: budget[0]])
        budget[0] -= len(text)
        return budget[0] > 0

    def walk(item: Any) -> bool:
        if isinstance(item, list | tuple | dict):
            opening, closing = (
                ("{", "}") if isinstance(item, dict) else "[]" if isinstance(item, list) else "()"
            )
            if not put(opening):
                return False
            pairs = item.items() if isinstance(item, dict) else ((None, v) for v in item)
            for i, (key, entry) in enumerate(pairs):
                if (i and not put(", ")) or (key is not None and not (walk(key) and put(": "))):
                    return False
                if not walk(entry):
                    return False
            return put(closing)
        if isinstance(item, int) and not isinstance(item, bool) and item.bit_length() > 128:
            return put(f"<an integer of about {int(item.bit_length() * 0.30103)} digits>")
        if isinstance(item, str | bytes) and len(item) > limit:
            return put(repr(item[: limit + 1]))
        return put(repr(item))

    walk(value)
    text = "".join(parts)
    return text if len(text) <= limit else text[: limit - 3] + "..."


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


def _yaml_loader() -> type:
    import yaml

    base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when available

    class DocumentLoader(base):  # type: ignore[misc, valid-type]
        """PyYAML's safe loader, with YAML 1.2 floats (``1e5``, ``1.0e308``: PyYAML's YAML 1.1
        reads them as strings)."""

    DocumentLoader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
        list("-+0123456789"),
    )
    return DocumentLoader


#: The loader :func:`parse_yaml` uses by default (see :func:`yaml_loader`).
_LOADERS: dict[str, type] = {}


def yaml_loader() -> type:
    """The safe YAML loader class of every document (subclass it to add a tag)."""
    if "default" not in _LOADERS:
        _LOADERS["default"] = _yaml_loader()
    return _LOADERS["default"]


def _check_structure(text: str, source: str, error: Callable[[str], Exception]) -> None:
    """Refuse a YAML text nested over :data:`MAX_DEPTH` or expanding (through aliases) to more
    than :data:`MAX_NODES` nodes, from its event stream alone: nothing is built."""
    import yaml

    starts = (yaml.SequenceStartEvent, yaml.MappingStartEvent)
    ends = (yaml.SequenceEndEvent, yaml.MappingEndEvent)
    anchors: dict[str, int] = {}
    stack: list[tuple[int, str | None]] = []  # (nodes so far, anchor) per open collection
    total = 0
    for event in yaml.parse(text, Loader=yaml_loader()):
        if isinstance(event, starts):
            if len(stack) >= MAX_DEPTH:
                _refuse(error, f"{source}: nested deeper than {MAX_DEPTH} levels")
            stack.append((1, event.anchor))
            continue
        if isinstance(event, ends):
            weight, anchor = stack.pop()
        elif isinstance(event, yaml.AliasEvent):
            weight, anchor = anchors.get(event.anchor, 1), None
        elif isinstance(event, yaml.ScalarEvent):
            weight, anchor = 1, event.anchor
        else:
            continue
        if anchor is not None:
            anchors[anchor] = weight
        if stack:
            stack[-1] = (stack[-1][0] + weight, stack[-1][1])
        else:
            total += weight
        if total + sum(w for w, _ in stack) > MAX_NODES:
            _refuse(
                error,
                f"{source}: expands to more than {MAX_NODES} values through its aliases "
                "(an alias bomb?)",
            )


def parse_yaml(
    text: str, source: str, error: Callable[[str], Exception], loader: type | None = None
) -> Any:
    """The YAML document of ``text`` (from ``source``, which errors name), loaded safely:
    depth and alias expansion bounded (:func:`_check_structure`), no Python tags.

    Raises:
        ``error``: one line, ``SOURCE: not valid YAML (...)`` or the bound exceeded.
    """
    import yaml

    try:
        _check_structure(text, source, error)
        return yaml.load(text, Loader=loader or yaml_loader())  # noqa: S506 - a SafeLoader
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or (str(exc).splitlines() or ["?"])[0]
        _refuse(error, f"{source}: not valid YAML{where} ({cut(problem)})")
    except (RecursionError, ValueError, OverflowError) as exc:
        _refuse(error, f"{source}: not valid YAML ({cut(str(exc))})")


def read_yaml_file(
    path: str | os.PathLike,
    what: str,
    error: Callable[[str], Exception],
    limit: int = MAX_DOCUMENT_BYTES,
    loader: type | None = None,
) -> Any:
    """The YAML document of the regular file ``path``, or ``error`` with one line naming
    ``what`` (e.g. "rig file") and the path: not a regular file, larger than ``limit`` bytes,
    not UTF-8, not valid YAML, too deep or an alias bomb (see :func:`parse_yaml`)."""
    text = read_text_file(path, what, error, limit)
    return parse_yaml(text, f"{what} {os.fspath(path)}", error, loader)


def _no_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


def _depth(document: Any) -> int:
    """The nesting depth of a parsed document (iterative: no recursion)."""
    deepest, todo = 0, [(document, 0)]
    while todo:
        node, depth = todo.pop()
        if isinstance(node, dict | list):
            deepest = max(deepest, depth + 1)
            if deepest > MAX_DEPTH:
                return deepest
            todo.extend((v, depth + 1) for v in (node.values() if isinstance(node, dict) else node))
    return deepest


def parse_json(text: str, source: str, error: Callable[[str], Exception]) -> Any:
    """Strict JSON (no NaN or Infinity; integers of at most 30 digits; nesting bounded)."""

    def integer(digits: str) -> int:
        if len(digits.lstrip("-")) > 30:
            raise ValueError(f"an integer of {len(digits)} digits")
        return int(digits)

    try:
        document = json.loads(text, parse_constant=_no_constant, parse_int=integer)
    except RecursionError:
        _refuse(error, f"{source}: not JSON (nested deeper than {MAX_DEPTH} levels)")
    except ValueError as exc:
        _refuse(error, f"{source}: not JSON ({cut((str(exc).splitlines() or ['?'])[0])})")
    if _depth(document) > MAX_DEPTH:
        _refuse(error, f"{source}: not JSON (nested deeper than {MAX_DEPTH} levels)")
    return document


def read_json_file(
    path: str | os.PathLike,
    what: str,
    error: Callable[[str], Exception],
    limit: int = MAX_DOCUMENT_BYTES,
) -> Any:
    """The JSON document of the regular file ``path`` (:func:`read_text_file`, then
    :func:`parse_json`), or ``error`` with one line."""
    text = read_text_file(path, what, error, limit)
    return parse_json(text, f"{what} {os.fspath(path)}", error)


def out_of_range(value: Any, low: float, high: float, unit: str = "") -> str | None:
    """None when ``value`` is a real finite number within ``[low, high]`` (a physical bound:
    beyond it, a typo or a hostile file), else what is wrong, naming the range and the value:
    ``must be a number within [1e-05, 1000] rad/s, got 5e-324``."""
    unit = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return f"must be a number (within [{low:g}, {high:g}]{unit}), got {quote(value)}"
    if not (low <= value <= high and math.isfinite(value)):  # no float() of a huge int
        return f"must be a number within [{low:g}, {high:g}]{unit}, got {quote(value)}"
    return None


class FieldReader:
    """Typed access to the fields of a parsed document (YAML or JSON): each check returns the
    value, or raises ``error`` with one line, ``PREFIX: WHERE: what is wrong``.

    Two phrasings, each its documents' own (users and tests read them): a protocol's
    ``KEY: expected a number, got 'x'`` (:meth:`key`, :meth:`mapping`, :meth:`list`,
    :meth:`string`, :meth:`number` and the checks built on them) and a robot spec's
    ``'KEY' must be a number, got str 'x'`` (:meth:`text`, :meth:`finite`, :meth:`table`).
    """

    def __init__(
        self,
        prefix: str,
        error: Callable[[str], Exception],
        largest: float = math.inf,
        most: int | None = None,
        longest: int | None = None,
    ) -> None:
        """``largest``: the default bound of :meth:`number`'s magnitude; ``most``: the default
        longest :meth:`list`; ``longest``: the longest :meth:`string` (beyond them: a typo or a
        hostile file)."""
        self.prefix = prefix
        self.error = error
        self.largest = largest
        self.most = most
        self.longest = longest

    def fail(self, *parts: str) -> NoReturn:
        """Raise the error ``PREFIX: PART: PART ...`` (the one line: no chained cause)."""
        raise self.error(": ".join((self.prefix, *parts))) from None

    @staticmethod
    def got(value: Any) -> str:
        """``value`` as a message shows it: its repr, cut to 60 characters (:func:`quote`)."""
        return quote(value)

    @staticmethod
    def shown(value: Any) -> str:
        """``value`` with its YAML type: ``str 'x'``, ``int 3``, ``null``."""
        return "null" if value is None else f"{type(value).__name__} {quote(value)}"

    @staticmethod
    def is_number(value: Any) -> bool:
        """An int or a float (a boolean is not a number)."""
        return not isinstance(value, bool) and isinstance(value, int | float)

    # -- a protocol's phrasing: ``KEY: expected ..., got VALUE`` ------------------------------

    def key(self, mapping: Mapping[str, Any], key: str, where: str, default: Any = ...) -> Any:
        """``mapping[key]``; ``default`` when absent (no default: ``WHERE KEY: missing``)."""
        if key not in mapping:
            if default is ...:
                self.fail(f"{where}{key}", "missing")
            return default
        return mapping[key]

    def mapping(self, value: Any, where: str) -> dict:
        if not isinstance(value, dict):
            self.fail(where, f"expected a mapping, got {self.got(value)}")
        return value

    def list(self, value: Any, where: str, most: int | None = None) -> list:
        most = self.most if most is None else most
        if not isinstance(value, list):
            self.fail(where, f"expected a list, got {self.got(value)}")
        if most is not None and len(value) > most:
            self.fail(where, f"expected at most {most} entries, got {len(value)}")
        return value

    def string(self, value: Any, where: str) -> str:
        if (
            not isinstance(value, str)
            or not value
            or (self.longest is not None and len(value) > self.longest)
        ):
            self.fail(where, f"expected a non-empty string, got {self.got(value)}")
        return value

    def number(
        self, value: Any, where: str, low: float | None = None, high: float | None = None
    ) -> float:
        """A finite number within ``[low, high]`` (default: within ``largest`` of 0)."""
        low = -self.largest if low is None else low
        high = self.largest if high is None else high
        if not self.is_number(value):
            self.fail(where, f"expected a number, got {self.got(value)}")
        if not math.isfinite(value):
            self.fail(where, f"expected a finite number, got {self.got(value)}")
        if not low <= value <= high:
            self.fail(where, f"expected a number within [{low:g}, {high:g}], got {quote(value)}")
        return float(value)

    def positive(self, value: Any, where: str, high: float | None = None) -> float:
        number = self.number(value, where, high=high)
        if number <= 0:
            self.fail(where, f"expected a positive number, got {quote(value)}")
        return number

    def integer(self, value: Any, where: str, low: int, high: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(where, f"expected an integer, got {self.got(value)}")
        if not low <= value <= high:
            self.fail(where, f"expected an integer within [{low}, {high}], got {quote(value)}")
        return value

    def boolean(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            self.fail(where, f"expected true or false, got {self.got(value)}")
        return value

    def vector(self, value: Any, where: str) -> tuple[float, float, float]:
        """Three finite numbers, not all zero."""
        items = self.list(value, where, most=3)
        if len(items) != 3:
            self.fail(where, f"expected three numbers, got {self.got(value)}")
        vector = tuple(self.number(v, f"{where}[{i}]") for i, v in enumerate(items))
        if not any(vector):
            self.fail(where, "must not be zero")
        return vector

    # -- a robot spec's phrasing: ``'KEY' must be ..., got TYPE VALUE`` -------------------------

    def text(self, data: Mapping[str, Any], key: str, default: str | None = None) -> str:
        """The stripped non-empty string ``data[key]``; ``default`` when absent (no default:
        the key is required)."""
        if key not in data:
            if default is None:
                self.fail(f"missing required key {key!r}")
            return default
        value = data[key]
        if not isinstance(value, str) or not value.strip():
            self.fail(f"{key!r} must be a non-empty string, got {self.shown(value)}")
        return value.strip()

    def finite(self, value: Any, where: str) -> float:
        """A finite number; ``where`` names it in the message (``'home.elbow'``)."""
        if not self.is_number(value):
            self.fail(f"{where} must be a number, got {self.shown(value)}")
        if not math.isfinite(value):
            self.fail(f"{where} must be finite, got {quote(value)}")
        return float(value)

    def table(self, data: Mapping[str, Any], key: str) -> Mapping[str, Any]:
        """The mapping ``data[key]`` with string keys (absent or empty: ``{}``)."""
        value = data.get(key) or {}
        if not isinstance(value, Mapping):
            self.fail(f"{key!r} must be a mapping (name: value), got {self.shown(value)}")
        for name in value:
            if not isinstance(name, str):
                self.fail(f"{key!r}: keys must be strings, got {self.shown(name)}")
        return value
