"""Exceptions that mean "bad input" (the CLI prints them as one line and exits with code 2),
and :class:`Interrupted`, a signal (exit code 130)."""

from __future__ import annotations


class RcmcalError(Exception):
    """Base class of every error rcmcal reports to users as bad input or usage (exit code 2)."""


class RobotModelError(RcmcalError):
    """A URDF cannot be used: unreadable, malformed, no movable joints, unknown frame, ..."""


class ManeuverError(RcmcalError):
    """A pivot maneuver cannot be executed: outside the joint limits, or the IK fails."""


class PluginError(RcmcalError):
    """A plugin is broken, or two plugins register the same name."""


class UnknownNameError(RcmcalError):
    """A robot, segmenter or driver name that no plugin registers."""


class OutputError(RcmcalError):
    """An output cannot be written, or would overwrite an input or another output."""


class ArgumentError(RcmcalError):
    """A bad value of one named library argument (``home``, ``needle_axis``, ...).

    The message names the argument as the library knows it; the CLI shows it as its flag.
    """

    def __init__(self, argument: str, message: str) -> None:
        super().__init__(f"{argument}: {message}")
        self.argument = argument
        self.message = message


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM received by the ``rcmcal`` program (raised by its signal handler).

    A subclass of ``KeyboardInterrupt``, so every ``except KeyboardInterrupt`` still stops the
    robot and cleans up; unlike a plugin that raises ``KeyboardInterrupt`` itself (skipped as a
    broken plugin), it is never swallowed: the command ends with exit code 130.
    """
