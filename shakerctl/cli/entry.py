"""The ``shakerctl`` console script: Ctrl-C while the command line loads exits with 130 too.

The script's own module imports nothing but the standard library, so an interrupt that comes
while typer, rich and the command modules load is caught here, with no traceback.
"""

from __future__ import annotations

import os


def main() -> None:
    """Load the command line and run it (:func:`shakerctl.cli.app.main`)."""
    try:
        from shakerctl.cli.app import main as run
    except KeyboardInterrupt:
        os._exit(130)
    run()
