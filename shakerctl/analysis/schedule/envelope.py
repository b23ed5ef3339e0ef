"""The stroke envelope of the variable machine under a time-varying valve (the optimiser's model).

The damper law is Kramer (1967) Eq. 14-15 with a damping coefficient that changes in time,
``C(t) = damping_lb_s_in(theta(t))``::

    Mt x2'' + C(t) (x2' - x3') = M1 u''
    M3 x3'' + C(t) (x3' - x2') + c_b x3' + K x3 = 0

The shared realisation (:func:`shakerctl.model.linear.statespace`) uses a state that contains
``C`` (``y = M3 x3' + c_b x3 - C (x2 - x3)``), which is exact for a constant ``C`` only.  For a
moving valve this module uses the velocity-level realisation, states
``q = [pi, x3, v3]`` with ``pi = Mt x2' - M1 u'`` (no state depends on ``C``), input ``u'``::

    pi' = -C (v2 - v3),   v2 = (pi + M1 u') / Mt
    x3' = v3
    v3' = (C (v2 - v3) - c_b v3 - K x3) / M3

It has the same poles and, for a constant ``C``, the same beam response as the shared model
(checked against :func:`shakerctl.model.linear.frf_variable` in the tests).

Envelope (complex amplitude).  For the crank ``u = R sin(wt)``, ``u' = Im(jwR e^{jwt})``; with
``q = Im(Q(t) e^{jwt})`` the real system is *exactly* equivalent to
``Q' = (A(C(t)) - jw I) Q + B(C(t)) jwR`` (``A``, ``B`` real), so the beam's instantaneous
amplitude ``|Q_x3|`` carries the whole transient: the slow pole of the boom, and the lightly
damped beam mode (time constant ``1 / |Re(lambda)|``, up to about 2 s with the valve closed)
that appears as a beat.  ``2 |Q_x3|`` is the predicted peak-to-peak stroke.  The optimiser
discretises it with ``C`` constant on each interval between knots (exact matrix exponential).
:class:`LpvEnvelope` holds the part common to every realisation (the 4-state Maxwell one of
:mod:`.maxwell` for the fluid compliance); :func:`predict` can also read the stroke as the
gauge does, ``max - min`` over each revolution.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.model import linear
from shakerctl.model.params import Plant, ValveParams
from shakerctl.model.valve import damping_lb_s_in

_DEG_STEP = 1e-3  # central-difference step of the valve law, deg
_TAYLOR_ORDER = 18


def expm_batch(x: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Matrix exponential of a stack ``(n, m, m)``: scaling and squaring with a Taylor series.

    Vectorised over the stack (scipy's ``expm`` loops over it); with ``||X / 2^s|| <= 1/2``
    and order 18 the truncation error is below 1e-22 relative, i.e. round-off limited.
    """
    norm = float(np.max(np.sum(np.abs(x), axis=-1))) if x.size else 0.0
    s = max(0, int(np.ceil(np.log2(max(norm, 1e-300) / 0.5))))
    y = x / (2.0**s)
    eye = np.broadcast_to(np.eye(x.shape[-1], dtype=complex), x.shape)
    out = eye + y
    term = y
    for k in range(2, _TAYLOR_ORDER + 1):
        term = term @ y / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def damping_and_slope(valve_deg: ArrayLike, valve: ValveParams
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``C(theta)`` and ``dC/dtheta`` (lb-s/in per deg) from the one valve law."""
    th = np.asarray(valve_deg, dtype=float)
    c = damping_lb_s_in(th, valve)
    hi = damping_lb_s_in(th + _DEG_STEP, valve)
    lo = damping_lb_s_in(np.maximum(th - _DEG_STEP, 0.0), valve)
    width = th + _DEG_STEP - np.maximum(th - _DEG_STEP, 0.0)
    return np.asarray(c), np.asarray((hi - lo) / width)


@dataclass(frozen=True)
class LpvEnvelope:
    """Common part of the envelope models: ``q' = A(C) q + B(C) u'`` with ``u' = R w cos(wt)``.

    ``A = a0 + g(C) a1`` and the input column ``b`` as a subclass's :meth:`matrices` combines
    them (at a stack of damping values); the beam displacement ``x3`` is state 1 in every
    realisation.
    """

    a0: NDArray[np.float64]
    a1: NDArray[np.float64]
    b: NDArray[np.float64]
    omega: float
    crank_throw_in: float
    n_states: ClassVar[int]
    #: envelope steps (C held) per half revolution that the planner uses
    substeps_per_half_cycle: ClassVar[int] = 1
    #: predicted stroke: the gauge's revolution ``max - min`` (True) or ``2 |Q_x3|`` (False)
    revolution_stroke: ClassVar[bool] = False

    def matrices(self, damping: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``A`` (``(..., n, n)``) and ``B`` (``(..., n)``) at the damping values (lb-s/in)."""
        raise NotImplementedError

    @property
    def u_env(self) -> complex:
        """Envelope of the input ``u' = R w cos(wt)``: ``jwR``."""
        return 1j * self.omega * self.crank_throw_in

    def steady(self, damping: ArrayLike) -> NDArray[np.complex128]:
        """Steady complex amplitudes ``Q = (jw - A)^-1 B jwR`` (shape ``(..., n)``)."""
        a, b = self.matrices(np.asarray(damping, dtype=float))
        m = 1j * self.omega * np.eye(self.n_states) - a
        rhs = b * self.u_env
        return np.asarray(np.linalg.solve(m, rhs[..., None])[..., 0], dtype=complex)

    def steady_pp_in(self, damping: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(2.0 * np.abs(self.steady(damping)[..., 1]))

    def step_maps(self, damping: NDArray[np.float64], h: float
                  ) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
        """Per-interval ``Phi = e^{Mh}``, ``Gam = int_0^h e^{Ms} ds B jwR`` with C constant."""
        n, ns = damping.shape[0], self.n_states
        a, b = self.matrices(damping)
        aug = np.zeros((n, ns + 1, ns + 1), dtype=complex)
        aug[:, :ns, :ns] = (a - 1j * self.omega * np.eye(ns)) * h
        aug[:, :ns, ns] = b * self.u_env * h
        e = expm_batch(aug)
        return e[:, :ns, :ns], e[:, :ns, ns]


@dataclass(frozen=True)
class VelocityModel(LpvEnvelope):
    """Affine-in-C matrices of the velocity-level realisation: ``A = A0 + C A1``, ``B = C B1``."""

    n_states: ClassVar[int] = 3

    @property
    def b1(self) -> NDArray[np.float64]:
        """``B = C B1``."""
        return self.b

    @classmethod
    def of(cls, plant: Plant, omega_rad_s: float) -> VelocityModel:
        if plant.m3 is None:
            raise ValueError("the valve schedule needs the variable machine")
        mt = plant.m1 + plant.m2
        m3, k, cb, m1 = plant.m3, plant.k, plant.c_beam, plant.m1
        a0 = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -k / m3, -cb / m3]])
        a1 = np.array([[-1.0 / mt, 0.0, 1.0], [0.0, 0.0, 0.0], [1.0 / (mt * m3), 0.0, -1.0 / m3]])
        b1 = np.array([-m1 / mt, 0.0, m1 / (mt * m3)])
        return cls(a0, a1, b1, float(omega_rad_s), float(plant.crank_throw_in))

    def matrices(self, damping: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        c = np.asarray(damping, dtype=float)
        return self.a0 + c[..., None, None] * self.a1, c[..., None] * self.b


@dataclass(frozen=True)
class EnvelopeRun:
    """Predicted stroke at the knots and (optionally) its Jacobian w.r.t. the knot angles."""

    pp_in: NDArray[np.float64]  # (N+1,)
    jac: NDArray[np.float64] | None  # (N+1, N+1): d pp_k / d theta_j


def predict(model: LpvEnvelope, valve: ValveParams, theta: NDArray[np.float64], h: float,
            with_jac: bool = False, substeps: int = 1, revolution: bool | None = None
            ) -> EnvelopeRun:
    """Envelope stroke at knots ``t_k = k h`` for a piecewise-linear angle through ``theta``.

    The machine starts in the periodic steady state of ``theta[0]``.  Each interval is split
    into ``substeps`` equal steps; on each the damping is held at ``C`` of the linearly
    interpolated angle at the step's midpoint (``C((theta_k + theta_{k+1}) / 2)`` for one).

    The stroke is ``2 |Q_x3(t_k)|``; with ``revolution`` (default: the model's
    ``revolution_stroke``; knots half a revolution apart only, so that the odd knots' windows
    are the gauge's revolutions; else ignored) it is the gauge's reading instead,
    ``max - min`` of ``x3 = Im(Q e^{jwt})`` over the revolution centred on each inner knot
    (:func:`_revolution_pp`).  The two differ
    while the stroke ramps: the peak and the trough of a revolution straddle a point up to a
    quarter revolution off its middle, and a slow drift of the beam's mean position enters
    ``|Q|`` but not ``max - min``.
    """
    n = theta.shape[0] - 1
    m = max(int(substeps), 1)
    frac = (np.arange(m) + 0.5) / m  # position of each sub-step midpoint in its interval
    th_sub = (theta[:-1, None] * (1.0 - frac) + theta[1:, None] * frac).ravel()
    c_sub, dc_sub = damping_and_slope(th_sub, valve)
    c0, dc0 = damping_and_slope(theta[:1], valve)
    hs = h / m
    phi, gam = model.step_maps(c_sub, hs)
    ns = n * m
    qs = np.empty((ns + 1, model.n_states), dtype=complex)
    qs[0] = model.steady(c0)[0]
    for k in range(ns):
        qs[k + 1] = phi[k] @ qs[k] + gam[k]
    q = qs[::m]
    amp = np.abs(q[:, 1])
    pp = 2.0 * amp
    if revolution is None:
        revolution = model.revolution_stroke
    revolution = revolution and n >= 2 and abs(h * model.omega / np.pi - 1.0) < 1e-9
    if revolution:
        pp[1:-1] = _revolution_pp(qs[:, 1], hs, model.omega, m)[0]
    if not with_jac:
        return EnvelopeRun(pp, None)
    # sensitivities: forward differences in C of the step maps and the start state
    eps = 1e-6 * np.maximum(c_sub, 1.0)
    phi_p, gam_p = model.step_maps(c_sub + eps, hs)
    e0 = 1e-6 * max(float(c0[0]), 1.0)
    dq0 = (model.steady(c0 + e0)[0] - q[0]) / e0 * dc0[0]  # d q0 / d theta0
    # g[k] = d q_{k+1} / d theta_sub_k (holding q_k), split onto the interval's two knots
    g = ((phi_p - phi) @ qs[:-1, :, None])[..., 0] + (gam_p - gam)
    g = g / eps[:, None] * dc_sub[:, None]
    w_lo = np.tile(1.0 - frac, n)
    w_hi = np.tile(frac, n)
    sens = np.zeros((model.n_states, n + 1), dtype=complex)  # d q / d theta_j
    sens[:, 0] = dq0
    jac = np.zeros((n + 1, n + 1))
    unit = np.conj(q[:, 1]) / np.maximum(amp, 1e-12)
    jac[0] = 2.0 * np.real(unit[0] * sens[1])
    sens_x3 = np.zeros((ns + 1, n + 1), dtype=complex) if revolution else None
    if sens_x3 is not None:
        sens_x3[0] = sens[1]
    for k in range(ns):
        knot = k // m
        # only columns <= knot + 1 are non-zero (causality): propagate just those
        cols = knot + 2
        sens[:, :cols] = phi[k] @ sens[:, :cols]
        sens[:, knot] += w_lo[k] * g[k]
        sens[:, knot + 1] += w_hi[k] * g[k]
        if sens_x3 is not None:
            sens_x3[k + 1, :cols] = sens[1, :cols]
        if (k + 1) % m == 0:
            jac[knot + 1] = 2.0 * np.real(unit[knot + 1] * sens[1])
    if sens_x3 is not None:
        jac[1:-1] = _revolution_pp(qs[:, 1], hs, model.omega, m, sens_x3)[1]
    return EnvelopeRun(pp, jac)


_FINE = 8  #: samples of x3 per envelope step in :func:`_revolution_pp`


def _revolution_pp(q_x3: NDArray[np.complex128], hs: float, omega: float, m: int,
                   sens_x3: NDArray[np.complex128] | None = None
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``max - min`` of ``x3(t) = Im(Q(t) e^{jwt})`` over the revolution about each inner knot.

    ``q_x3``: the envelope at the steps ``i hs`` (``m`` per knot interval, two intervals a
    revolution); between steps ``Q`` is interpolated linearly and ``x3`` sampled
    :data:`_FINE` times per step.  With ``sens_x3`` (``dQ_x3 / d theta`` at the steps) also the
    Jacobian rows (that of the extreme samples; ``max - min`` is piecewise smooth).
    """
    ns = q_x3.shape[0] - 1
    n = ns // m
    tau = np.arange(_FINE) / _FINE
    rot = np.exp(1j * omega * hs * (np.arange(ns)[:, None] + tau)).ravel()
    rot = np.r_[rot, np.exp(1j * omega * hs * ns)]
    w_hi = np.r_[np.tile(tau, ns), 0.0]
    lo_idx = np.r_[np.repeat(np.arange(ns), _FINE), ns]
    hi_idx = np.minimum(lo_idx + 1, ns)

    def at(v: NDArray[np.complex128], i: int) -> NDArray[np.float64]:
        """``Im(Q e^{jwt})`` at fine sample ``i`` for envelope values ``v`` (steps first)."""
        return np.asarray(np.imag(((1.0 - w_hi[i]) * v[lo_idx[i]] + w_hi[i] * v[hi_idx[i]])
                                  * rot[i]))

    x = np.imag((q_x3[lo_idx] * (1.0 - w_hi) + q_x3[hi_idx] * w_hi) * rot)
    span = 2 * m * _FINE
    pp = np.empty(n - 1)
    jac = np.zeros((n - 1, sens_x3.shape[1] if sens_x3 is not None else 0))
    for k in range(1, n):
        a = (k - 1) * m * _FINE
        win = x[a:a + span + 1]
        i_max, i_min = a + int(np.argmax(win)), a + int(np.argmin(win))
        pp[k - 1] = x[i_max] - x[i_min]
        if sens_x3 is not None:
            jac[k - 1] = at(sens_x3, i_max) - at(sens_x3, i_min)
    return pp, jac


def steady_map(plant: Plant, valve: ValveParams, omega_rad_s: float, n: int = 2001,
               env: LpvEnvelope | None = None
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Steady stroke against angle on ``[0, closed_deg]``.

    The shared closed form (Eq. 10) by default; with ``env`` that envelope model's steady
    amplitude (e.g. the Maxwell realisation of :mod:`.maxwell` when planning on it).
    """
    grid = np.linspace(0.0, valve.closed_deg, n)
    if env is not None:
        return grid, env.steady_pp_in(damping_lb_s_in(grid, valve))
    assert plant.m3 is not None
    h = linear.frf_variable(omega_rad_s, plant.m1, plant.m2, plant.m3, plant.k,
                            damping_lb_s_in(grid, valve), plant.c_beam)
    return grid, linear.stroke_pp_in(h, plant.crank_throw_in)
