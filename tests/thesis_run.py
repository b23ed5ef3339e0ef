"""The thesis's diagnosis for a test run: ``python -m tests.thesis_run FOLDER KERNELS_MARKER``.

Started by ``tests/conftest.py`` at the start of a run, beside the test processes: waits for
the numba kernels (the marker file; at most 10 minutes), then runs ``shakerctl diagnose --save
FOLDER/sub/fitted.toml --json`` in a fresh process and writes its stdout, stderr and exit
status into ``FOLDER``, the status file last (the sign that the others are complete).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from tests.fresh import run_cli


def main(folder: str, kernels: str) -> None:
    out = Path(folder)
    deadline = time.monotonic() + 600.0
    while kernels and not Path(kernels).exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    try:
        proc = run_cli(["diagnose", "--save", str(out / "sub" / "fitted.toml"), "--json"])
        stdout, stderr, code = proc.stdout, proc.stderr, proc.returncode
    except Exception as exc:  # noqa: BLE001 - reported to the tests that read the run
        stdout, stderr, code = "", repr(exc), -1
    (out / "stdout.json").write_text(stdout, encoding="utf-8")
    (out / "stderr.txt").write_text(stderr, encoding="utf-8")
    (out / "status.txt").write_text(f"{code}\n", encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else "")
