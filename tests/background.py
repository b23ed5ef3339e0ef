"""A command of the test run in a process of its own: ``python -m tests.background FOLDER
KERNELS_MARKERS ARG...``.

Started by ``tests/conftest.py`` (:data:`tests.conftest.BACKGROUND`) as soon as a test process
has collected a test that reads it, beside the test processes: waits for the numba kernels
(the marker files, ``os.pathsep``-separated, if given; at most 10 minutes), then runs
``ARG...`` (``{folder}`` in an argument replaced by ``FOLDER``) and writes its stdout, stderr
and exit status into ``FOLDER``, the status file last (the sign that the others are
complete).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.fresh import ROOT, kernels_ready


def main(folder: str, kernels: str, argv: list[str]) -> None:
    out = Path(folder)
    kernels_ready(kernels, 600.0)
    try:
        proc = subprocess.run([a.replace("{folder}", folder) for a in argv], cwd=ROOT,
                              capture_output=True, text=True, timeout=1800, check=False)
        stdout, stderr, code = proc.stdout, proc.stderr, proc.returncode
    except Exception as exc:  # noqa: BLE001 - reported to the tests that read the run
        stdout, stderr, code = "", repr(exc), -1
    (out / "stdout.txt").write_text(stdout, encoding="utf-8")
    (out / "stderr.txt").write_text(stderr, encoding="utf-8")
    (out / "status.txt").write_text(f"{code}\n", encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3:])
