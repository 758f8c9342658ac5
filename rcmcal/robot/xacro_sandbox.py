"""Expanding xacro as the untrusted program it is.

A ``.xacro`` file is a program: its ``${...}`` and ``$(eval ...)`` expressions are Python, and
``xacro.load_yaml``, ``<xacro:include>`` and ``$(find)`` read files. xacro's own sandbox bans only
names that start with ``__``, so rcmcal never expands a xacro file in its own process. It runs
xacro in a child process (:func:`expand_xacro`) that:

- has a time limit (:data:`TIME_LIMIT_S`, wall clock and CPU) and a memory limit
  (:data:`MEMORY_LIMIT_BYTES`, address space);
- evaluates expressions with no ``python`` namespace beyond :data:`SAFE_BUILTINS` and ``math``,
  and refuses any attribute or name that starts with ``_`` or reaches Python's internals
  (:data:`REFUSED_ATTRIBUTES`), before anything is evaluated;
- reads files only inside the allowed folders: the package paths given, the folders of
  ``ROS_PACKAGE_PATH`` and ``AMENT_PREFIX_PATH``, every package ``$(find)`` found, and the
  package that holds the xacro file (its own folder when no ``package.xml`` is above it);
- writes no file, starts no process, opens no socket and imports no module once expansion
  begins (a Python audit hook refuses them).

A refusal is one line naming what was refused. Standard library only on the child's side.
"""

from __future__ import annotations

import ast
import contextlib
import importlib
import importlib.util
import io
import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rcmcal.errors import ArgumentError, RcmcalError, RobotModelError
from rcmcal.robot.packages import enclosing_package, find_package, search_roots

#: Wall-clock and CPU limit of one expansion (s). Real descriptions expand in well under 1 s.
TIME_LIMIT_S = 6.0
#: Address-space limit of the expansion process (bytes).
MEMORY_LIMIT_BYTES = 1 << 30
#: What an expression may call as ``python.NAME`` (and the few xacro exposes directly).
SAFE_BUILTINS = (
    "abs", "all", "any", "bool", "complex", "dict", "divmod", "enumerate", "filter", "float",
    "frozenset", "int", "isinstance", "len", "list", "map", "max", "min", "ord", "range",
    "repr", "reversed", "round", "set", "slice", "sorted", "str", "sum", "tuple", "zip",
    "True", "False", "None",
)  # fmt: skip
#: Attributes an expression may not read (besides every name that starts with ``_``): string
#: formatting reaches attributes by name, and frames and code objects reach module globals.
REFUSED_ATTRIBUTES = frozenset(
    {
        "format", "format_map", "mro",
        "gi_frame", "gi_code", "gi_yieldfrom", "ag_frame", "ag_code", "cr_frame", "cr_code",
        "f_back", "f_globals", "f_locals", "f_builtins", "f_code", "tb_frame", "tb_next",
    }
)  # fmt: skip
#: Audit events the expansion may raise; any other is refused.
_ALLOWED_EVENTS = frozenset({"open", "os.listdir", "os.scandir", "glob.glob", "glob.glob/2",
                             "compile", "exec", "sys._getframe", "builtins.id"})  # fmt: skip
_WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND
#: Modules xacro imports lazily, imported before the expansion starts.
_PRELOADED = ("glob", "yaml", "xml.dom.minidom", "xml.dom.expatbuilder", "xml.dom.xmlbuilder")
_CHILD = (
    "import sys; sys.path.insert(0, sys.argv[1]); import rcmcal.robot.xacro_sandbox as s; s.child()"
)


def xacro_available() -> bool:
    """Whether the ``xacro`` package is installed (``pip install 'rcmcal[xacro]'``)."""
    try:
        return importlib.util.find_spec("xacro") is not None
    except (ImportError, ValueError):
        return False


def expand_xacro(
    path: Path, xacro_args: tuple[tuple[str, str], ...] = (), package_paths: tuple[str, ...] = ()
) -> bytes:
    """The URDF bytes a xacro file expands to, expanded in a limited child process.

    Raises :class:`RobotModelError` (or :class:`ArgumentError` for a package not found) with a
    one-line reason.
    """
    if not xacro_available():
        raise RobotModelError(
            f"{path} is a xacro file; expanding it needs the xacro package: "
            "pip install 'rcmcal[xacro]'"
        )
    request = {"path": str(path), "args": list(xacro_args), "package_paths": list(package_paths)}
    package_root = str(Path(__file__).resolve().parent.parent)
    try:
        done = subprocess.run(
            [sys.executable, "-I", "-c", _CHILD, package_root],
            input=json.dumps(request).encode(),
            capture_output=True,
            timeout=TIME_LIMIT_S,
        )
    except subprocess.TimeoutExpired:
        raise RobotModelError(_time_limit(path)) from None
    if done.returncode == 0:
        return done.stdout
    raise _child_error(path, done.returncode, done.stderr.decode("utf-8", "replace"))


