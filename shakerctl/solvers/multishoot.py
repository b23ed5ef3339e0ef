"""Multiple shooting for cold small batches (lone points, short serial evaluations).

Multiple shooting (:func:`shoot_segments`, ``M = segments_for(B, N)`` so that ``B M`` is
about ``SEGMENT_COLUMNS``): the period is cut into ``M`` segments started from the harmonic
(describing-function) guess at their phases; a Newton iteration integrates all segments and
their finite-difference columns in ONE batched loop of ``N / M`` steps and condenses the
segment Jacobians into the monodromy.  The Newton iterate converges to the same discrete
orbit (the same RK4 steps on the same grid), so the readings are unchanged to the Newton
tolerance; no transient-killing plain period is needed (the guess is consistent at every
phase).  Points it does not converge (1 to 5 of the 80 lone friction grid points with 32
segments, none of the orifice ones) are re-solved by single shooting from scratch
(:func:`shoot_cold`), so they get exactly single shooting.  ``SEGMENT_COLUMNS = 320``:
a lone point gets 32 segments, a 35-point batch 8, an 80-point batch 4 (measured, cold:
35 friction points 220 -> 80-100 ms, 80 points 250 -> 150-230 ms).  Not used for warm
starts (chord iterations are cheaper), for the Maxwell element (its guess needs the damper
force) nor for batches over ``SEGMENT_COLUMNS / 2`` points (the batch already shares the
overhead).  Not used with a contact law (``MAX_SEGMENTS_CONTACT = 1``): Newton on short
segments from a rigid-link guess diverges (the linearised segment-start corrections get the
impact times wrong; 4 and 16 segments failed on the benchmark points), and with 2 segments,
which converge, a chaotic point's non-converged best iterate -- the start of its march --
differs from single shooting's, moving its cycle medians within their scatter (0.7 % ->
1.4 % from the brute force on ``clearance-var-large``); the affine steps of :mod:`.affine` make
single shooting fast enough there.
Chosen over Broyden/chord updates of single shooting because those still pay ``N``
sequential steps per iteration, and over fewer steps because ``N`` is set by stability
(friction) and accuracy (contact) limits already at their bounds.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from shakerctl.solvers.dynamics import FArray, Model
from shakerctl.solvers.shooting import (
    MAX_NEWTON,
    NEWTON_TOL,
    Orbit,
    _accept,
    _active,
    _newton_arrays,
    _unit_dir,
    integrate,
    shoot,
    state_scale,
)

SEGMENT_COLUMNS = 320
MAX_SEGMENTS = 32
MAX_SEGMENTS_CONTACT = 1
MIN_SEGMENT_STEPS = 8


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
    one = shoot(model.take(miss), omega[miss], guess[:, miss], n_steps,
                budget=None if budget is None else np.asarray(budget)[miss])
    for name in ("x0", "unstable_dir"):
        getattr(orb, name)[:, miss] = getattr(one, name)
    for name in ("x_beam", "a_beam", "v_rel", "converged", "stable", "mono"):
        getattr(orb, name)[miss] = getattr(one, name)
    orb.iterations += one.iterations
    return orb


