"""The one build path of every plugin object: a robot driver, a camera driver, a tracker driver
or a segmenter, from its spec's factory.

:func:`build` calls the factory, checks that what it returned has the protocol's required
methods (:data:`rcmcal.contracts.REQUIRED`) and gives it the defaults of the optional members it
lacks (:func:`rcmcal.contracts.complete`). A factory that raises (anything but rcmcal's own
one-line errors and a real signal) or returns the wrong object is one
:class:`~rcmcal.errors.PluginError` line naming the kind, the name and the plugin: exit code 2,
never a traceback. Robots are descriptors, not built objects: the manager checks them when
their hook runs (:mod:`rcmcal.plugin.manager`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from rcmcal.contracts import complete, missing_methods
from rcmcal.errors import Interrupted, PluginError, RcmcalError
from rcmcal.plugin.specs import CameraDriverSpec, RobotDriverSpec, SegmenterSpec, TrackerDriverSpec

#: The contract kind (a key of :data:`rcmcal.contracts.REQUIRED`) of each spec type.
KIND_OF: Mapping[type, str] = {
    RobotDriverSpec: "robot driver",
    CameraDriverSpec: "camera driver",
    TrackerDriverSpec: "tracker driver",
    SegmenterSpec: "segmenter",
}
#: Characters of a factory's exception message kept in the one line.
REASON_CHARS = 200

Spec = RobotDriverSpec | CameraDriverSpec | TrackerDriverSpec | SegmenterSpec


def kind_of(spec: Spec) -> str:
    """The contract kind of ``spec`` (``"camera driver"`` ...)."""
    for spec_type, kind in KIND_OF.items():
        if isinstance(spec, spec_type):
            return kind
    raise TypeError(f"not a plugin spec: {type(spec).__name__}")


def describe(spec: Spec, plugin: str | None = None) -> str:
    """``camera driver 'lab' (plugin 'rcmcal_lab')``: how a message names what is built."""
    where = f"{kind_of(spec)} {spec.name!r}"
    return f"{where} (plugin {plugin!r})" if plugin else where


def build(spec: Spec, arguments: Mapping[str, Any] | None = None, plugin: str | None = None) -> Any:
    """``spec.factory(**arguments)``, checked and completed.

    Args:
        spec: the descriptor a plugin registered.
        arguments: the factory's keyword arguments (options, ``setup`` and ``context``).
        plugin: the plugin that registered ``spec`` (named in messages), if known.

    Raises:
        PluginError: the factory raised, or returned an object lacking a required method, or
            one that lacks an optional member and takes no attribute.
        RcmcalError: the factory's own one-line refusal, passed on.
    """
    kind = kind_of(spec)
    where = describe(spec, plugin)
    try:
        built = spec.factory(**dict(arguments or {}))
    except (RcmcalError, Interrupted):
        raise
    except BaseException as exc:  # noqa: BLE001 - a plugin's bug, reported as one line
        lines = str(exc).strip().splitlines()
        reason = f"{type(exc).__name__}: {lines[0][:REASON_CHARS]}" if lines else type(exc).__name__
        raise PluginError(f"{where}: its factory raised {reason}") from None
    lacking = missing_methods(built, kind)
    if lacking:
        raise PluginError(
            f"{where}: its factory returned {type(built).__name__}, not a {kind} (no "
            f"{', '.join(f'{name}()' for name in lacking)})"
        )
    try:
        return complete(built, kind)
    except PluginError as exc:
        raise PluginError(f"{where}: {exc}") from None
