"""The ``uavsec landscape`` command: the secrecy landscape of a scenario (control/landscape.py).

Writes ``OUT/<scenario name>/landscape/``:

- ``maps.parquet``: the best secrecy the beams and AN reach at each point of
  an x-y grid (``--grid`` points a side, over the users, the eavesdropper,
  start and goal with a margin) at each altitude of ``--altitudes``;
- ``path.parquet``: the same against altitude (``--levels`` altitudes from
  z_min to z_max) at each point of a path: the straight line q_A -> q_B
  (``path = "straight"``) and, with ``--path flown``, every flight stored in
  OUT/<scenario name>/ (``path`` = its case id);
- ``landscape.png``: the maps and the best altitude along each path.

OUT defaults to ``results``, so the landscape sits beside a run's tables and
``uavsec plot`` draws it as a panel of the report (and of Fig. 3).
"""

from __future__ import annotations

import time
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from .common import check_out_folder, exit_on_bad_input, fail_bad_input, print_lines, set_option
from .run import SolverMethod

LANDSCAPE_DIR = "landscape"  # inside OUT/<scenario name>/
GRID_MARGIN = 0.15  # share of the grid's span added on each side
DEFAULT_METHOD = SolverMethod("vector")  # the vector form: 4-5x faster per solve


class PathKind(StrEnum):
    """``--path``: the straight line only, or also the stored flights."""

    straight = "straight"
    flown = "flown"


