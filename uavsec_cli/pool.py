"""How worker processes are started: a fork server that has imported the controller.

Spawned workers each import numpy, scipy and cvxpy (about a second) before
their first case. A fork server imports them once, in a single-threaded
process of its own, and forks each worker from it, so workers start at once
without forking a threaded parent. ``uavsec run`` starts the server first
thing, so its imports overlap with the parent's own. Where fork servers are
unavailable, workers are spawned. This module imports nothing heavy.
"""

from __future__ import annotations

import multiprocessing

PRELOAD = ["uavsec_cli.control.case_runner"]
START_METHOD = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"


def context():
    """The multiprocessing context for worker pools."""
    if START_METHOD == "forkserver":
        multiprocessing.set_forkserver_preload(PRELOAD)
    return multiprocessing.get_context(START_METHOD)


def prestart() -> None:
    """Start the fork server now, so it imports the controller while this process works."""
    if START_METHOD == "forkserver":
        from multiprocessing import forkserver

        multiprocessing.set_forkserver_preload(PRELOAD)
        forkserver.ensure_running()
