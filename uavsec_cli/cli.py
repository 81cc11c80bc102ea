"""The ``uavsec`` command line: validate, keys, run, show, plot.

Thin by design: each command parses its arguments, calls one library
function and prints. To add a command, write one ``@app.command()`` function;
load its scenario with :func:`load_or_exit` and wrap other input checks in
:func:`exit_on_bad_input`, so bad input always ends the same way: one line
``error: <message>`` on stderr and exit code 2, no traceback.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from typing import Annotated, NoReturn

import typer
import typer.core
from rich.console import Console
from rich.table import Table
from rich.text import Text

from .errors import UavsecError
from .scenario import Case, Scenario, expand_cases, load_scenario, scenario_to_toml
from .scenario.schema import eavesdropper_regions

EXIT_BAD_INPUT = 2  # bad input: one line on stderr, nothing written (README, "Commands")


def _flags_shown_as_flags() -> None:
    """Show no value placeholder after a flag (``--force``, ``--help``) in the help.

    typer's rich help prints the type of every option, flags included, as if
    ``--force`` took a ``<bool>`` value; a flag takes none, so its type column
    is left empty. Options that take a value are unchanged.
    """
    option = getattr(typer.core, "TyperOption", None)
    original = getattr(option, "display_type_rich", None)
    if original is None or getattr(original, "flags_shown_as_flags", False):
        return

    def display_type_rich(self, ctx):
        return None if getattr(self, "is_flag", False) else original(self, ctx)

    display_type_rich.flags_shown_as_flags = True
    option.display_type_rich = display_type_rich


_flags_shown_as_flags()

app = typer.Typer(
    name="uavsec",
    help="MPC-enabled UAV trajectory and secure beamforming/AN design.",
    no_args_is_help=True,
    add_completion=True,  # --install-completion / --show-completion for bash, zsh, fish, PowerShell
)


def version() -> str:
    """The installed uavsec version ("unknown" when run from a tree that is not installed)."""
    try:
        return metadata.version("uavsec")
    except metadata.PackageNotFoundError:
        return "unknown"


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"uavsec {version()}")
        raise typer.Exit()


@app.callback()
def main(
    show_version: Annotated[
        bool,
        typer.Option(
            "--version",
            is_eager=True,
            callback=_print_version,
            help="Print the uavsec version and exit.",
        ),
    ] = False,
) -> None:
    """MPC-enabled UAV trajectory and secure beamforming/AN design."""


# --------------------------------------------------------------------------
# Helpers for commands
# --------------------------------------------------------------------------


def fail_bad_input(message: str) -> NoReturn:
    """Print ``error: <message>`` to stderr and exit with code 2."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(EXIT_BAD_INPUT)


@contextmanager
def exit_on_bad_input() -> Iterator[None]:
    """Turn a :class:`~uavsec_cli.errors.UavsecError` (ScenarioError,
    UsageError) raised inside into one line on stderr and exit code 2."""
    try:
        yield
    except UavsecError as err:
        fail_bad_input(str(err))


def load_or_exit(path: Path) -> Scenario:
    """Load and validate a scenario; on any problem, exit 2 with one line."""
    with exit_on_bad_input():
        return load_scenario(path)


def stdout_console() -> Console:
    """A rich console on the current stdout (made per call, so tests capture it)."""
    return Console(highlight=False)


def cases_table(cases: Sequence[Case], title: str | None = None) -> Table:
    """A rich table of cases: case_id, method, seed and one column per swept key."""
    swept_keys = [key for key, _ in cases[0].swept] if cases else []
    table = Table(title=title)
    table.add_column("case_id", no_wrap=True, min_width=12)
    table.add_column("method", no_wrap=True)
    table.add_column("seed", justify="right")
    for key in swept_keys:
        table.add_column(key, justify="right")
    for case in cases:
        swept = [_format_value(value) for _, value in case.swept]
        table.add_row(*(Text(cell) for cell in (case.case_id, case.method, str(case.seed), *swept)))
    return table


def _format_value(value: object) -> str:
    if value is None:  # a swept key the case's method does not read
        return "-"
    if isinstance(value, tuple):
        return "[" + ", ".join(_format_value(v) for v in value) + "]"
    return repr(value) if isinstance(value, float) else str(value)


# --------------------------------------------------------------------------
# Commands
# --------------------------------------------------------------------------


@app.command()
def validate(
    scenario: Annotated[
        Path,
        typer.Argument(
            metavar="SCENARIO.toml", help="The scenario file to check.", show_default=False
        ),
    ],
    explain: Annotated[
        bool,
        typer.Option(
            "--explain", help="Comment every key with its unit and meaning (docs/scenarios.md)."
        ),
    ] = False,
) -> None:
    """Check a scenario file; print its resolved form and its cases."""
    resolved = load_or_exit(scenario)
    cases = expand_cases(resolved)
    text = scenario_to_toml(resolved)
    if explain:
        from .cli_keys import explain_toml

        text = explain_toml(text)
    typer.echo(text, nl=False)
    console = stdout_console()
    console.print(cases_table(cases, title="cases"))
    console.print(placement_lines(resolved), markup=False, soft_wrap=True)
    console.print(f"{len(cases)} case{'s' if len(cases) != 1 else ''}", markup=False)


def placement_lines(scenario: Scenario) -> str:
    """Which users and which eavesdropper the cases use (those of the file: there are no defaults)."""
    users = ", ".join(_format_value(u.position_m) for u in scenario.users)
    lines = [f"users in force: {len(scenario.users)} at {users} m (ground x, y)"]
    counts = dict(scenario.sweep).get("users.count")
    if counts:
        lines.append(
            "users.count sweeps the first " + ", ".join(str(c) for c in counts) + " of them"
        )
    for n, region in enumerate(eavesdropper_regions(scenario)):
        radius = (
            f", within {_format_value(region.error_radius_m)} m"
            if region.error_radius_m > 0
            else ""
        )
        lines.append(f"eavesdropper {n + 1} at {_format_value(region.position_m)} m{radius}")
    return "\n".join(lines)


# `keys` lives in cli_keys (the key reference, generated from the schema).
from . import cli_keys  # noqa: E402

app.command("keys")(cli_keys.keys)

# `run` and `show` live in cli_run (sweep, store, summary); registered here.
from . import cli_run  # noqa: E402  (cli_run imports this module lazily, inside its commands)

app.command("run")(cli_run.run)
app.command("show")(cli_run.show)

# `plot` lives in cli_plot (the paper's figures and the standard report, from stored results).
from . import cli_plot  # noqa: E402

app.command("plot")(cli_plot.plot)