def _time_limit(path: Path) -> str:
    return (
        f"xacro cannot expand {path}: it ran past the {TIME_LIMIT_S:g} s time limit "
        "(an expression that never ends?)"
    )


def _child_error(path: Path, code: int, stderr: str) -> RcmcalError:
    lines = [line for line in stderr.splitlines() if line.strip()]
    try:
        report = json.loads(lines[-1]) if lines else {}
    except json.JSONDecodeError:
        report = {}
    if isinstance(report, dict) and report.get("argument"):
        return ArgumentError(str(report["argument"]), str(report.get("message", "")))
    if isinstance(report, dict) and report.get("message"):
        return RobotModelError(f"xacro cannot expand {path}: {report['message']}")
    if code in (-9, -24):  # SIGKILL, SIGXCPU: the CPU limit
        return RobotModelError(_time_limit(path))
    last = lines[-1].strip() if lines else f"the expansion process ended with code {code}"
    return RobotModelError(f"xacro cannot expand {path}: {last}")


# -- the child's side ----------------------------------------------------------------------------


class Refused(Exception):
    """Something the sandbox does not allow; the message says what."""


def check_expression(text: str) -> ast.Expression:
    """Parse one expression and refuse names and attributes that reach Python's internals."""
    tree = ast.parse(text.strip(), "<xacro expression>", "eval")
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and (
            node.attr.startswith("_") or node.attr in REFUSED_ATTRIBUTES
        ):
            raise Refused(f"attribute {node.attr!r} is not allowed in a xacro expression")
        if isinstance(node, ast.Name) and node.id.startswith("_"):
            raise Refused(f"name {node.id!r} is not allowed in a xacro expression")
    return tree


class _Guard:
    """The audit hook: file reads inside the allowed folders; nothing else from outside."""

    def __init__(self, folders: list[Path]) -> None:
        self.folders = [os.path.realpath(f) for f in folders]
        self.active = False
        self.refused: str | None = None

    def allow(self, folder: Path) -> None:
        self.folders.append(os.path.realpath(folder))

    def inside(self, path: object) -> bool:
        if isinstance(path, bytes):
            path = os.fsdecode(path)
        if not isinstance(path, str | os.PathLike):
            return False
        real = os.path.realpath(path)
        return any(real == f or real.startswith(f.rstrip(os.sep) + os.sep) for f in self.folders)

    def __call__(self, event: str, args: tuple) -> None:
        if not self.active:
            return
        reason = self._reason(event, args)
        if reason is not None:
            self.refused = self.refused or reason
            raise Refused(reason)

    def _reason(self, event: str, args: tuple) -> str | None:
        if event == "import":
            return f"importing {args[0]} is not allowed while expanding xacro"
        if event not in _ALLOWED_EVENTS:
            return f"{event} is not allowed while expanding xacro"
        if event == "open":
            path, mode, flags = (tuple(args) + (None, None, None))[:3]
            writes = (isinstance(mode, str) and any(c in mode for c in "wax+")) or (
                isinstance(flags, int) and flags & _WRITE_FLAGS
            )
            if writes:
                return f"writing {path} is not allowed while expanding xacro"
            if not self.inside(path):
                return f"reading {path} is not allowed: it is outside the package paths given"
        if event in ("os.listdir", "os.scandir") and args and args[0] is not None:
            if not self.inside(args[0]):
                return f"listing {args[0]} is not allowed: it is outside the package paths given"
        return None


def _limit_resources() -> None:
    try:
        import resource
    except ImportError:  # not POSIX: the parent's wall-clock limit still holds
        return
    cpu = int(TIME_LIMIT_S) + 1
    for limit, value in ((resource.RLIMIT_AS, MEMORY_LIMIT_BYTES), (resource.RLIMIT_CPU, cpu)):
        with contextlib.suppress(ValueError, OSError):  # macOS does not enforce RLIMIT_AS
            resource.setrlimit(limit, (value, value))


