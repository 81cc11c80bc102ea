"""The ``uavsec validate`` command: check a scenario file, print it resolved and its cases."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import formatting
from ..scenario import Scenario, expand_cases, scenario_to_toml
from ..scenario.regions import Disc, placement_of, point_count
from ..scenario.schema import eavesdropper_regions
from .common import exit_on_bad_input, print_lines, set_option, stdout_console
from .tables import cases_table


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
    sets: Annotated[
        list[str] | None,
        set_option(
            "Override one scenario key as `uavsec run --set` does, e.g. --set mpc.horizon=3 "
            "or --set 'sweep.mpc.horizon=[1,3]' (repeatable): check the variation before running it."
        ),
    ] = None,
) -> None:
    """Check a scenario file; print its resolved form and its cases."""
    from .overrides import load_with_overrides, overrides_comment

    assignments = tuple(sets or ())
    resolved = load_with_overrides(scenario, assignments)
    with exit_on_bad_input():
        cases = expand_cases(resolved)
    text = overrides_comment(assignments) + scenario_to_toml(resolved)
    if explain:
        from .keys import explain_toml

        text = explain_toml(text)
    typer.echo(text, nl=False)
    stdout_console().print(cases_table(cases, title="cases"))
    print_lines(placement_lines(resolved))
    print_lines(formatting.plural(len(cases), "case"))


def placement_lines(scenario: Scenario) -> str:
    """Which users and which eavesdropper the cases use (those of the file: there are no defaults)."""
    users = ", ".join(_where(u) for u in scenario.users)
    lines = [f"users in force: {point_count(scenario.users)} at {users} m (ground x, y)"]
    counts = dict(scenario.sweep).get("users.count")
    if counts:
        lines.append(
            "users.count sweeps the first " + ", ".join(str(c) for c in counts) + " of them"
        )
    for n, region in enumerate(eavesdropper_regions(scenario)):
        radius = (
            f", within {formatting.exact(region.error_radius_m)} m"
            if region.error_radius_m > 0
            else ""
        )
        lines.append(f"eavesdropper {n + 1} at {_where(region)} m{radius}")
    return "\n".join(lines)


def _where(table) -> str:
    """A fixed position, or the region its points are dropped in (each case's seed draws them)."""
    where = placement_of(table)
    if where.region is None:
        return formatting.exact(where.position_m)
    if isinstance(where.region, Disc):
        shape = (
            f"disc at {formatting.exact(where.region.center_m)} "
            f"radius {formatting.exact(where.region.radius_m)}"
        )
    else:
        shape = f"rectangle x {formatting.exact(where.region.x_m)} y {formatting.exact(where.region.y_m)}"
    return f"{where.count} dropped in the {shape}"
