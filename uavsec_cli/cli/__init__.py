"""The ``uavsec`` command line: validate, keys, run, show, plot (one module per command).

:mod:`.app` holds the Typer app and registers the commands; :mod:`.common`
the exit codes, the console, the bad-input exits and the error logs that
every command shares. The console entry point is ``uavsec_cli.__main__:main``, which
imports this package only when called (a sweep's workers import the entry script).
"""

from .app import app

__all__ = ["app"]