def _floats(text: str, option: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        fail_bad_input(f"{option} {text!r}: expected comma-separated numbers, e.g. 500,700,900")


def landscape(
    scenario: Annotated[
        Path,
        typer.Argument(metavar="SCENARIO.toml", help="The scenario file.", show_default=False),
    ],
    out: Annotated[
        Path,
        typer.Option("--out", help="Parent folder; the landscape goes to OUT/<name>/landscape/."),
    ] = Path("results"),
    altitudes: Annotated[
        str | None,
        typer.Option(
            "--altitudes",
            metavar="Z1,Z2,...",
            show_default=False,
            help="Altitudes of the maps [m] (default: z_min, the middle of the band, z_max).",
        ),
    ] = None,
    grid: Annotated[
        int, typer.Option("--grid", min=2, help="Grid points along x and along y of each map.")
    ] = 30,
    levels: Annotated[
        int,
        typer.Option("--levels", min=2, help="Altitudes from z_min to z_max along the paths."),
    ] = 9,
    path: Annotated[
        PathKind,
        typer.Option(
            "--path", help="straight: q_A -> q_B; flown: also every flight stored in OUT/<name>/."
        ),
    ] = PathKind.straight,
    workers: Annotated[int, typer.Option("--workers", min=1, help="Worker processes.")] = 2,
    method: Annotated[
        SolverMethod,
        typer.Option("--method", help="P5.2/P6.1 as SDPs or in vector form (faster)."),
    ] = DEFAULT_METHOD,
    sets: Annotated[
        list[str] | None,
        set_option("Override one scenario key, as `uavsec run --set` does (repeatable)."),
    ] = None,
) -> None:
    """The best secrecy beams and AN reach at each UAV position: maps and the best altitude along a path."""
    from .overrides import load_with_overrides

    check_out_folder(out)
    resolved = load_with_overrides(scenario, tuple(sets or ()))
    lim = resolved.limits
    zs = (
        _floats(altitudes, "--altitudes")
        if altitudes is not None
        else [lim.z_min_m, 0.5 * (lim.z_min_m + lim.z_max_m), lim.z_max_m]
    )
    for z in zs:
        if not lim.z_min_m <= z <= lim.z_max_m:
            fail_bad_input(
                f"--altitudes: {z:g} m lies outside [limits] z_min_m..z_max_m = "
                f"{lim.z_min_m:g}..{lim.z_max_m:g} m"
            )
    from ..scenario.regions import is_dropped
    from ..scenario.schema import eavesdropper_regions

    for role, tables in (
        ("users", resolved.users),
        ("eavesdroppers", eavesdropper_regions(resolved)),
    ):
        if is_dropped(tables):
            fail_bad_input(
                f"{scenario}: [[{role}]]: a landscape needs fixed positions (position_m); "
                "points dropped in a region differ from seed to seed"
            )
    root = out / resolved.name
    flights = _stored_flights(root) if path is PathKind.flown else {}
    if path is PathKind.flown and not flights:
        fail_bad_input(f"--path flown: no stored flights in {root} (run `uavsec run` first)")
    with exit_on_bad_input():
        written = write_landscape(
            resolved, root, zs, grid, levels, flights, workers, str(method), echo=print_lines
        )
    print_lines(f"landscape in {written}")


def _stored_flights(root: Path) -> dict:
    """{case_id: (S, 2) x-y of its slots} for every flight stored in ``root``."""
    from .. import store

    if not store.is_results_dir(root):
        return {}
    slots = store.read_table(root, "slots")
    return {
        str(cid): rows.sort_values("slot")[["x_m", "y_m"]].to_numpy()
        for cid, rows in slots.groupby("case_id")
    }


def grid_axes(scenario, n: int):
    """x and y of the map grid: n points each over users, eavesdroppers, start and goal, with a margin."""
    import numpy as np

    from ..scenario.schema import eavesdropper_regions

    pts = [u.position_m for u in scenario.users if u.position_m is not None]
    pts += [r.position_m[:2] for r in eavesdropper_regions(scenario) if r.position_m is not None]
    pts += [scenario.uav.start_m[:2], scenario.uav.goal_m[:2]]
    xy = np.asarray(pts, float)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = GRID_MARGIN * np.maximum(hi - lo, 200.0)
    return np.linspace(lo[0] - pad[0], hi[0] + pad[0], n), np.linspace(
        lo[1] - pad[1], hi[1] + pad[1], n
    )


def write_landscape(
    scenario,
    root: Path,
    altitudes,
    grid: int,
    levels: int,
    flights: dict,
    workers: int,
    method: str,
    echo=None,
) -> Path:
    """Compute the maps and the path profiles, write them under ``root/landscape/``; its folder."""
    import dataclasses

    import numpy as np
    import pyarrow as pa

    from .. import store
    from ..control import landscape as ls
    from ..plots.landscape import draw_landscape_file

    options = dataclasses.replace(ls.Options(), method=method)
    x, y = grid_axes(scenario, grid)
    t0 = time.perf_counter()
    try:
        maps = ls.altitude_map(scenario, x, y, altitudes, options, workers)
    except ValueError as err:
        fail_bad_input(str(err))
    t_maps = time.perf_counter() - t0
    Z, Y, X = np.meshgrid(maps.altitudes, maps.y, maps.x, indexing="ij")
    violation = maps.violation.ravel()
    map_table = pa.table(
        {
            "z_m": Z.ravel(),
            "x_m": X.ravel(),
            "y_m": Y.ravel(),
            "secrecy_bps_hz": maps.secrecy.ravel(),
            "violation_bps_hz": violation,
        }
    )
    lim = scenario.limits
    zs = [float(z) for z in np.linspace(lim.z_min_m, lim.z_max_m, levels)]
    paths = {"straight": ls.straight_path(scenario, max(grid, 2) - 1)}
    paths.update(flights)
    rows: dict[str, list] = {k: [] for k in ("path", "point", "x_m", "y_m", "z_m")}
    rows.update(secrecy_bps_hz=[], violation_bps_hz=[])
    for name, xy in paths.items():
        prof = ls.path_profile(scenario, xy, zs, options, workers)
        for i, (px, py) in enumerate(prof.xy):
            for j, z in enumerate(prof.altitudes):
                rows["path"].append(name)
                rows["point"].append(i)
                rows["x_m"].append(float(px))
                rows["y_m"].append(float(py))
                rows["z_m"].append(float(z))
                rows["secrecy_bps_hz"].append(float(prof.secrecy[i, j]))
                rows["violation_bps_hz"].append(float(prof.violation[i, j]))
    folder = root / LANDSCAPE_DIR
    folder.mkdir(parents=True, exist_ok=True)
    store.atomic_write_parquet(folder / "maps.parquet", map_table)
    store.atomic_write_parquet(folder / "path.parquet", pa.table(rows))
    draw_landscape_file(root, folder / "landscape.png")
    if echo is not None:
        n = len(x) * len(y) * len(altitudes)
        echo(
            f"{n} map points (K = {len(scenario.users)}, N = {scenario.uav.antennas}) in "
            f"{t_maps:.1f} s on {workers} worker(s); {len(paths)} path(s) at {levels} altitudes"
        )
    return folder
