"""Exceptions for bad input (exit code 2 and a one-line message; README, "Commands").

Each error carries the ``file`` it concerns, the dotted ``key`` inside it and
the ``reason``. ``str(error)`` joins the parts that are present into one line::

    scenarios/x.toml: limits.z_min_m: must be <= limits.z_max_m (900.0), got 950.0

Library code raises these; only :mod:`uavsec_cli.cli` turns them into a
message on stderr and an exit code.
"""

from __future__ import annotations


class UavsecError(Exception):
    """Bad input: names the file, the dotted key and the reason.

    Parameters
    ----------
    reason
        What is wrong, e.g. ``"must be >= 1, got 0"``.
    key
        The dotted key, e.g. ``"mpc.horizon"``; None when the whole file is
        at fault (missing, unreadable, not TOML).
    file
        The path as the user gave it; None when not known yet.
    """

    def __init__(self, reason: str, *, key: str | None = None, file: str | None = None):
        super().__init__(reason)
        self.reason = reason
        self.key = key
        self.file = file

    def __str__(self) -> str:
        parts = (self.file, self.key, self.reason)
        return " ".join(": ".join(p for p in parts if p).splitlines())  # always one line

    def __reduce__(self):
        # Keep key and file when the error crosses a process boundary.
        return (_rebuild, (type(self), self.reason, self.key, self.file))


def _rebuild(cls: type[UavsecError], reason: str, key: str | None, file: str | None) -> UavsecError:
    return cls(reason, key=key, file=file)


class ScenarioError(UavsecError):
    """A scenario file is missing, unreadable, not TOML, or invalid (docs/scenarios.md)."""


class UsageError(UavsecError):
    """A command was given bad arguments, e.g. a results folder that is not one."""
