"""uavsec benchmark: time per MPC step, solver share, rebuild baseline, scaling, throughput, memory.

Run with ``make bench`` (or ``.venv/bin/python bench/run.py``); ``--quick`` runs a
smaller grid (and a campaign of 24 flights instead of 200). Prints each table and writes them to ``bench/results.md``;
``--sections bcd memory fixedcost`` runs only those and replaces them there,
``--before REV [REV ...]`` adds those git revisions' numbers to the fixed-cost
section, interleaved with this checkout's (the first also to the BCD section).

What is measured (docs/decisions.md, "Speed"): ``step_wall_s`` is the wall time of a whole MPC
step (warm start, tau rounds of P4/P5.2/P6.1 with parameter updates, exact-model
records, extraction), ``solver_s`` the sum of Clarabel's own solve times in that
step. Slot 0, where each shape is compiled, is excluded from the per-step
statistics and reported separately.

The sections live in bench/sections/ (and arrival.py, robust.py,
robust_heldout.py, fading_heldout.py beside this file); what they share in bench/common.py, the
fresh-process measurements in bench/fresh.py and the programs those children
run in bench/children/.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

from common import RESULTS, write_results

warnings.simplefilter("ignore")


def registry(args: argparse.Namespace) -> dict[str, Callable[[list[str]], None]]:
    """Every section by name, in the order of a whole run; imported when it runs."""

    def reference(out: list[str]) -> None:
        from sections.timing import reference

        reference(out)

    def scaling(out: list[str]) -> None:
        from sections.timing import scaling

        scaling(out, args.quick)

    def throughput(out: list[str]) -> None:
        from sections.throughput import throughput

        throughput(out)

    def campaign(out: list[str]) -> None:
        from sections.campaign import campaign

        campaign(out, args.quick)

    def methods(out: list[str]) -> None:
        from sections.methods import methods

        methods(out, args.quick)

    def unseen(out: list[str]) -> None:
        from sections.methods import unseen

        unseen(out, args.quick)

    def bcd(out: list[str]) -> None:
        from sections.memory import bcd_scaling

        bcd_scaling(out, args.before[0] if args.before else None, args.quick)

    def memory(out: list[str]) -> None:
        from sections.memory import memory_per_method

        memory_per_method(out)

    def fixedcost(out: list[str]) -> None:
        from sections.fixedcost import fixed_cost

        fixed_cost(out, args.before)  # revisions interleaved

    def landscape(out: list[str]) -> None:
        from sections.landscape import landscape

        landscape(out, args.quick)

    def arrival(out: list[str]) -> None:
        from arrival import arrival  # bench/arrival.py

        arrival(out, args.quick)

    def robust(out: list[str]) -> None:
        from robust import robust_eavesdroppers  # bench/robust.py

        robust_eavesdroppers(out, args.quick)

    def robust_heldout(out: list[str]) -> None:
        from robust_heldout import robust_heldout  # bench/robust_heldout.py

        robust_heldout(out, args.quick)

    def fading(out: list[str]) -> None:
        from sections.fading import fading

        fading(out, args.quick)

    def fading_heldout(out: list[str]) -> None:
        from fading_heldout import fading_heldout  # bench/fading_heldout.py

        fading_heldout(out, args.quick)

    return {
        "reference": reference,
        "scaling": scaling,
        "throughput": throughput,
        "campaign": campaign,
        "methods": methods,
        "unseen": unseen,
        "bcd": bcd,
        "memory": memory,
        "fixedcost": fixedcost,
        "landscape": landscape,
        "arrival": arrival,
        "robust": robust,
        "robust_heldout": robust_heldout,
        "fading": fading,
        "fading_heldout": fading_heldout,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smaller scaling grid")
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument(
        "--sections",
        nargs="+",
        metavar="NAME",
        help="run only these sections and replace (or add) them in --out",
    )
    parser.add_argument(
        "--before",
        metavar="REV",
        nargs="+",
        default=[],
        help="also measure the fixed cost on these git revisions' code (BCD: the first)",
    )
    args = parser.parse_args()
    known = registry(args)
    chosen = args.sections or list(known)
    unknown = [n for n in chosen if n not in known]
    if unknown:
        parser.error(f"unknown sections {unknown}; choose from {list(known)}")
    blocks = {}
    for name in chosen:
        print(f"[bench] {name} ...", file=sys.stderr)
        t0, out = time.perf_counter(), list[str]()
        known[name](out)
        blocks[name] = "\n".join(out)
        print(blocks[name], flush=True)
        print(f"[bench] {name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    head = None
    if not args.sections:  # a whole run: the file is written anew
        head = (
            f"# uavsec benchmark\n\nMachine: {platform.processor() or platform.machine()}, "
            f"Python {platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M')}. "
            "Per-step statistics exclude slot 0 (compilation).\n"
        )
    write_results(args.out, blocks, head)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
