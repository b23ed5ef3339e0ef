"""Periodic steady states of the nonlinear models by shooting, batched over points.

Why shooting: the slowest mode of the shaker is the beam mode (about 1.5 Hz, damped a few
percent), so integrating to steady state takes tens of seconds of machine time -- hundreds of
crank cycles -- while the nonlinearities (impacts at ~130 Hz, friction reversals) need fine time
steps.  Newton's method on the period map ``P(x0) = x(T; x0)`` instead needs ``n + 1``
integrations of ONE period per iteration (the monodromy matrix by finite differences, which
also captures the jumps of the Kelvin-Voigt contact force), and converges in a few iterations
from the linear (rigid-link, describing-function damper) guess or from the previous solution at
the same point (warm start: a fit moves the parameters a little each call).  Harmonic balance
was the alternative; impacts and the friction's sign switch need hundreds of harmonics for
0.5 % in the filtered acceleration peak, and its dense Jacobian costs more than shooting's.

Integrator: classical RK4 with a fixed step ``h = T / N``, vectorised over all points and all
finite-difference columns at once (numpy arrays ``(n_states, batch * (n + 1))``), so the
Python overhead is paid per step, not per point.  ``N`` follows the fastest local rate of the
model (contact frequency ``sqrt(k_c / m_r)``, friction/damper stiffness ``dF/dv / m_r``,
Maxwell ``k_h / C``; :func:`shakerctl.analysis.dynamics.fastest_rate`) with ``h * rate <=
STEP_RATE`` (and at least ``MIN_STEPS`` per period), well inside RK4's stability limit (2.8) and
accurate to ~1e-4 in the readings (checked against adaptive brute-force integration in
``tests/test_steady_state.py``).  A periodic orbit whose Floquet multipliers leave the unit
circle (or Newton not converging: period doubling, chaos of an impacting link) is not what a
machine shows; those points are integrated for ``FALLBACK_CYCLES`` cycles instead and read as
medians over cycles (an unstable orbit is first left along its unstable Floquet direction:
marching from it would linger and read the wrong cycle).  Warm starts (:func:`shoot`'s
``jac0``) first try chord iterations with the cached monodromy: one integration per iteration.

Lone points and small cold batches (what a single ``steady_state`` or a short serial evaluation
asks): the cost of a period is then the Python overhead of its ``N`` steps, not the arithmetic,
so two measures cut the number and the price of the sequential steps (measured by cProfile:
before, a lone friction point spent 95 % of its time in ``rhs``/``rk4`` call overhead over
5 x 448 steps, a lone chaotic clearance point 90 % in the 24-cycle march):

* multiple shooting (:func:`shoot_segments`, ``M = segments_for(B, N)`` so that ``B M`` is
  about ``SEGMENT_COLUMNS``): the period is cut into ``M`` segments started from the harmonic
  (describing-function) guess at their phases; a Newton iteration integrates all segments and
  their finite-difference columns in ONE batched loop of ``N / M`` steps and condenses the
  segment Jacobians into the monodromy.  The Newton iterate converges to the same discrete
  orbit (the same RK4 steps on the same grid), so the readings are unchanged to the Newton
  tolerance; no transient-killing plain period is needed (the guess is consistent at every
  phase).  Points it does not converge (1 to 5 of the 80 lone friction grid points with 32
  segments, none of the orifice ones) are re-solved by single shooting from scratch
  (:func:`shoot_cold`), so they get exactly the old treatment.  ``SEGMENT_COLUMNS = 320``:
  a lone point gets 32 segments, a 35-point batch 8, an 80-point batch 4 (measured, cold:
  35 friction points 220 -> 80-100 ms, 80 points 250 -> 150-230 ms).  Not used for warm
  starts (chord iterations are cheaper), for the Maxwell element (its guess needs the damper
  force) nor for batches over ``SEGMENT_COLUMNS / 2`` points (the batch already shares the
  overhead).  Not used with a contact law (``MAX_SEGMENTS_CONTACT = 1``): Newton on short
  segments from a rigid-link guess diverges (the linearised segment-start corrections get the
  impact times wrong; 4 and 16 segments failed on the benchmark points), and with 2 segments,
  which converge, a chaotic point's non-converged best iterate -- the start of its march --
  differs from single shooting's, moving its cycle medians within their scatter (0.7 % ->
  1.4 % from the brute force on ``clearance-var-large``); the affine steps below make single
  shooting fast enough there.
  Chosen over Broyden/chord updates of single shooting because those still pay ``N``
  sequential steps per iteration, and over fewer steps because ``N`` is set by stability
  (friction) and accuracy (contact) limits already at their bounds;
* contact models with a linear damper are linear within each contact mode, so their grid RK4
  step is an affine map ``x -> P_m x + f_{m,j}`` (:func:`affine_tables`, built once per
  :func:`integrate` call from :func:`rhs` itself, exact up to rounding): one batched matrix
  product per step instead of four ``rhs`` calls; steps that cross a mode boundary still go
  through the located-switch sub-steps.  This is what speeds up the (sequential) march of a
  chaotic point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shakerctl.analysis.dynamics import (
    CrankValues,
    FArray,
    Model,
    contact_mode,
    link_error,
    rhs,
)

STEP_RATE = 0.7
DECAY_RATE = 2.0
MIN_STEPS = 128
MAX_STEPS = 8192
NEWTON_TOL = 1e-7
MAX_NEWTON = 12
STAGNATION_ITER = 4
STAGNATION_TOL = 1e-5
FALLBACK_CYCLES = 24
FALLBACK_SKIP = 8
UNSTABLE_KICK = 0.05
CHORD_ITER = 5
CHORD_CONTRACTION = 0.3
WARM_FALLBACK_CYCLES = 14
WARM_FALLBACK_SKIP = 2
WARM_CHAOTIC_BUDGET = 0
SEGMENT_COLUMNS = 320
MAX_SEGMENTS = 32
MAX_SEGMENTS_CONTACT = 1
MIN_SEGMENT_STEPS = 8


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


def n_steps_for(omega: FArray, osc: FArray, dec: FArray) -> int:
    """Common number of RK4 steps per period for a batch (multiple of 64).

    ``h * osc <= STEP_RATE`` (accuracy of oscillations: >= 18 steps per contact period) and
    ``h * dec <= DECAY_RATE`` (stability of the stiff decaying modes; RK4's limit is 2.78).
    """
    period = 2.0 * math.pi / np.asarray(omega, float)
    n = float(np.max(np.maximum(period * osc / STEP_RATE, period * dec / DECAY_RATE)))
    n_int = max(MIN_STEPS, min(MAX_STEPS, int(math.ceil(n))))
    return int(math.ceil(n_int / 64) * 64)


def segments_for(batch: int, n_steps: int, contact: bool = False) -> int:
    """Multiple-shooting segments for a cold batch: ``batch * M`` about ``SEGMENT_COLUMNS``.

    A power of two (``n_steps`` is a multiple of 64), at most ``MAX_SEGMENTS`` (with a contact
    law ``MAX_SEGMENTS_CONTACT``), each segment at least ``MIN_SEGMENT_STEPS`` long; 1 (single
    shooting) for large batches.
    """
    top = MAX_SEGMENTS_CONTACT if contact else MAX_SEGMENTS
    m = 1
    while (2 * m * batch <= SEGMENT_COLUMNS and 2 * m <= top
           and n_steps // (2 * m) >= MIN_SEGMENT_STEPS and n_steps % (2 * m) == 0):
        m *= 2
    return m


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


@dataclass
class Affine:
    """RK4 grid steps of a model that is linear within each contact mode.

    ``x_new = p[i] x + f[j, i]`` for step ``j`` and ``x' = a[i] x + g[node, i]`` at the
    half-step nodes (``2 j`` the step's start), row ``i = (mode + 1) B + column`` (flat, so
    one ``take`` gathers a whole batch).
    """

    p: FArray                  # (3 B, n, n)
    f: FArray                  # (N, 3 B, n)
    a: FArray                  # (3 B, n, n)
    g: FArray                  # (2 N + 1, 3 B, n)
    shift: NDArray[np.intp]    # B + column


#: largest batch (columns) integrated with the affine steps: beyond it the gathered per-column
#: matrices cost more memory traffic than the vectorised ``rhs`` calls they replace.  A fit's
#: whole-range clearance tables (720 constant / 1440 variable points), measured: 3.8 / 4.5 s
#: at 64, 4.0 / 5.4 s at 256, 6.7 / 6.2 s at 1024, 6.6 / 11.1 s with no limit; lone points
#: (a few columns, and the chaotic marches) keep the affine steps
AFFINE_MAX_COLUMNS = 64


def is_affine(model: Model) -> bool:
    """Contact models whose equations are linear within a contact mode (linear damper)."""
    return model.clearance is not None and (model.damper.linear or model.damper.is_off())


def affine_tables(model: Model, omega: FArray, n_steps: int, tab: list[FArray]) -> Affine:
    """:class:`Affine` of ``model`` on the grid of ``n_steps`` (``tab``: crank values at the
    half-step nodes).  ``a`` and ``g`` come from :func:`rhs` itself (at unit states and at
    rest), ``p`` and ``f`` are RK4's stages applied to them: the same step up to rounding."""
    nst, b = model.n_states, omega.size
    nodes = 2 * n_steps + 1
    zero = np.zeros(b)
    big = model.tile(nodes)
    cvb = tuple(np.repeat(np.asarray(q, float), b) for q in tab)
    a = np.empty((3, b, nst, nst))
    g = np.empty((3, nodes, b, nst))
    for mi in range(3):
        md = np.full(b, mi - 1, np.int8)
        base, _ = rhs(model, zero, np.zeros((nst, b)), omega, md, (zero, zero, zero))
        for j in range(nst):
            e = np.zeros((nst, b))
            e[j] = 1.0
            a[mi, :, :, j] = (rhs(model, zero, e, omega, md, (zero, zero, zero))[0] - base).T
        gg, _ = rhs(big, np.zeros(nodes * b), np.zeros((nst, nodes * b)),
                    np.tile(omega, nodes), np.full(nodes * b, mi - 1, np.int8),
                    cvb)  # type: ignore[arg-type]
        g[mi] = gg.reshape(nst, nodes, b).transpose(1, 2, 0)
    h = (2.0 * math.pi / omega) / n_steps
    hv = h[None, None, :, None]

    def av(v: FArray) -> FArray:
        return np.asarray((a[:, None] @ v[..., None])[..., 0])

    g0, gh, g1 = g[:, 0:-1:2], g[:, 1::2], g[:, 2::2]
    k2 = av(0.5 * hv * g0) + gh
    k3 = av(0.5 * hv * k2) + gh
    k4 = av(hv * k3) + g1
    f = (hv / 6.0) * (g0 + 2.0 * (k2 + k3) + k4)
    hm = h[None, :, None, None]
    eye = np.broadcast_to(np.eye(nst), a.shape)
    q1 = a @ eye
    q2 = a @ (eye + 0.5 * hm * q1)
    q3 = a @ (eye + 0.5 * hm * q2)
    q4 = a @ (eye + hm * q3)
    p = eye + (hm / 6.0) * (q1 + 2.0 * (q2 + q3) + q4)
    flat = 3 * b
    return Affine(p.reshape(flat, nst, nst), f.transpose(1, 0, 2, 3).reshape(-1, flat, nst),
                  a.reshape(flat, nst, nst), g.transpose(1, 0, 2, 3).reshape(-1, flat, nst),
                  b + np.arange(b))


def step(model: Model, t: FArray, x: FArray, h: FArray,
         omega: FArray, cvs: Cvs = None, aff: Affine | None = None,
         node: int | NDArray[np.intp] = 0, nrec: int = 0) -> tuple[FArray, FArray, FArray]:
    """One step of ``h``; with clearance, mode by mode with located contact switches.

    Within a contact mode the link law is linear and smooth; a step whose end lies in another
    mode is cut at the switch (root of the cubic Hermite interpolant of the boundary distance
    through the step's end values and slopes, 4th-order like RK4) and continued in the new
    mode -- so the discrete period map is smooth (Newton converges) and the Kelvin-Voigt
    force jump at impact costs no accuracy.  ``aff`` (:func:`affine_tables`, grid step
    ``node``): the same RK4 step of a model linear within each mode as one matrix product;
    then the returned ``k1`` holds only the first ``nrec`` columns (the recorded ones).
    """
    if model.clearance is None:
        return rk4(model, t, x, h, omega, None, cvs)
    if aff is not None and cvs is not None:
        mode = contact_mode(model, x[0] - cvs[0][0])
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
        vr = model.inv["nan"] if model.machine == "constant" else x[2] - x[4]
        mn = contact_mode(model, xn[0] - cvs[2][0])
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
              n_run: int | None = None) -> tuple[FArray, FArray, FArray, FArray]:
    """RK4 over ``cycles`` periods; records the first ``record`` columns at every step.

    Returns ``(x_end, x_beam, a_beam, v_rel)``, the last three ``(record, cycles * n_steps)``.
    ``offset`` (per column, steps of ``T / n_steps``) starts each column at its own grid phase
    and ``n_run`` replaces ``cycles * n_steps`` (the segments of :func:`shoot_segments`).
    """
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


