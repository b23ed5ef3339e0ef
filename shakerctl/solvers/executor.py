"""Where the nonlinear table evaluations run: local worker processes or a dask cluster.

A diagnosis evaluates each nonlinear candidate on tables of a few hundred to a few thousand
points (:func:`shakerctl.analyses.diagnose.nonlinear.evaluate_parallel`).  The table is split
into jobs, and an :class:`Executor` runs a function over the jobs and returns the results in
the order of the jobs.  A point's readings depend only on its inputs, not on the job it is in
or on the process that solves it, so every executor gives the same diagnosis.

* :class:`LocalProcesses` (the default): a pool of forked processes on this machine,
  ``SHAKERCTL_WORKERS`` of them (at most 2 by default); the compiled kernels are loaded before
  forking, so the workers inherit them.  A worker takes no Ctrl-C of its own: on an interrupt
  (or an error) the process that made the pool ends its workers at once, and on Linux a
  worker whose parent ends is ended too, so no worker outlives the command.
* :class:`DaskCluster`: the workers of a running ``dask.distributed`` scheduler
  (``shakerctl diagnose --cluster tcp://HOST:8786``).  The jobs are pickled to the workers,
  which need the same ``shakerctl`` installed; each worker loads the compiled kernels from
  numba's cache (or compiles them) once, when the client connects.

:func:`using` sets the executor of the evaluations made inside a ``with`` block;
:func:`with_executor` makes a function's ``executor`` keyword argument that executor.
"""

from __future__ import annotations

import contextvars
import functools
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, Protocol, TypeVar

from shakerctl.errors import InputError

T = TypeVar("T")
R = TypeVar("R")
F = TypeVar("F", bound=Callable[..., Any])

#: seconds allowed for connecting to a scheduler and finding a worker on it
CONNECT_TIMEOUT_S = 5.0


class Executor(Protocol):
    """Runs a function over jobs, in parallel where it can."""

    @property
    def workers(self) -> int:
        """How many jobs run at once (the table is split into about twice as many)."""
        ...

    def map(self, fn: Callable[[T], R], jobs: Sequence[T]) -> list[R]:
        """``[fn(job) for job in jobs]``, in the order of ``jobs``.

        ``fn`` must be a module-level function and the jobs picklable.
        """
        ...


def local_workers() -> int:
    """Processes for table building: ``SHAKERCTL_WORKERS`` or the CPUs (at most 2 by default)."""
    env = os.environ.get("SHAKERCTL_WORKERS")
    if env:
        return max(1, int(env))
    return max(1, min(2, os.cpu_count() or 1))


def _worker_start() -> None:
    """A local worker's start: Ctrl-C is its parent's to handle (the parent ends the workers),
    and on Linux the worker is sent SIGTERM when its parent ends (``PR_SET_PDEATHSIG``)."""
    import multiprocessing as mp

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            return
        parent = mp.parent_process()
        if parent is not None and os.getppid() != parent.pid:  # the parent ended already
            os._exit(1)


def _warm() -> None:
    """Compile (or load from numba's cache) the kernels of the nonlinear steady state."""
    from shakerctl.solvers import march_jit

    march_jit.warm()


class LocalProcesses:
    """Forked worker processes on this machine, a fresh pool for each :meth:`map`.

    Parameters
    ----------
    workers
        number of processes; default :func:`local_workers` (``SHAKERCTL_WORKERS``).  With one
        worker, or where the platform cannot fork, the jobs run in this process.
    """

    def __init__(self, workers: int | None = None) -> None:
        self._workers = local_workers() if workers is None else max(1, int(workers))

    @property
    def workers(self) -> int:
        """Number of worker processes."""
        return self._workers

    def map(self, fn: Callable[[T], R], jobs: Sequence[T]) -> list[R]:
        """``[fn(job) for job in jobs]`` over a fork pool (kernels warmed before forking)."""
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        if self._workers <= 1 or len(jobs) <= 1:
            return [fn(j) for j in jobs]
        try:
            ctx = mp.get_context("fork")
        except ValueError:  # no fork on this platform
            return [fn(j) for j in jobs]
        _warm()  # the workers inherit the compiled kernels (no reload in each)
        pool = ProcessPoolExecutor(max_workers=min(self._workers, len(jobs)), mp_context=ctx,
                                   initializer=_worker_start)
        try:
            results = list(pool.map(fn, jobs))
        except BaseException:  # an interrupt, or a job's error: the other jobs are not awaited
            procs = getattr(pool, "_processes", None) or {}
            for proc in list(procs.values()):
                proc.terminate()
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
        return results


