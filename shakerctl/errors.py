"""The one error type for bad user input (scenario files, data files, CLI options), and the
warning for input that is legal but unusual.

The CLI turns an :class:`InputError` into one line on stderr and exit status 2, without a
traceback, and prints each :class:`InputWarning` as one line on stderr (the run goes on).
"""

from __future__ import annotations

import warnings


def _where(path: str | None, line: int | None, key: str | None) -> str:
    parts = []
    if path is not None:
        parts.append(str(path))
    if line is not None:
        parts.append(f"line {line}")
    if key is not None:
        parts.append(f"key {key!r}")
    return ", ".join(parts)


class InputError(Exception):
    """Bad input; the message names the file, line, column or key at fault."""

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None,
                 key: str | None = None) -> None:
        prefix = _where(path, line, key)
        super().__init__(f"{prefix}: {message}" if prefix else message)
        self.message = message
        self.path = path
        self.line = line
        self.key = key


class InputWarning(UserWarning):
    """A value that is legal but unusual (outside its typical range); the run goes on."""


def warn_input(message: str, *, path: str | None = None, line: int | None = None,
               key: str | None = None) -> None:
    """Emit an :class:`InputWarning` whose text names the file, line or key like an error's."""
    prefix = _where(path, line, key)
    warnings.warn(f"{prefix}: {message}" if prefix else message, InputWarning, stacklevel=3)
