"""``python -m uavsec_cli``: the same as the ``uavsec`` command."""

from uavsec_cli.cli import app

app(prog_name="uavsec")
