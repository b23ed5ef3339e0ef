"""Exact affine RK4 steps for contact models that are linear within each contact mode.

Contact models with a linear damper are linear within each contact mode, so their grid RK4
step is an affine map ``x -> P_m x + f_{m,j}`` (:func:`affine_tables`, built once per
:func:`shakerctl.solvers.shooting.integrate` call from
:func:`shakerctl.solvers.dynamics.rhs` itself, exact up to rounding): one batched matrix
product per step instead of four ``rhs`` calls; steps that cross a mode boundary still go
through the located-switch sub-steps.  Used up to :data:`AFFINE_MAX_COLUMNS` columns (whole
periods of these models run in the compiled kernel of :mod:`.march_jit`; these steps are the
numpy reference it is tested against, ``shooting.integrate(..., compiled=False)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shakerctl.solvers.dynamics import FArray, Model, rhs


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


def mode_jacobians(model: Model, omega: FArray) -> FArray:
    """``A`` ``(3, B, n, n)``: ``dx'/dx`` within contact mode ``m`` at row ``m + 1``, read off
    :func:`rhs` at unit states (exact for a model linear within each mode)."""
    nst, b = model.n_states, omega.size
    zero = np.zeros(b)
    a = np.empty((3, b, nst, nst))
    for mi in range(3):
        md = np.full(b, mi - 1, np.int8)
        base, _ = rhs(model, zero, np.zeros((nst, b)), omega, md, (zero, zero, zero))
        for j in range(nst):
            e = np.zeros((nst, b))
            e[j] = 1.0
            a[mi, :, :, j] = (rhs(model, zero, e, omega, md, (zero, zero, zero))[0] - base).T
    return a


def affine_tables(model: Model, omega: FArray, n_steps: int, tab: list[FArray]) -> Affine:
    """:class:`Affine` of ``model`` on the grid of ``n_steps`` (``tab``: crank values at the
    half-step nodes).  ``a`` and ``g`` come from :func:`rhs` itself (at unit states and at
    rest), ``p`` and ``f`` are RK4's stages applied to them: the same step up to rounding."""
    nst, b = model.n_states, omega.size
    nodes = 2 * n_steps + 1
    big = model.tile(nodes)
    cvb = tuple(np.repeat(np.asarray(q, float), b) for q in tab)
    a = mode_jacobians(model, omega)
    g = np.empty((3, nodes, b, nst))
    for mi in range(3):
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


