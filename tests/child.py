"""How the tests start a command as a real process that a user could interrupt."""

from __future__ import annotations

import signal


def default_sigint() -> None:
    """In the child before it runs (``preexec_fn``): Ctrl-C's default action, as at a
    terminal.  A test run started in the background by a non-interactive shell inherits SIGINT
    ignored, and so would every command it starts (Python then installs no KeyboardInterrupt
    handler, and an interrupt test would see the command run to its end)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
