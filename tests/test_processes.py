"""The commands as real processes: an interrupt, two writers of one file, and reruns.

* An interrupt while ``diagnose`` runs its worker processes, SIGINT to the whole process group
  (Ctrl-C on a terminal) or to the command's process alone (``kill -INT``): exit status 130
  within seconds, no traceback, the file ``--save`` names unchanged, no temporary file beside
  it and no process of the run left.
* Two ``report --out same.html`` at once: both succeed and the file is one complete report.
* ``diagnose --json`` run twice, each in a fresh process: the same bytes.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from html.parser import HTMLParser
from pathlib import Path

import pytest

from tests.child import default_sigint
from tests.fresh import ThesisDiagnosis, user_env

ROOT = Path(__file__).resolve().parents[1]
SHAKERCTL = (sys.executable, "-c", "from shakerctl.cli.app import main; main()")
#: as a user runs the commands: the default worker processes (their interrupt is tested)
ENV = {**user_env(), "PYTHONPATH": str(ROOT)}


def _run_by(leader: int) -> list[int]:
    """The live processes started under ``leader`` (those whose SID, field 6 of /proc/PID/stat,
    is ``leader``); an ended process not yet reaped, state Z, runs nothing and is not counted."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:  # ended meanwhile
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[3]) == leader and fields[0] != "Z":
            out.append(int(d.name))
    return out


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
@pytest.mark.parametrize("to", ["group", "process"])
def test_interrupt_during_the_workers_leaves_nothing_behind(tmp_path: Path, to: str) -> None:
    saved = tmp_path / "fitted.toml"
    saved.write_text("old = 1\n")
    p = subprocess.Popen([*SHAKERCTL, "diagnose", "--save", str(saved)], cwd=ROOT, env=ENV,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         start_new_session=True, preexec_fn=default_sigint)
    t0 = time.monotonic()
    while len(_run_by(p.pid)) < 2 and time.monotonic() - t0 < 120 and p.poll() is None:
        time.sleep(0.2)
    workers = [q for q in _run_by(p.pid) if q != p.pid]
    assert workers, "no worker process started"
    time.sleep(2.0)
    if to == "group":
        os.killpg(p.pid, signal.SIGINT)
    else:
        p.send_signal(signal.SIGINT)
    t1 = time.monotonic()
    _, err = p.communicate(timeout=120)
    assert time.monotonic() - t1 < 6.0  # the workers are ended, their jobs not awaited
    assert p.returncode == 130, err.decode()[-2000:]
    assert "Traceback" not in err.decode()
    deadline = time.monotonic() + 10
    while _run_by(p.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _run_by(p.pid) == [], "processes of the run left"
    assert saved.read_text() == "old = 1\n"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["fitted.toml"]


class _Sections(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.ids: list[str] = []
        self.closed_html = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "section":
            self.ids.append(dict(attrs).get("id") or "")

    def handle_endtag(self, tag: str) -> None:
        self.closed_html |= tag == "html"


@pytest.mark.slow
def test_two_reports_into_one_file(tmp_path: Path) -> None:
    out = tmp_path / "same.html"
    args = [*SHAKERCTL, "report", "--section", "models", "--section", "sweeps", "--quiet",
            "--out", str(out)]
    procs = [subprocess.Popen(args, cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE) for _ in range(2)]
    errs = [q.communicate(timeout=600)[1].decode() for q in procs]
    assert [q.returncode for q in procs] == [0, 0], errs
    page = _Sections()
    page.feed(out.read_text(encoding="utf-8"))
    assert page.closed_html and {"models", "sweeps"} <= set(page.ids), page.ids
    assert sorted(q.name for q in tmp_path.iterdir()) == ["same.html"]


@pytest.mark.slow
def test_diagnose_json_reruns_are_byte_identical(thesis_diagnosis: ThesisDiagnosis) -> None:
    """A rerun of ``diagnose --json`` prints the bytes of the first run (``diagnose
    --save FILE --json``, ``tests/conftest.py``: saving the fit changes nothing printed)."""
    run = subprocess.run([*SHAKERCTL, "diagnose", "--json"], cwd=ROOT, env=ENV,
                         capture_output=True, timeout=900, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    first = thesis_diagnosis.stdout.encode("utf-8")
    assert run.stdout == first and first.startswith(b"{")