def _safe_eval(expr: str, globals: dict, locals: Any = None) -> Any:  # noqa: A002 - xacro's API
    code = compile(check_expression(expr), "<xacro expression>", "eval")
    globals.update(__builtins__={})
    return eval(code, globals, locals)


def _restrict(xacro: Any, substitution: Any, find: Callable[[str], str]) -> None:
    """Swap xacro's evaluators, its ``python`` namespace and ``$(find)`` for the sandbox's."""
    import builtins

    symbols = xacro._global_symbols
    safe = {name: getattr(builtins, name) for name in SAFE_BUILTINS}
    python = xacro.NameSpace()
    python.update(safe)
    symbols["python"] = python
    xacro.safe_eval = _safe_eval
    substitution._eval_find = find
    substitution._eval_dict["find"] = find

    def substitution_eval(s: str, context: dict) -> str:
        context.setdefault("arg", {})

        def arg(name: str) -> Any:
            return substitution.convert_value(substitution._eval_arg(name, context["arg"]), "auto")

        def dirname() -> str:
            return substitution._eval_dirname(context["filename"])

        functions = {**substitution._eval_dict, "arg": arg, "dirname": dirname}
        code = compile(check_expression(s), "<xacro $(eval)>", "eval")
        names = substitution._DictWrapper(context["arg"], functions)
        return str(eval(code, {"__builtins__": dict(safe)}, names))

    substitution._eval = substitution_eval


def _reason(exc: BaseException, guard: _Guard) -> BaseException | str:
    """The one-line reason of a failed expansion (or the rcmcal error to pass on)."""
    if guard.refused:
        return guard.refused
    chain = [exc]
    while getattr(chain[-1], "exc", None) is not None and len(chain) < 20:
        chain.append(chain[-1].exc)
    for inner in chain:
        if isinstance(inner, RcmcalError):
            return inner
        if isinstance(inner, Refused):
            return str(inner)
        if isinstance(inner, MemoryError):
            return f"it ran past the {MEMORY_LIMIT_BYTES / 2**30:g} GiB memory limit"
        if isinstance(inner, RecursionError):
            return "it nests too deeply (recursive macros?)"
        if type(inner).__name__ == "ArgException" and inner.args:
            return f"undefined xacro argument {inner.args[0]!r}; give it as NAME:=VALUE"
    if type(exc).__name__ == "XacroException" and exc.args and exc.args[0]:
        return _first_line(str(exc.args[0]))
    return _first_line(str(exc)) if str(exc).strip() else type(exc).__name__


def _first_line(text: str) -> str:
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[0] if lines else "unknown error"


def _report(reason: BaseException | str) -> None:
    if isinstance(reason, ArgumentError):
        document = {"argument": reason.argument, "message": reason.message}
    else:
        document = {"message": str(reason)}
    sys.stderr.write("\n" + json.dumps(document) + "\n")
    sys.stderr.flush()
    os._exit(2)


def child() -> None:
    """The child process: read the request on stdin, write the URDF on stdout (exit 0), or one
    JSON line ``{"message": ...}`` (``"argument"`` too for a bad argument) on stderr (exit 2)."""
    _limit_resources()
    request = json.loads(sys.stdin.read())
    path = Path(request["path"]).resolve()
    package_paths = tuple(request["package_paths"])
    import xacro
    import xacro.substitution_args as substitution

    for module in _PRELOADED:  # no import is allowed once expansion starts
        importlib.import_module(module)

    home = enclosing_package(path) or path.parent
    guard = _Guard([home] + [root for _, root in search_roots(package_paths)])

    def find(package: str) -> str:
        guard.active = False  # the package search lists the search roots themselves
        try:
            folder = find_package(package, package_paths).resolve()
        finally:
            guard.active = True
        guard.allow(folder)
        return str(folder)

    _restrict(xacro, substitution, find)
    sys.addaudithook(guard)
    chatter = io.StringIO()
    guard.active = True
    try:
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            document = xacro.process_file(str(path), mappings=dict(map(tuple, request["args"])))
            data = document.toxml(encoding="utf-8")
    except SystemExit:
        _report(guard.refused or _first_line(chatter.getvalue()))
    except BaseException as exc:  # noqa: BLE001 - xacro raises its own, expat's, name errors...
        _report(_reason(exc, guard))
    guard.active = False
    sys.stdout.buffer.write(data)
    sys.stdout.flush()
    os._exit(0)
