"""The executors of the nonlinear tables (:mod:`shakerctl.solvers.executor`).

A diagnosis on a ``dask.distributed`` cluster gives the local diagnosis bit for bit: every
point is solved on its own (its readings depend only on its inputs, not on its chunk or its
process), the tables are split the same way for the same number of workers, and the workers
run the same compiled code on the same CPU.  Across hosts with other vector instructions the
tolerances of ``docs/reproducibility.md`` apply instead.

A bad ``--cluster`` address is one line on stderr and exit status 2, within the connection
timeout (:data:`~shakerctl.solvers.executor.CONNECT_TIMEOUT_S`).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from shakerctl.analyses.diagnose import diagnose
from shakerctl.analyses.diagnose.fit import clear_table_cache
from shakerctl.analyses.measured import parse_measured
from shakerctl.cli.app import app
from shakerctl.errors import InputError
from shakerctl.io import dumps
from shakerctl.solvers.executor import (
    CONNECT_TIMEOUT_S,
    DaskCluster,
    Executor,
    LocalProcesses,
    current,
    using,
)
from tests import diagnose_generator as gen

ROOT = Path(__file__).resolve().parents[1]


def _square(x: int) -> int:
    return x * x


def _pid(_: int) -> int:
    return os.getpid()


class Counting:
    """An executor that counts the jobs it hands to another."""

    def __init__(self, inner: Executor) -> None:
        self.inner = inner
        self.jobs = 0

    @property
    def workers(self) -> int:
        return self.inner.workers

    def map(self, fn: Callable[[Any], Any], jobs: Sequence[Any]) -> list[Any]:
        self.jobs += len(jobs)
        return self.inner.map(fn, jobs)


def _free_port() -> int:
    """A local TCP port nothing listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


# --- the local executor -----------------------------------------------------------------------

def test_local_processes_keep_the_order_of_the_jobs() -> None:
    assert LocalProcesses(2).map(_square, list(range(7))) == [i * i for i in range(7)]
    assert LocalProcesses(1).map(_pid, [0, 1]) == [os.getpid()] * 2  # one worker: this process
    assert LocalProcesses(2).map(_square, []) == []


def test_using_sets_the_current_executor(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SHAKERCTL_WORKERS", "3")
    assert isinstance(current(), LocalProcesses) and current().workers == 3
    ex = Counting(LocalProcesses(1))
    with using(ex):
        assert current() is ex
        with using(None):
            assert isinstance(current(), LocalProcesses)
        assert current() is ex
    assert isinstance(current(), LocalProcesses)


# --- bad addresses ----------------------------------------------------------------------------

@pytest.mark.parametrize("address", ["nonsense", "http://host:8786", "tcp://127.0.0.1:99999",
                                     "tcp://:8786", ""])
def test_malformed_address_is_refused_at_once(address: str) -> None:
    pytest.importorskip("distributed")
    t = time.perf_counter()
    with pytest.raises(InputError, match="not a scheduler address"):
        DaskCluster(address)
    assert time.perf_counter() - t < 1.0


def test_unanswered_address_fails_within_the_timeout() -> None:
    pytest.importorskip("distributed")
    t = time.perf_counter()
    with pytest.raises(InputError, match="cannot connect to a dask scheduler"):
        DaskCluster(f"tcp://127.0.0.1:{_free_port()}", timeout=1.0)
    assert time.perf_counter() - t < 3.0


@pytest.mark.slow
def test_cli_bad_cluster_exits_2_with_one_line(tmp_path: Path) -> None:
    """In a fresh process, as a user runs it: exit 2, one line naming the option, no
    traceback, within the connection timeout (plus the start of the command)."""
    pytest.importorskip("distributed")
    data = gen.from_truth("constant", "clearance", 0).write(tmp_path)
    address = f"tcp://127.0.0.1:{_free_port()}"
    code = "import sys; from shakerctl.cli.app import main; sys.argv[0] = 'shakerctl'; main()"
    t = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", code, "diagnose", str(data), "--cluster", address],
                         capture_output=True, text=True, cwd=ROOT, timeout=120, check=False,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    elapsed = time.perf_counter() - t
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("shakerctl: error: --cluster: "), res.stderr
    assert address in lines[0] and "Traceback" not in res.stderr
    assert res.stdout == ""
    assert elapsed < CONNECT_TIMEOUT_S + 25.0  # the command's own start is a few seconds


def test_cli_malformed_cluster_in_process(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    data = gen.from_truth("constant", "clearance", 0).write(tmp_path)
    res = CliRunner().invoke(app, ["diagnose", str(data), "--cluster", "host-without-port"])
    assert res.exit_code == 2
    assert "--cluster: 'host-without-port' is not a scheduler address" in res.output
    assert "Traceback" not in res.output


# --- a diagnosis on a cluster -----------------------------------------------------------------

@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as lc:
        yield lc


@pytest.mark.slow
def test_address_of_a_worker_is_no_scheduler(cluster: Any) -> None:
    worker = next(iter(cluster.scheduler_info["workers"]))
    with pytest.raises(InputError, match="not as a dask scheduler"):
        DaskCluster(worker)


@pytest.mark.slow
def test_cluster_diagnosis_is_the_local_one_bit_for_bit(cluster: Any) -> None:
    """One machine's hidden clearance, the clearance candidate only: the same named cause,
    the same scores, parameters and per-point model readings, to the last bit."""
    ds = gen.from_truth("constant", "clearance", 0)
    md = parse_measured(ds.csv_text, "gen")

    def run(ex: Executor) -> Any:
        clear_table_cache()  # every table built again, on this executor
        return diagnose(md, ds.scenario, effects=["clearance"], executor=ex)

    local = Counting(LocalProcesses(2))  # two forked workers, as a user's default
    ref = run(local)
    with DaskCluster(cluster.scheduler_address) as dc:
        assert dc.workers == 2
        remote = Counting(dc)
        got = run(remote)
    assert local.jobs > 0 and remote.jobs > 0  # the tables went through both executors
    assert dumps(got.summary()) == dumps(ref.summary())
    a, b = ref.machines["constant"], got.machines["constant"]
    assert a.best_effect == b.best_effect == "clearance"
    for c, d in zip((a.baseline, *a.candidates), (b.baseline, *b.candidates), strict=True):
        assert (c.effect, c.score, c.params) == (d.effect, d.score, d.params)
        np.testing.assert_array_equal(c.stroke_model, d.stroke_model)
        np.testing.assert_array_equal(c.accel_model, d.accel_model)


def test_scheduler_without_workers_is_refused_within_the_timeout() -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, dashboard_address=":0") as lc:
        t = time.perf_counter()
        with pytest.raises(InputError, match="has no worker"):
            DaskCluster(lc.scheduler_address, timeout=1.0)
        assert time.perf_counter() - t < 5.0
