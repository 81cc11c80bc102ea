"""Digests of the stored tables of every CI scenario, to pin them against unintended change.

``python tests/table_digests.py`` runs every scenario of scenarios/ci/ with
the sdp and the vector method (``uavsec run``, 2 workers) and writes
tests/data/ci_table_digests.json: per results folder and table, a SHA-256 of
every stored value except the timing columns (floats exactly, as hex). The
test in tests/test_figures_claims.py recomputes them from its own runs of the
same scenarios.

The file was first written by the code before the layer refactor (commit
2ce56c3), and the refactored code reproduced every digest; the digests of
ci-fig8 were then made again after the robust design's track points, which
change its robust flights by design. Regenerate the file only with a change
meant to alter stored results, and say so in the commit.
"""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from uavsec_cli import store

HERE = Path(__file__).resolve().parent
OUT = HERE / "data" / "ci_table_digests.json"
SCENARIOS = HERE.parent / "scenarios" / "ci"
FIGURES = ("fig2", "fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9")
TABLES = ("cases", "slots", "users", "iterations")
# Measured times and memory differ from run to run; everything else must match exactly.
TIMING = {
    "cases": ["wall_s", "solver_s", "peak_rss_mb"],
    "slots": ["step_wall_s", "solver_s"],
    "users": [],
    "iterations": ["solver_s"],
}


def _canonical(value):
    """A JSON-able form of one stored value that tells every float bit pattern apart."""
    if isinstance(value, np.ndarray | list | tuple):
        return [_canonical(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return "nan" if math.isnan(value) else value.hex()
    return value


def table_digest(root: Path, table: str) -> str:
    """SHA-256 of one stored table of a results folder, timing columns aside."""
    frame = store.read_table(root, table).drop(columns=TIMING[table])
    columns = {name: [_canonical(v) for v in frame[name]] for name in sorted(frame.columns)}
    text = json.dumps(columns, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def folder_digests(out: Path, label: str) -> dict[str, str]:
    """{"<label>/<folder>/<table>": digest} of every results folder under ``out``."""
    return {
        f"{label}/{root.name}/{table}": table_digest(root, table)
        for root in sorted(p for p in out.iterdir() if p.is_dir())
        for table in TABLES
    }


def main() -> None:
    digests: dict[str, str] = {}
    for label, options in (("sdp", []), ("vector", ["--method", "vector"])):
        with tempfile.TemporaryDirectory() as tmp:
            for fig in FIGURES:
                subprocess.run(
                    [sys.executable, "-m", "uavsec_cli", "run", str(SCENARIOS / f"{fig}.toml")]
                    + ["--out", tmp, "--workers", "2", *options],
                    check=True,
                    capture_output=True,
                )
            digests.update(folder_digests(Path(tmp), label))
    OUT.write_text(json.dumps(digests, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(digests)} digests to {OUT}")


if __name__ == "__main__":
    main()
