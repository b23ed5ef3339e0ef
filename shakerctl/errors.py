"""The one error type for bad user input (scenario files, data files, CLI options).

The CLI turns it into one line on stderr and exit status 2, without a traceback.
"""

from __future__ import annotations


class InputError(Exception):
    """Bad input; the message names the file, line, column or key at fault."""

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None,
                 key: str | None = None) -> None:
        where = []
        if path is not None:
            where.append(str(path))
        if line is not None:
            where.append(f"line {line}")
        if key is not None:
            where.append(f"key {key!r}")
        prefix = ", ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)
        self.path = path
        self.line = line
        self.key = key
