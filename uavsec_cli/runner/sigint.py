"""Ctrl-C that no solver can swallow.

SCS (cvxpy's fallback solver here) installs its own C-level SIGINT handler
while it solves: a Ctrl-C that lands during an SCS solve is turned into a
solver failure, and Python never sees it. Inside :func:`sigint_to_main`
SIGINT is blocked in this thread, and so in every thread started later
(numpy's BLAS pool, solver threads, the progress bar); a watcher thread
takes it with ``sigtimedwait`` and raises ``KeyboardInterrupt`` in the main
thread, which then stops at the next Python line, after the solve returns.

Enter it before numpy is imported, or BLAS threads created earlier may still
receive the signal. This module imports nothing heavy for that reason.
"""

from __future__ import annotations

import _thread
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

POLL_S = 0.1  # how often the watcher checks whether it should stop [s]


def _supported() -> bool:
    """True where the mechanism works: POSIX signal masks, called from the main thread."""
    return (
        hasattr(signal, "pthread_sigmask")
        and hasattr(signal, "sigtimedwait")
        and threading.current_thread() is threading.main_thread()
    )


def _took_sigint(timeout: float) -> bool:
    """Wait up to ``timeout`` seconds for a pending SIGINT; True if one was taken.

    The signal number is checked: when the wait is interrupted (the process
    was stopped, Ctrl-Z, and continued) for longer than its timeout, CPython's
    ``sigtimedwait`` returns an uninitialised siginfo instead of None.
    """
    info = signal.sigtimedwait({signal.SIGINT}, timeout)
    return info is not None and info.si_signo == signal.SIGINT


def _watch(stop: threading.Event) -> None:
    """Turn each pending SIGINT into a KeyboardInterrupt in the main thread."""
    while not stop.is_set():
        if _took_sigint(POLL_S):
            _thread.interrupt_main()


@contextmanager
def sigint_to_main() -> Iterator[None]:
    """Deliver Ctrl-C to the main thread as ``KeyboardInterrupt``, whatever C code runs.

    A no-op where signal masks are unavailable or off the main thread. On exit
    the previous mask is restored; a SIGINT still pending then is dropped, as
    the guarded block has already finished.
    """
    if not _supported():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    stop = threading.Event()
    watcher = threading.Thread(target=_watch, args=(stop,), name="uavsec-sigint", daemon=True)
    watcher.start()
    try:
        yield
    finally:
        stop.set()
        try:
            watcher.join()
        finally:
            while _took_sigint(0):
                pass
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)
