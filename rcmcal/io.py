"""The I/O edge: atomic file writes, output-path checks, strict JSON and typed document fields.

Every file rcmcal writes goes through :func:`atomic_write`: the content lands in a temporary
file beside the target and is moved onto it only once complete, so a failure (full disk,
interrupt) never leaves a half-written file; a command's several outputs go through one
:class:`OutputTransaction`, all of them written or none. ``OSError`` while writing becomes an
:class:`~rcmcal.errors.OutputError` that names the path (the CLI prints it as one line, exit 2).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, NoReturn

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
            output is an existing directory.
    """
    seen: dict[Path, str] = {}
    read = {_identity(p): str(p) for p in inputs if isinstance(p, str | os.PathLike) and p}
    for out in outputs:
        if out is None or out == "":
            continue
        key = _identity(out)
        if Path(out).is_dir():
            raise OutputError(f"output {out} is an existing directory; give a file name")
        if key in seen:
            raise OutputError(f"two outputs name the same file: {seen[key]} and {out}")
        if key in read:
            raise OutputError(f"output {out} is also an input ({read[key]}); give another name")
        seen[key] = str(out)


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

    Raises:
        OutputError: the file cannot be written (read-only, full disk, a directory, ...).
    """
    target = Path(path)
    if target.is_dir():
        raise OutputError(f"cannot write {target}: it is a directory")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual permissions
        write(tmp_path)
        os.replace(tmp_path, target)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
    finally:
        if tmp_path.exists():
            tmp_path.unlink()
    return target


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
        target = Path(path)
        if target.is_dir():
            raise OutputError(f"cannot write {target}: it is a directory")
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
            os.close(fd)
            os.chmod(tmp, 0o666 & ~_umask())
        except OSError as exc:
            raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
        self._staged.append((Path(tmp), target))
        return Path(tmp)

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
        """Move every staged file onto its target; on a failure undo the moves made."""
        done: list[tuple[Path, Path | None]] = []  # (target, its earlier version kept aside)
        try:
            for staged, target in self._staged:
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
            raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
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


def read_yaml_file(path: str | os.PathLike, what: str, error: type[Exception]) -> Any:
    """The YAML document of the file ``path``, or ``error`` with one line naming ``what`` (e.g.
    "rig file") and the path: an unreadable file, a non-UTF-8 one, or invalid YAML."""
    import yaml

    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise error(
            f"cannot read {what} {source}: {getattr(exc, 'strerror', None) or exc}"
        ) from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise error(f"{source}: not valid YAML ({str(exc).splitlines()[0]})") from None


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
        """``value`` as a message shows it: its repr, cut to 60 characters."""
        text = repr(value)
        return text if len(text) <= 60 else text[:57] + "..."

    @staticmethod
    def shown(value: Any) -> str:
        """``value`` with its YAML type: ``str 'x'``, ``int 3``, ``null``."""
        return "null" if value is None else f"{type(value).__name__} {value!r}"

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
            self.fail(where, f"expected a number within [{low:g}, {high:g}], got {value!r}")
        return float(value)

    def positive(self, value: Any, where: str, high: float | None = None) -> float:
        number = self.number(value, where, high=high)
        if number <= 0:
            self.fail(where, f"expected a positive number, got {value!r}")
        return number

    def integer(self, value: Any, where: str, low: int, high: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(where, f"expected an integer, got {self.got(value)}")
        if not low <= value <= high:
            self.fail(where, f"expected an integer within [{low}, {high}], got {value!r}")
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
            self.fail(f"{where} must be finite, got {value!r}")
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