def shoot(model: Model, omega: FArray, guess: FArray, n_steps: int, warm: bool,
          budget: NDArray[np.intp] | None = None, jac0: FArray | None = None) -> Orbit:
    """Newton shooting for every point of the batch (see the module docstring).

    ``jac0`` (``(B, n, n)``, NaN where unknown): monodromy matrices of nearby solutions (the
    warm start's); those points first try chord iterations with it -- one integration per
    iteration instead of ``n + 1`` -- and switch to Newton if they do not contract fast.

    ``budget`` caps the Newton iterations per point; a point also gives up when it has not
    converged after ``STAGNATION_ITER`` iterations to better than ``STAGNATION_TOL`` (no
    quadratic convergence: no isolated stable orbit nearby).  Non-converged points return the
    iterate with the smallest residual.
    """
    nst, b = guess.shape
    cap = np.full(b, MAX_NEWTON) if budget is None else np.asarray(budget)
    scale = state_scale(model, omega)
    x = np.array(guess, dtype=float, copy=True)
    if not warm:  # one plain period lets the fast (contact, friction) transients die
        x, _, _, _ = integrate(model, omega, x, n_steps)
    eps = 1e-6 * scale
    conv, stable, gave_up, prev_norm, best_norm, unstable_dir, rec, mono_out = \
        _newton_arrays(b, nst, n_steps)
    prev_x = x.copy()
    best_x = x.copy()
    eye = np.eye(nst)[None]
    if jac0 is not None:
        chord = np.flatnonzero(np.isfinite(jac0[:, 0, 0]))
        last = np.full(b, np.inf)
        for _ in range(CHORD_ITER):
            if chord.size == 0:
                break
            xe, rx, ra, rv = integrate(model.take(chord), omega[chord], x[:, chord], n_steps,
                                       record=chord.size)
            r = xe - x[:, chord]
            norm = np.max(np.abs(r) / scale[:, chord], axis=0)
            for q, arr in zip(rec, (rx, ra, rv), strict=True):
                q[chord] = arr
            done = norm < NEWTON_TOL
            conv[chord[done]] = True
            mono_out[chord[done]] = jac0[chord[done]]
            keep = ~done & (norm < CHORD_CONTRACTION * last[chord])
            last[chord] = norm
            if np.any(keep):
                ck = chord[keep]
                stp = np.linalg.solve(jac0[ck] - eye, -r[:, keep].T[:, :, None])[:, :, 0].T
                x[:, ck] += stp
            chord = chord[keep]
    it = 0
    for it in range(1, MAX_NEWTON + 1):  # noqa: B007
        act = _active(it, cap, best_norm, conv, gave_up)
        if act.size == 0:
            break
        na = act.size
        sub = model.take(act).tile(nst + 1)
        om = np.tile(omega[act], nst + 1)
        cols = np.tile(x[:, act], (1, nst + 1))
        for j in range(nst):
            cols[j, (j + 1) * na:(j + 2) * na] += eps[j, act]
        xe, rx, ra, rv = integrate(sub, om, cols, n_steps, record=na)
        r = xe[:, :na] - x[:, act]
        norm = np.max(np.abs(r) / scale[:, act], axis=0)
        for q, arr in zip(rec, (rx, ra, rv), strict=True):
            q[act] = arr
        done = norm < NEWTON_TOL
        better = norm < best_norm[act]
        best_norm[act[better]] = norm[better]
        best_x[:, act[better]] = x[:, act[better]]
        mono = np.empty((na, nst, nst))
        for j in range(nst):
            mono[:, :, j] = ((xe[:, (j + 1) * na:(j + 2) * na] - xe[:, :na]) / eps[j, act]).T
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


