"""``python -m uavsec_cli`` and the ``uavsec`` command's entry point (:func:`main`).

The command's script imports only this module. Every worker process of a
sweep imports the parent's script again as its main module (multiprocessing
does, to find what the parent defined there), so this module imports the
CLI (typer, rich: a fifth of a second) inside :func:`main`, never on import.
"""


def main() -> None:
    """Run the ``uavsec`` command line."""
    from uavsec_cli.cli import app

    app(prog_name="uavsec")


if __name__ == "__main__":
    main()
