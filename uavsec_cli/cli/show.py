"""The ``uavsec show`` command: print the stored cases table of a results folder."""

from __future__ import annotations

from collections.abc import Mapping
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer

from .common import fail_bad_input, print_lines, print_table
from .tables import status_counts, stored_cases_table


class ShowFormat(StrEnum):
    """``--format``: readable, or the cases table for other programs."""

    table = "table"
    csv = "csv"
    json = "json"


def _in_run_order(frame: Any, manifest: Mapping[str, Any]) -> Any:
    """The cases rows in the scenario's order (the manifest's), not by hash."""
    order = {case_id: i for i, case_id in enumerate(manifest.get("cases", {}))}
    rank = frame["case_id"].map(lambda cid: order.get(cid, len(order)))
    return (
        frame.assign(_rank=rank)
        .sort_values(["_rank", "case_id"], kind="stable")
        .drop(columns="_rank")
        .reset_index(drop=True)
    )


def show(
    results_dir: Annotated[
        Path,
        typer.Argument(
            metavar="RESULTS_DIR", show_default=False, help="A results folder, OUT/<scenario name>."
        ),
    ],
    fmt: Annotated[
        ShowFormat,
        typer.Option(
            "--format",
            help="table: readable; csv or json: the cases table for "
            "other programs (columns as in docs/results.md).",
        ),
    ] = ShowFormat.table,
) -> None:
    """Print the stored cases table of a results folder."""
    from .. import store

    if not results_dir.exists():
        fail_bad_input(f"{results_dir}: no such folder")
    if not store.is_results_dir(results_dir):
        fail_bad_input(f"{results_dir}: not a uavsec results folder (no cases/ or manifest.json)")
    manifest = store.read_manifest(results_dir) or {}
    frame = _in_run_order(store.read_table(results_dir, "cases"), manifest)
    line = status_counts(frame.to_dict("records"))
    expected = manifest.get("n_cases")
    if expected is not None and expected != len(frame):
        line += f" (of {expected} in the scenario; run it again to complete)"
    if fmt == ShowFormat.csv:
        typer.echo(frame.to_csv(index=False), nl=False)
    elif fmt == ShowFormat.json:
        typer.echo(frame.to_json(orient="records", indent=2, double_precision=15))
    else:
        print_table(stored_cases_table(frame, title=str(results_dir)))
        print_lines(line)
        return
    typer.echo(line, err=True)  # csv and json keep stdout for the data