class DaskCluster:
    """The workers of a running ``dask.distributed`` scheduler.

    Connecting waits at most ``timeout`` seconds for the scheduler and for one worker on it,
    then loads the compiled kernels on every worker (from numba's cache, or compiled there).
    Use as a context manager, or call :meth:`close`.

    Parameters
    ----------
    address
        the scheduler's address, e.g. ``tcp://host:8786``.
    timeout
        seconds allowed for connecting (:data:`CONNECT_TIMEOUT_S`).

    Raises
    ------
    InputError
        ``dask.distributed`` is not installed, the address is malformed, nothing answers there
        within ``timeout``, the scheduler has no worker, or its workers cannot run
        ``shakerctl``.
    """

    def __init__(self, address: str, *, timeout: float = CONNECT_TIMEOUT_S) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise InputError("a cluster needs dask.distributed: pip install "
                             "'shakerctl[cluster]'") from None
        self.address = _checked(address)
        _probe(self.address, timeout)
        try:
            self._client = Client(self.address, timeout=timeout, set_as_default=False)
        except Exception as exc:
            raise InputError(f"cannot connect to the dask scheduler at {address!r} within "
                             f"{timeout:g} s ({type(exc).__name__}: {_first_line(exc)})"
                             ) from None
        try:
            self._client.wait_for_workers(1, timeout=timeout)
            self._client.run(_warm)
        except Exception as exc:
            self.close()
            what = ("has no worker" if isinstance(exc, TimeoutError)
                    else "has workers that cannot run shakerctl (install the same version "
                         "there)")
            raise InputError(f"the dask scheduler at {address!r} {what} "
                             f"({type(exc).__name__}: {_first_line(exc)})") from None

    @property
    def workers(self) -> int:
        """Worker threads on the cluster now (at least 1)."""
        return max(1, sum(self._client.nthreads().values()))

    def map(self, fn: Callable[[T], R], jobs: Sequence[T]) -> list[R]:
        """``[fn(job) for job in jobs]`` on the cluster's workers."""
        if not jobs:
            return []
        futures = self._client.map(fn, list(jobs), pure=False)
        return list(self._client.gather(futures))

    def close(self) -> None:
        """Disconnect from the scheduler (the cluster keeps running)."""
        self._client.close()

    def __enter__(self) -> DaskCluster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else "no message"


def _checked(address: str) -> str:
    """``address`` if it reads as ``[tcp://]host:port`` with a port in 1-65535, or another
    address of a scheme ``dask.distributed`` knows."""
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import get_backend

    try:
        scheme, loc = parse_address(address.strip())
        get_backend(scheme)
        if scheme in ("tcp", "tls"):
            host, port = parse_host_port(loc)
            if not host or not 0 < int(port) < 65536:
                raise ValueError("the port must be 1-65535")
    except (ValueError, TypeError) as exc:
        raise InputError(f"{address!r} is not a scheduler address like tcp://host:8786 "
                         f"({_first_line(exc)})") from None
    return address.strip()


def _probe(address: str, timeout: float) -> None:
    """Ask ``address`` who it is, within ``timeout`` seconds; refuse all but a scheduler.

    A :class:`distributed.Client` that fails to start (nothing there, or a service that is no
    scheduler and answers with bytes it cannot read) is left half built and waits 10 s when
    it is collected; this question, on its own event loop, leaves nothing behind.
    """
    import asyncio

    from distributed.comm import connect

    async def identity() -> Any:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        asyncio.get_running_loop()
        return  # inside a running event loop (a notebook): the client's own timeout applies
    except RuntimeError:
        pass
    try:
        who = asyncio.run(asyncio.wait_for(identity(), timeout))
    except Exception as exc:  # refused, timed out, unreadable answer
        reason = ("no answer" if isinstance(exc, TimeoutError)
                  else f"{type(exc).__name__}: {_first_line(exc)}")
        raise InputError(f"cannot connect to a dask scheduler at {address!r} ({reason}; "
                         f"waited at most {timeout:g} s)") from None
    kind = who.get("type") if isinstance(who, dict) else None
    if kind != "Scheduler":
        raise InputError(f"{address!r} answers, but as {kind or 'no dask service'}, not as a "
                         "dask scheduler")


_CURRENT: contextvars.ContextVar[Executor | None] = contextvars.ContextVar(
    "shakerctl_executor", default=None)


def current() -> Executor:
    """The executor set by the innermost :func:`using`, else :class:`LocalProcesses`."""
    ex = _CURRENT.get()
    return LocalProcesses() if ex is None else ex


@contextmanager
def using(executor: Executor | None) -> Iterator[None]:
    """Run the table evaluations inside the block on ``executor`` (None: local processes)."""
    token = _CURRENT.set(executor)
    try:
        yield
    finally:
        _CURRENT.reset(token)


def with_executor(func: F) -> F:
    """Run ``func`` with its ``executor`` keyword argument (default None: local processes) as
    the executor of its table evaluations (:func:`using`)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with using(kwargs.get("executor")):
            return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