def shoot_segments(model: Model, omega: FArray, seg0: FArray, n_steps: int,
                    budget: NDArray[np.intp] | None = None) -> Orbit:
    """Multiple shooting: Newton on ``M`` segments of one period at once (cold points).

    ``seg0`` (``(n_states, B, M)``) is the guess at the phases ``k / M``.  Each iteration
    integrates the ``M`` segments (``n_steps / M`` steps each) and their ``n`` finite-difference
    perturbations as ONE batch of ``B M (n + 1)`` columns, so the Python cost of a period is
    paid for ``n_steps / M`` steps.  The segment Jacobians are condensed into the monodromy
    ``J_{M-1} ... J_0`` (the periodicity equations are solved for the phase-0 correction,
    the others follow by the linearised recursion).  Step limit, backtracking and the give-up
    rules are :func:`shoot`'s; converged when every segment's defect is below
    ``NEWTON_TOL / M`` (the defects add up along the orbit).
    """
    nst, b, nseg = seg0.shape
    seg_len = n_steps // nseg
    bm = b * nseg
    cap = np.full(b, MAX_NEWTON) if budget is None else np.asarray(budget)
    scale = state_scale(model, omega)
    scale_c = np.repeat(scale, nseg, axis=1)                    # column p * M + k
    x = seg0.reshape(nst, bm).copy()
    succ = (np.arange(bm) // nseg) * nseg + (np.arange(bm) + 1) % nseg
    eps = 1e-6 * scale
    eye = np.eye(nst)[None]
    conv, stable, gave_up, prev_norm, best_norm, unstable_dir, rec, mono_out = \
        _newton_arrays(b, nst, n_steps)
    prev_x = x.copy()
    best_x = x.copy()
    it = 0
    for it in range(1, MAX_NEWTON + 1):  # noqa: B007
        act = _active(it, cap, best_norm, conv, gave_up)
        if act.size == 0:
            break
        na = act.size
        ac = (act[:, None] * nseg + np.arange(nseg)[None, :]).ravel()   # active columns
        nc = ac.size
        pts = np.repeat(act, nseg)
        sub = model.take(pts).tile(nst + 1)
        om = np.tile(omega[pts], nst + 1)
        cols = np.tile(x[:, ac], (1, nst + 1))
        for j in range(nst):
            cols[j, (j + 1) * nc:(j + 2) * nc] += eps[j, pts]
        off = np.tile(ac % nseg * seg_len, nst + 1)
        xe, rx, ra, rv = integrate(sub, om, cols, n_steps, record=nc, offset=off,
                                   n_run=seg_len)
        r = xe[:, :nc] - x[:, succ[ac]]
        norm = np.max((np.abs(r) / scale_c[:, ac]).reshape(nst, na, nseg), axis=(0, 2))
        for q, arr in zip(rec, (rx, ra, rv), strict=True):
            q[act] = arr.reshape(na, n_steps)
        done = norm < NEWTON_TOL / nseg  # the M defects add up along the orbit
        better = norm < best_norm[act]
        best_norm[act[better]] = norm[better]
        bc = (act[better][:, None] * nseg + np.arange(nseg)[None, :]).ravel()
        best_x[:, bc] = x[:, bc]
        jac = np.empty((nc, nst, nst))
        for j in range(nst):
            jac[:, :, j] = ((xe[:, (j + 1) * nc:(j + 2) * nc] - xe[:, :nc]) / eps[j, pts]).T
        jac = jac.reshape(na, nseg, nst, nst)
        res = r.T.reshape(na, nseg, nst, 1)
        # condensation: d_{k+1} = J_k d_k + r_k around the cycle, d_M = d_0
        mono = np.broadcast_to(eye, (na, nst, nst)).copy()
        acc = np.zeros((na, nst, 1))
        for k in range(nseg):
            mono = jac[:, k] @ mono
            acc = jac[:, k] @ acc + res[:, k]
        if np.any(done):
            _accept(act[done], mono[done], conv, stable, unstable_dir, mono_out)
        worse = (norm > prev_norm[act]) & ~done
        delta = np.empty((na, nseg, nst, 1))
        try:
            delta[:, 0] = np.linalg.solve(eye - mono, acc)
        except np.linalg.LinAlgError:
            delta[:, 0] = 0.0
        for k in range(nseg - 1):
            delta[:, k + 1] = jac[:, k] @ delta[:, k] + res[:, k]
        stp = delta[..., 0].reshape(nc, nst).T
        lim = np.max((np.abs(stp) / scale_c[:, ac]).reshape(nst, na, nseg), axis=(0, 2))
        stp *= np.repeat(np.minimum(1.0, 2.0 / np.maximum(lim, 1e-300)), nseg)[None, :]
        upd = ~done & ~worse
        cu = (act[upd][:, None] * nseg + np.arange(nseg)[None, :]).ravel()
        prev_x[:, cu] = x[:, cu]
        prev_norm[act[upd]] = norm[upd]
        x[:, cu] = x[:, cu] + stp[:, np.repeat(upd, nseg)]
        cw = (act[worse][:, None] * nseg + np.arange(nseg)[None, :]).ravel()
        x[:, cw] = 0.5 * (x[:, cw] + prev_x[:, cw])
    xs = np.where(np.repeat(conv, nseg)[None, :], x, best_x).reshape(nst, b, nseg)[:, :, 0]
    unstable_dir = _unit_dir(unstable_dir, scale)
    return Orbit(xs, rec[0], rec[1], rec[2], conv, stable & conv, it, unstable_dir, mono_out)


def shoot_cold(model: Model, omega: FArray, guess: FArray, seg0: FArray, n_steps: int,
               budget: NDArray[np.intp] | None = None) -> Orbit:
    """Cold start: :func:`shoot_segments` from ``seg0``, then plain :func:`shoot` from ``guess``
    (phase 0) for the points it did not converge -- those get exactly single shooting's
    treatment (and result), multiple shooting only ever saves time."""
    orb = shoot_segments(model, omega, seg0, n_steps, budget)
    miss = np.flatnonzero(~orb.converged)
    if miss.size == 0:
        return orb
    one = shoot(model.take(miss), omega[miss], guess[:, miss], n_steps, warm=False,
                budget=None if budget is None else np.asarray(budget)[miss])
    for name in ("x0", "unstable_dir"):
        getattr(orb, name)[:, miss] = getattr(one, name)
    for name in ("x_beam", "a_beam", "v_rel", "converged", "stable", "mono"):
        getattr(orb, name)[miss] = getattr(one, name)
    orb.iterations += one.iterations
    return orb


def march(model: Model, omega: FArray, x0: FArray, n_steps: int,
          cycles: int = FALLBACK_CYCLES) -> tuple[FArray, FArray, FArray, FArray]:
    """Integrate ``cycles`` periods from ``x0`` recording everything (fallback path)."""
    b = x0.shape[1]
    xe, rx, ra, rv = integrate(model, omega, x0, n_steps, cycles=cycles, record=b)
    return xe, rx, ra, rv
