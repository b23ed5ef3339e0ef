"""Candidates' tables through :func:`shakerctl.solvers.steady.steady_states`, in parallel.

A fit's table holds many global-parameter sets of a candidate's effects (one effect, or two
on different elements).  Where every parameter may vary per point (each marked
``per_point``: ``clearance``, ``coulomb_friction``, ``fluid_compliance``) the whole table is
one batch: ``steady_states`` takes the per-point values as ``effect_params`` (about 3x faster
than one call per set for the nonlinear effects, the shooting is vectorised over points).
The other tables are grouped by parameter set, one call per set.

:func:`evaluate_parallel` splits a table into jobs for an executor (:mod:`.executor`: local
worker processes by default, or a ``dask.distributed`` cluster).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.diagnose.context import Context
from shakerctl.effects import EFFECTS
from shakerctl.effects.base import Effect
from shakerctl.solvers.executor import Executor, LocalProcesses, current

Arr = NDArray[np.float64]


def _classes(effects: str | tuple[str, ...]) -> tuple[type[Effect], ...]:
    return tuple(EFFECTS[e] for e in ((effects,) if isinstance(effects, str) else effects))


def _instances(classes: tuple[type[Effect], ...], row: Arr) -> tuple[Effect, ...]:
    """The effects with the parameter values ``row`` (every class's parameters in turn)."""
    out = []
    pos = 0
    for cls in classes:
        names = [p.name for p in cls.parameters]
        out.append(cls(**{nm: float(v) for nm, v in zip(names, row[pos:pos + len(names)],
                                                          strict=True)}))
        pos += len(names)
    return tuple(out)


def one_batch(effects: str | tuple[str, ...]) -> bool:
    """Whether every parameter of the effects may vary per point (a table in one batch)."""
    pars = [p for cls in _classes(effects) for p in cls.parameters]
    return bool(pars) and all(p.per_point for p in pars)


def evaluate(effects: str | tuple[str, ...], ctx: Context, f: Arr, k: Arr, w: Arr,
             local: Arr | None, theta: Arr) -> tuple[Arr, Arr]:
    """Stroke p-p and filtered acceleration 0-p of the model with ``effects`` (one name, or
    names of effects on different elements) at a batch of points; ``theta`` holds every
    effect's parameters in turn, one row per point."""
    from shakerctl.solvers.steady import steady_states

    classes = _classes(effects)
    names = [p.name for cls in classes for p in cls.parameters]
    n = len(f)
    th = np.asarray(theta, dtype=float).reshape(n, len(names))
    damping_all = None if local is None else np.asarray(local, dtype=float)
    plants_all = ctx.plants(k, w)
    if one_batch(effects):
        # every parameter may vary per point: the whole table in one batch
        effs = _instances(classes, np.median(th, axis=0))
        r = steady_states(plants_all, f, damping_all, effs[0] if len(effs) == 1 else effs,
                          ctx.measurement,
                          effect_params={nm: th[:, q] for q, nm in enumerate(names)})
        return np.asarray(r.stroke_pp_in), np.asarray(r.accel_0p_in_s2)
    stroke = np.full(n, np.nan)
    accel = np.full(n, np.nan)
    if len(names):
        uniq, inv = np.unique(th, axis=0, return_inverse=True)
        inv = inv.ravel()
    else:
        uniq, inv = np.zeros((1, 0)), np.zeros(n, dtype=np.int64)
    for u in range(len(uniq)):
        sel = np.flatnonzero(inv == u)
        effs = _instances(classes, uniq[u])
        damping = None if damping_all is None else damping_all[sel]
        r = steady_states([plants_all[i] for i in sel], f[sel], damping,
                          effs[0] if len(effs) == 1 else effs, ctx.measurement)
        stroke[sel] = r.stroke_pp_in
        accel[sel] = r.accel_0p_in_s2
    return stroke, accel


def _job(args: tuple[Any, ...]) -> tuple[Arr, Arr]:
    return evaluate(*args)


def evaluate_parallel(effects: str | tuple[str, ...], ctx: Context, f: Arr, k: Arr, w: Arr,
                      local: Arr | None, theta: Arr, executor: Executor | None = None
                      ) -> tuple[Arr, Arr]:
    """:func:`evaluate` split into jobs by global-parameter set, run on ``executor``.

    Parameters
    ----------
    effects, ctx, f, k, w, local, theta
        as for :func:`evaluate`.
    executor
        where the jobs run; default :func:`.executor.current` (local processes unless a
        :func:`.executor.using` block sets another).

    Notes
    -----
    Tables under 200 points, of effects without parameters, or of linear effects whose table
    is one batch, are evaluated here.  Chunks hold whole parameter sets, largest last parameter
    first (a clearance's contact stiffness: the stiffest sets take the most RK4 steps), about
    two per worker.  A point's readings do not depend on its chunk
    (:func:`shakerctl.solvers.steady.steady_states` solves every point on its own step count),
    so every executor and every number of workers gives the same readings.
    """
    th = np.asarray(theta, dtype=float).reshape(len(f), -1)
    linear = all(cls.linear for cls in _classes(effects))
    if len(f) < 200 or th.shape[1] == 0 or (linear and one_batch(effects)):
        return evaluate(effects, ctx, f, k, w, local, th)
    ex = current() if executor is None else executor
    n_work = ex.workers
    if n_work <= 1 and isinstance(ex, LocalProcesses):
        return evaluate(effects, ctx, f, k, w, local, th)
    key = th[:, -1]  # contact stiffness (clearance) or the only parameter
    groups = [np.flatnonzero(key == v) for v in np.unique(key)[::-1]]
    if len(groups) < 2 * n_work:  # split further, keeping whole parameter sets together
        uniq, inv = np.unique(th, axis=0, return_inverse=True)
        inv = inv.ravel()
        order = np.argsort(-uniq[:, -1], kind="stable")
        chunks = np.array_split(order, min(len(order), 2 * n_work))
        groups = [np.flatnonzero(np.isin(inv, c)) for c in chunks if len(c)]
    stroke = np.full(len(f), np.nan)
    accel = np.full(len(f), np.nan)
    jobs = [(effects, ctx, f[g], k[g], w[g], None if local is None else local[g], th[g])
            for g in groups]
    for g, (s, a) in zip(groups, ex.map(_job, jobs), strict=True):
        stroke[g], accel[g] = s, a
    return stroke, accel
