"""The progress display of the long-running commands, on stderr.

Standard output carries only the command's result (a table, or one JSON document with
``--json``), so a progress display never mixes into what a script reads.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Protocol

from rich.console import Console
from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

_console = Console(stderr=True, highlight=False, emoji=False)


class Steps(Protocol):
    """What a command calls to say which step it is on."""

    def __call__(self, label: str) -> None: ...


@contextmanager
def steps(first: str, *, enabled: bool = True) -> Iterator[Steps]:
    """A spinner with the current step and the elapsed time, on stderr.

    Parameters
    ----------
    first
        The label of the first step, shown at once.
    enabled
        False: show nothing (the returned callable does nothing).  Nothing is shown either
        when stderr is not a terminal.

    Yields
    ------
    Steps
        ``step(label)`` replaces the shown step.  The display is removed when the block
        ends, so that the command's own output follows on a clean terminal.
    """
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                  console=_console, transient=True,
                  disable=not (enabled and _console.is_terminal)) as bar:
        task = bar.add_task(first, total=None)

        def step(label: str) -> None:
            bar.update(task, description=label)

        yield step
