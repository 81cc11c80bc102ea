"""What every command shares: exit codes, the stdout console, bad-input exits, error logs.

Bad input always ends the same way: one line ``error: <message>`` on stderr
and exit code 2, nothing written, no traceback. Load a scenario with
:func:`load_or_exit`; wrap other input checks in :func:`exit_on_bad_input`
(it turns a :class:`~uavsec_cli.errors.UavsecError` into that line). An
internal failure writes its traceback to ``<results folder>/logs/<name>``
(:func:`log_traceback`) and ends with one line and exit code 1.

This module imports nothing heavy (no pyarrow, pandas or numpy): every
command's parent process imports it.
"""

from __future__ import annotations

import enum
import traceback
import types
import typing
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

import typer
import typer.core
from rich.console import Console
from rich.table import Table

from ..errors import UavsecError
from ..scenario import Scenario, load_scenario

EXIT_OK = 0
EXIT_INTERNAL = 1  # an internal failure: one line on stderr, the traceback in a log
EXIT_BAD_INPUT = 2  # bad input: one line on stderr, nothing written (README, "Commands")
EXIT_INTERRUPTED = 130  # 128 + SIGINT
RUN_ERROR_LOG = "error.log"  # <results folder>/logs/: an internal failure of `uavsec run`
PLOT_ERROR_LOG = (
    "plot-error-{figure}.log"  # <results folder>/logs/: a drawing failure of `uavsec plot`
)


# --------------------------------------------------------------------------- exits


def fail_bad_input(message: str) -> NoReturn:
    """Print ``error: <message>`` to stderr and exit with code 2."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(EXIT_BAD_INPUT)


def fail_internal(message: str) -> NoReturn:
    """Print ``error: <message>`` to stderr and exit with code 1."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(EXIT_INTERNAL)


@contextmanager
def exit_on_bad_input() -> Iterator[None]:
    """Turn a :class:`~uavsec_cli.errors.UavsecError` (ScenarioError,
    UsageError) raised inside into one line on stderr and exit code 2."""
    try:
        yield
    except UavsecError as err:
        fail_bad_input(str(err))


def set_option(help: str) -> Any:
    """The repeatable ``--set KEY=VALUE`` option of every command that reads a scenario file
    (run, validate, landscape; applied by :mod:`.overrides`), with the command's own help."""
    return typer.Option("--set", metavar="KEY=VALUE", show_default=False, help=help)


def load_or_exit(path: Path) -> Scenario:
    """Load and validate a scenario; on any problem, exit 2 with one line."""
    with exit_on_bad_input():
        return load_scenario(path)


def check_out_folder(out: Path) -> None:
    """``--out`` must be a folder or not exist yet (checked before anything is written)."""
    if out.exists() and not out.is_dir():
        fail_bad_input(f"--out {out}: exists and is not a folder")


class Command(typer.core.TyperCommand):
    """A command whose choice options end a bad value like all bad input: one line, exit 2.

    typer checks the value of an option typed by an Enum against its
    members; a value that is none of them is reported as
    ``error: --format: 'xml' is not one of 'table', 'csv', 'json'.``
    instead of typer's framed usage message. Other usage errors (an
    unknown option, a missing argument, a number out of range) keep
    typer's own message.
    """

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        try:
            return super().parse_args(ctx, args)
        except typer.BadParameter as err:
            param = err.param
            if param is None or param.name not in self._choice_params():
                raise
            name = "/".join(getattr(param, "opts", ())) or str(param.name)
            fail_bad_input(f"{name}: {err.message.removeprefix('Value error, ')}")

    def _choice_params(self) -> set[str]:
        """The names of the parameters whose type is an Enum (or an optional one)."""
        hints = typing.get_type_hints(self.callback) if self.callback else {}
        return {name for name, hint in hints.items() if _enum_type(hint) is not None}


def _enum_type(hint: Any) -> type[enum.Enum] | None:
    """The Enum of a type hint ``E`` or ``E | None``; None for any other hint."""
    options = typing.get_args(hint) if typing.get_origin(hint) in _UNIONS else (hint,)
    enums = [t for t in options if isinstance(t, type) and issubclass(t, enum.Enum)]
    return enums[0] if enums else None


_UNIONS = (typing.Union, types.UnionType)


# --------------------------------------------------------------------------- output


def stdout_console() -> Console:
    """A rich console on the current stdout (made per call, so tests capture it)."""
    return Console(highlight=False)


def print_table(table: Table, natural: bool = False) -> None:
    """Print a table on stdout; when stdout is not a terminal (or ``natural``), at full width.

    In a terminal a table wider than it is squeezed, its cells wrapped; ``natural`` keeps
    every cell on one line and lets the terminal wrap the rows (``| less -S`` scrolls them).
    """
    console = stdout_console()
    if natural or not console.is_terminal:
        needed = console.measure(table, options=console.options.update(width=10_000)).maximum
        if needed > console.width:
            console = Console(highlight=False, width=needed)
    console.print(table)


def print_lines(lines: Sequence[str] | str) -> None:
    """Print text on stdout as it is: no markup, no wrapping."""
    text = lines if isinstance(lines, str) else "\n".join(lines)
    stdout_console().print(text, markup=False, soft_wrap=True)


# --------------------------------------------------------------------------- error logs


def log_traceback(root: Path, name: str, head: str = "") -> str:
    """Write the current exception's traceback to ``<root>/logs/<name>``; say where it went.

    Returns ``"traceback in <path>"``, or ``"could not write the traceback
    log"`` when the file cannot be written, for the one line on stderr.
    """
    from .. import store  # pyarrow: only once something failed
    from ..portable import portable_text

    path = root / store.LOG_DIR / name
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        text = head + traceback.format_exc()  # written without absolute paths: a folder moves
        store.atomic_write_text(
            path, portable_text(text, root if store.is_results_dir(root) else None)
        )
    except OSError:
        return "could not write the traceback log"
    return f"traceback in {path}"
