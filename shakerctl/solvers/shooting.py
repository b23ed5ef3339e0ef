"""Periodic steady states of the nonlinear models by shooting, batched over points.

Why shooting: the slowest mode of the shaker is the beam mode (about 1.5 Hz, damped a few
percent), so integrating to steady state takes tens of seconds of machine time -- hundreds of
crank cycles -- while the nonlinearities (impacts at ~130 Hz, friction reversals) need fine time
steps.  Newton's method on the period map ``P(x0) = x(T; x0)`` instead needs ``n + 1``
integrations of ONE period per iteration (the monodromy matrix by finite differences, which
also captures the jumps of the Kelvin-Voigt contact force; for the contact models of the
compiled kernel one integration carrying the product of the steps' Jacobians, switch times
included, :func:`.march_jit.period_jacobian`), and converges in a few iterations from the
linear (rigid-link, describing-function damper) guess.  Harmonic balance
was the alternative; impacts and the friction's sign switch need hundreds of harmonics for
0.5 % in the filtered acceleration peak, and its dense Jacobian costs more than shooting's.

Integrator: classical RK4 with a fixed step ``h = T / N``, vectorised over all points and all
finite-difference columns at once (numpy arrays ``(n_states, batch * (n + 1))``), so the
Python overhead is paid per step, not per point.  ``N`` follows the fastest local rate of the
model (contact frequency ``sqrt(k_c / m_r)``, friction/damper stiffness ``dF/dv / m_r``,
Maxwell ``k_h / C``; :func:`shakerctl.solvers.dynamics.fastest_rate`) with ``h * rate <=
STEP_RATE`` (and at least ``MIN_STEPS`` per period), well inside RK4's stability limit (2.8) and
accurate to ~1e-4 in the readings (checked against adaptive brute-force integration in
``tests/test_steady_state.py``).  A periodic orbit whose Floquet multipliers leave the unit
circle (or Newton not converging: period doubling, chaos of an impacting link) is not what a
machine shows; those points are integrated for ``FALLBACK_CYCLES`` cycles instead and read as
medians over cycles (an unstable orbit is first left along its unstable Floquet direction:
marching from it would linger and read the wrong cycle).

Lone points and small cold batches (what a single ``steady_state`` or a short serial evaluation
asks): the cost of a period is then the Python overhead of its ``N`` steps, not the arithmetic,
so two measures cut the number and the price of the sequential steps (measured by cProfile:
without them, a lone friction point spends 95 % of its time in ``rhs``/``rk4`` call overhead over
5 x 448 steps, a lone chaotic clearance point 90 % in the 24-cycle march):

* multiple shooting (:mod:`.multishoot`) for cold small batches of the smooth models;
* exact affine RK4 steps (:mod:`.affine`) for contact models with a linear damper.

The fallback march of chaotic contact points is sequential by nature (``FALLBACK_CYCLES x N``
steps, about 2 ms each in numpy whatever the batch): contact models with a linear damper
integrate in compiled code instead (:mod:`.march_jit`, the same steps per column; measured on
the thesis's file, the marches take 3 s, not numpy's 36 s, of a 68 s one-process diagnosis), and
so do their shooting periods (table building in a diagnosis of that file 14.7 -> 5.6 s).  The
exact affine steps then serve only the numpy reference (``integrate(..., compiled=False)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shakerctl.solvers import march_jit
from shakerctl.solvers.affine import AFFINE_MAX_COLUMNS, Affine, affine_tables, is_affine
from shakerctl.solvers.dynamics import (
    CrankValues,
    FArray,
    Model,
    contact_mode,
    link_error,
    rhs,
    valve_velocity,
)

STEP_RATE = 0.7
DECAY_RATE = 2.0
MIN_STEPS = 128
MAX_STEPS = 8192
NEWTON_TOL = 1e-7
MAX_NEWTON = 12
STAGNATION_ITER = 4
STAGNATION_TOL = 1e-5
FALLBACK_CYCLES = 48
FALLBACK_SKIP = 8
UNSTABLE_KICK = 0.05


@dataclass
class Orbit:
    """Shooting result for a batch: initial states and one recorded period per point."""

    x0: FArray                 # (n_states, B)
    x_beam: FArray             # (B, N)
    a_beam: FArray             # (B, N)
    v_rel: FArray              # (B, N)
    converged: NDArray[np.bool_]
    stable: NDArray[np.bool_]
    iterations: int
    unstable_dir: FArray       # (n_states, B): leading Floquet vector of converged orbits
    mono: FArray               # (B, n_states, n_states): monodromy (NaN if not converged)


def n_steps_each(omega: FArray, osc: FArray, dec: FArray) -> NDArray[np.int64]:
    """RK4 steps per period of each point (a multiple of 64).

    ``h * osc <= STEP_RATE`` (accuracy of oscillations: >= 18 steps per contact period) and
    ``h * dec <= DECAY_RATE`` (stability of the stiff decaying modes; RK4's limit is 2.78).
    The count is the point's own: a point's steady state does not depend on the points it is
    solved with.
    """
    period = 2.0 * math.pi / np.asarray(omega, float)
    n = np.ceil(np.maximum(period * osc / STEP_RATE, period * dec / DECAY_RATE))
    n_int = np.clip(np.nan_to_num(n, nan=MAX_STEPS), MIN_STEPS, MAX_STEPS)
    return np.asarray(np.ceil(n_int / 64) * 64, dtype=np.int64)


Cvs = tuple[CrankValues, CrankValues, CrankValues] | None


def rk4(model: Model, t: FArray, x: FArray, h: FArray, omega: FArray,
        mode: NDArray[np.int8] | None, cvs: Cvs = None) -> tuple[FArray, FArray, FArray]:
    """One classical RK4 step (per-column step ``h``); returns ``(x_new, k1, v_rel)``.

    ``cvs``: the crank values at the step's start, middle and end (full steps on the grid).
    """
    c0, ch, c1 = (None, None, None) if cvs is None else cvs
    k1, vr = rhs(model, t, x, omega, mode, c0)
    half = 0.5 * h
    k2, _ = rhs(model, t + half, x + half * k1, omega, mode, ch)
    k3, _ = rhs(model, t + half, x + half * k2, omega, mode, ch)
    k4, _ = rhs(model, t + h, x + h * k3, omega, mode, c1)
    return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4), k1, vr


def _hermite_root(g0: FArray, g1: FArray, s0: FArray, s1: FArray) -> FArray:
    """Root in [0, 1] of the cubic Hermite with values ``g0, g1`` and slopes ``s0, s1``.

    Newton from the secant root (converges in 2-3 iterations for a step-sized interval); the
    rare misses are solved by bisection.  A converged Newton root is a smooth function of the
    data, which keeps the period map smooth.
    """
    ca = 2.0 * g0 + s0 - 2.0 * g1 + s1
    cb = -3.0 * g0 - 2.0 * s0 + 3.0 * g1 - s1
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = g0 / (g0 - g1)
        for _ in range(4):
            p = ((ca * tau + cb) * tau + s0) * tau + g0
            dp = (3.0 * ca * tau + 2.0 * cb) * tau + s0
            tau = tau - p / dp
    bad = ~np.isfinite(tau) | (tau < 0.0) | (tau > 1.0) | (np.abs(p) > 1e-9 * np.abs(g0 - g1))
    if np.any(bad):
        i = np.flatnonzero(bad)
        lo, hi = np.zeros(i.size), np.ones(i.size)
        sg = np.sign(g0[i])
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            pm = ((ca[i] * mid + cb[i]) * mid + s0[i]) * mid + g0[i]
            same = np.sign(pm) == sg
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        tau[i] = 0.5 * (lo + hi)
    return np.asarray(np.clip(tau, 0.0, 1.0))


def step(model: Model, t: FArray, x: FArray, h: FArray,
         omega: FArray, cvs: Cvs = None, aff: Affine | None = None,
         node: int | NDArray[np.intp] = 0, nrec: int = 0) -> tuple[FArray, FArray, FArray]:
    """One step of ``h``; with clearance, mode by mode with located contact switches.

    Within a contact mode the link law is linear and smooth; a step whose end lies in another
    mode is cut at the switch (root of the cubic Hermite interpolant of the boundary distance
    through the step's end values and slopes, 4th-order like RK4) and continued in the new
    mode -- so the discrete period map is smooth (Newton converges) and the Kelvin-Voigt
    force jump at impact costs no accuracy.  ``aff`` (:func:`.affine.affine_tables`, grid step
    ``node``): the same RK4 step of a model linear within each mode as one matrix product;
    then the returned ``k1`` holds only the first ``nrec`` columns (the recorded ones).
    """
    if model.clearance is None:
        return rk4(model, t, x, h, omega, None, cvs)
    if aff is not None and cvs is not None:
        mode = contact_mode(model, x[model.layout.link] - cvs[0][0])
        i = aff.shift + mode.astype(np.intp) * len(aff.shift)
        xt = x.T[:, :, None]
        scalar = isinstance(node, int)
        fj = aff.f[node].take(i, axis=0) if scalar else aff.f[node, i]
        xn = (aff.p.take(i, axis=0) @ xt)[:, :, 0].T + fj.T
        k1 = xn
        if nrec:
            ir = i[:nrec]
            gj = aff.g[2 * node].take(ir, axis=0) if scalar else aff.g[
                2 * np.asarray(node)[:nrec], ir]
            k1 = (aff.a.take(ir, axis=0) @ xt[:nrec])[:, :, 0].T + gj.T
        vr = valve_velocity(model, x, cvs[0][1] * omega)
        mn = contact_mode(model, xn[model.layout.link] - cvs[2][0])
        switched = mn != mode
        if not switched.any():
            return xn, k1, vr
        cross = np.flatnonzero(switched)
        d, dd = link_error(model, t, x, omega, cvs[0])
        dn, ddn = link_error(model, t + h, xn, omega, cvs[2])
    else:
        d, dd = link_error(model, t, x, omega, None if cvs is None else cvs[0])
        mode = contact_mode(model, d)
        xn, k1, vr = rk4(model, t, x, h, omega, mode, cvs)
        dn, ddn = link_error(model, t + h, xn, omega, None if cvs is None else cvs[2])
        mn = contact_mode(model, dn)
        cross = np.flatnonzero(mn != mode)
        if cross.size == 0:
            return xn, k1, vr
    live = cross
    tt, xx, hh = t[live], x[:, live], h[live]
    m0, m1_, d0, dd0, d1, dd1 = mode[live], mn[live], d[live], dd[live], dn[live], ddn[live]
    for _ in range(4):
        sub = model.take(live)
        om = omega[live]
        half = 0.5 * sub.gap
        bnd = np.where(m0 == 0, np.where(m1_ > 0, half, -half), m0 * half)
        tau = _hermite_root(d0 - bnd, d1 - bnd, dd0 * hh, dd1 * hh)
        xm, _, _ = rk4(sub, tt, xx, tau * hh, om, m0)
        new_mode = np.where(m0 == 0, np.sign(m1_), 0).astype(np.int8)
        tt = tt + tau * hh
        hh = (1.0 - tau) * hh
        xe, _, _ = rk4(sub, tt, xm, hh, om, new_mode)
        xn[:, live] = xe
        d1, dd1 = link_error(sub, tt + hh, xe, om)
        m1_ = contact_mode(sub, d1)
        again = np.flatnonzero(m1_ != new_mode)
        if again.size == 0:
            break
        d0, dd0 = link_error(sub, tt, xm, om)
        live, tt, xx, hh = live[again], tt[again], xm[:, again], hh[again]
        m0, m1_, d0, dd0, d1, dd1 = (new_mode[again], m1_[again], d0[again], dd0[again],
                                     d1[again], dd1[again])
    return xn, k1, vr


def integrate(model: Model, omega: FArray, x0: FArray, n_steps: int, cycles: int = 1,
              record: int = 0, offset: NDArray[np.intp] | None = None,
              n_run: int | None = None, compiled: bool = True,
              kernel: march_jit.Tables | None = None
              ) -> tuple[FArray, FArray, FArray, FArray]:
    """RK4 over ``cycles`` periods; records the first ``record`` columns at every step.

    Returns ``(x_end, x_beam, a_beam, v_rel)``, the last three ``(record, cycles * n_steps)``.
    ``offset`` (per column, steps of ``T / n_steps``) starts each column at its own grid phase
    and ``n_run`` replaces ``cycles * n_steps`` (the segments of
    :func:`.multishoot.shoot_segments`).  Contact models linear within each mode integrate
    whole periods in the compiled kernel of :mod:`.march_jit` (the same steps, per column)
    unless ``compiled`` is False (the numpy steps: the reference the kernel is tested against);
    ``kernel``: the kernel's tables of the batch (:func:`.march_jit.tables`), if at hand.
    """
    if compiled and offset is None and n_run is None and march_jit.supported(model):
        return march_jit.integrate(model, omega, x0, n_steps, cycles, record, kernel)
    h = (2.0 * math.pi / omega) / n_steps
    x = np.array(x0, dtype=float, copy=True)
    total = cycles * n_steps if n_run is None else n_run
    bx, bv = model.beam_x, model.beam_v
    rec_x = np.empty((record, total))
    rec_a = np.empty((record, total))
    rec_v = np.empty((record, total))
    ph = np.arange(2 * n_steps + 1) * (math.pi / n_steps)
    tab = [np.asarray(a, float) for a in model.kin.crank(ph, model.r)]
    cvs: list[tuple[CrankValues, CrankValues, CrankValues]]
    ts: list[FArray]
    if offset is None:
        cv = [(float(tab[0][j]), float(tab[1][j]), float(tab[2][j]))
              for j in range(2 * n_steps + 1)]
        cvs = [(cv[2 * j], cv[2 * j + 1], cv[2 * j + 2]) for j in range(n_steps)]
        ts = [j * h for j in range(n_steps)]
    else:  # per-column phases: the crank values are rows of (steps, columns) tables
        node = (np.arange(total)[:, None] + np.asarray(offset)[None, :]) % n_steps
        rows = [tuple(tab[q][2 * node + o] for q in range(3)) for o in range(3)]
        cvs = [tuple(tuple(r[q][i] for q in range(3)) for r in rows)  # type: ignore[misc]
               for i in range(total)]
        ts = list(node * h[None, :])
    period = len(cvs)
    aff = (affine_tables(model, omega, n_steps, tab)
           if is_affine(model) and omega.size <= AFFINE_MAX_COLUMNS else None)
    nodes: list[int] | list[NDArray[np.intp]] = (
        list(range(n_steps)) if offset is None else list(node))
    for i in range(total):
        j = i % period
        xn, k1, vr = step(model, ts[j], x, h, omega, cvs[j], aff, nodes[j], record)
        if record:
            rec_x[:, i] = x[bx, :record]
            rec_a[:, i] = k1[bv, :record]
            rec_v[:, i] = vr[:record]
        x = xn
    return x, rec_x, rec_a, rec_v


def state_scale(model: Model, omega: FArray) -> FArray:
    """Typical magnitude of each state (``(n_states, B)``): R for positions, R w for rates."""
    names = model.state_names
    r = model.r
    rows = [np.full_like(omega, r) if nm[0] in "xes" else r * omega for nm in names]
    return np.vstack(rows)


def _newton_arrays(b: int, nst: int, n_steps: int) -> tuple[
        NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_], FArray, FArray, FArray,
        tuple[FArray, FArray, FArray], FArray]:
    """Newton bookkeeping: converged, stable, gave up, previous and best residual norms,
    unstable Floquet directions, the recorded period and the monodromy matrices."""
    return (np.zeros(b, bool), np.ones(b, bool), np.zeros(b, bool), np.full(b, np.inf),
            np.full(b, np.inf), np.zeros((nst, b)),
            (np.zeros((b, n_steps)), np.zeros((b, n_steps)), np.zeros((b, n_steps))),
            np.full((b, nst, nst), np.nan))


def _accept(cols: NDArray[np.intp], mono: FArray, conv: NDArray[np.bool_],
            stable: NDArray[np.bool_], unstable_dir: FArray, mono_out: FArray) -> None:
    """Mark the converged points ``cols``: stability and leading Floquet vector of ``mono``."""
    lam, vec = np.linalg.eig(mono)
    top = np.argmax(np.abs(lam), axis=1)
    idx = np.arange(lam.shape[0])
    stable[cols] = np.abs(lam[idx, top]) < 1.0 + 1e-4
    unstable_dir[:, cols] = vec[idx, :, top].real.T
    conv[cols] = True
    mono_out[cols] = mono


def _active(it: int, cap: NDArray[np.intp], best_norm: FArray, conv: NDArray[np.bool_],
            gave_up: NDArray[np.bool_]) -> NDArray[np.intp]:
    """Points still iterating at Newton iteration ``it`` (updates ``gave_up``: over budget,
    or no better than ``STAGNATION_TOL`` after ``STAGNATION_ITER`` iterations)."""
    gave_up |= (it > cap) | ((it > STAGNATION_ITER) & (best_norm > STAGNATION_TOL))
    return np.flatnonzero(~conv & ~gave_up)


def _unit_dir(unstable_dir: FArray, scale: FArray) -> FArray:
    """The unstable Floquet direction in state units (unit size in ``scale`` units)."""
    size = np.max(np.abs(unstable_dir) / scale, axis=0)
    return np.asarray(unstable_dir / np.where(size > 0, size, 1.0) * scale)


def _period_map(model: Model, omega: FArray, x: FArray, n_steps: int, eps: FArray,
                tab: march_jit.Tables | None = None
                ) -> tuple[FArray, FArray, FArray, FArray, FArray]:
    """One recorded period from ``x`` and the monodromy ``(B, n, n)`` at ``x``: in the
    compiled kernel (:func:`.march_jit.period_jacobian`, the steps' Jacobians multiplied,
    ``tab`` its tables of the batch) where it applies, else by finite differences of ``eps``
    (``(n, B)``) of whole periods (every perturbed column integrated with the batch)."""
    if march_jit.supported(model):
        return march_jit.period_jacobian(model, omega, x, n_steps, eps, tab)
    nst, na = x.shape
    sub = model.tile(nst + 1)
    om = np.tile(omega, nst + 1)
    cols = np.tile(x, (1, nst + 1))
    for j in range(nst):
        cols[j, (j + 1) * na:(j + 2) * na] += eps[j]
    xe, rx, ra, rv = integrate(sub, om, cols, n_steps, record=na)
    mono = np.empty((na, nst, nst))
    for j in range(nst):
        mono[:, :, j] = ((xe[:, (j + 1) * na:(j + 2) * na] - xe[:, :na]) / eps[j]).T
    return xe[:, :na], rx, ra, rv, mono


def shoot(model: Model, omega: FArray, guess: FArray, n_steps: int,
          budget: NDArray[np.intp] | None = None) -> Orbit:
    """Newton shooting for every point of the batch (see the module docstring).

    One plain period from ``guess`` first lets the fast (contact, friction) transients die.
    ``budget`` caps the Newton iterations per point; a point also gives up when it has not
    converged after ``STAGNATION_ITER`` iterations to better than ``STAGNATION_TOL`` (no
    quadratic convergence: no isolated stable orbit nearby).  Non-converged points return the
    iterate with the smallest residual.  Every column iterates on its own: a point's orbit
    does not depend on the other points of the batch.
    """
    nst, b = guess.shape
    cap = np.full(b, MAX_NEWTON) if budget is None else np.asarray(budget)
    scale = state_scale(model, omega)
    # the compiled kernel's tables, once for every iteration (each column's are its own)
    tab = march_jit.tables(model, omega, n_steps) if march_jit.supported(model) else None
    x, _, _, _ = integrate(model, omega, np.array(guess, dtype=float, copy=True), n_steps,
                           kernel=tab)
    eps = 1e-6 * scale
    conv, stable, gave_up, prev_norm, best_norm, unstable_dir, rec, mono_out = \
        _newton_arrays(b, nst, n_steps)
    prev_x = x.copy()
    best_x = x.copy()
    it = 0
    for it in range(1, MAX_NEWTON + 1):  # noqa: B007
        act = _active(it, cap, best_norm, conv, gave_up)
        if act.size == 0:
            break
        xe, rx, ra, rv, mono = _period_map(model.take(act), omega[act], x[:, act], n_steps,
                                           eps[:, act], None if tab is None else tab.take(act))
        r = xe - x[:, act]
        norm = np.max(np.abs(r) / scale[:, act], axis=0)
        for q, arr in zip(rec, (rx, ra, rv), strict=True):
            q[act] = arr
        done = norm < NEWTON_TOL
        better = norm < best_norm[act]
        best_norm[act[better]] = norm[better]
        best_x[:, act[better]] = x[:, act[better]]
        if np.any(done):
            _accept(act[done], mono[done], conv, stable, unstable_dir, mono_out)
        # backtrack where the residual grew, otherwise a Newton step
        worse = (norm > prev_norm[act]) & ~done
        jac = mono - np.eye(nst)[None]
        try:
            step = np.linalg.solve(jac, -r.T[:, :, None])[:, :, 0].T
        except np.linalg.LinAlgError:
            step = np.zeros_like(r)
        # limit the step to a few typical magnitudes
        lim = np.max(np.abs(step) / (scale[:, act]), axis=0)
        step *= np.minimum(1.0, 2.0 / np.maximum(lim, 1e-300))
        upd = ~done & ~worse
        cols_upd = act[upd]
        prev_x[:, cols_upd] = x[:, cols_upd]
        prev_norm[cols_upd] = norm[upd]
        x[:, cols_upd] = x[:, cols_upd] + step[:, upd]
        cols_bt = act[worse]
        x[:, cols_bt] = 0.5 * (x[:, cols_bt] + prev_x[:, cols_bt])
    x = np.where(conv[None, :], x, best_x)
    unstable_dir = _unit_dir(unstable_dir, scale)
    return Orbit(x, rec[0], rec[1], rec[2], conv, stable & conv, it, unstable_dir, mono_out)


def march(model: Model, omega: FArray, x0: FArray, n_steps: int,
          cycles: int = FALLBACK_CYCLES) -> tuple[FArray, FArray, FArray, FArray]:
    """Integrate ``cycles`` periods from ``x0`` recording everything (fallback path).

    Contact models linear within each mode go through the compiled kernel of
    :mod:`.march_jit` (the same steps, per column; the sequential steps are its whole cost).
    """
    return integrate(model, omega, x0, n_steps, cycles=cycles, record=x0.shape[1])
