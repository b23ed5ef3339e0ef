"""The stroke envelope of a machine under a time-varying valve (the optimiser's model).

The machine is the network's linear parameter-varying realisation (:mod:`.realisation`),
``x' = A(C(t)) x + B(C(t)) [u, u']`` with ``C(t) = damping_lb_s_in(theta(t))``, exact for a
moving valve since no state depends on ``C`` (for the thesis's variable machine, Kramer (1967)
Eq. 14-15 with a time-varying ``C``).

Envelope (complex amplitude).  For the crank ``u = R sin(wt) = Im(R e^{jwt})``,
``u' = Im(jwR e^{jwt})``; with ``x = Im(Q(t) e^{jwt})`` the real system is *exactly*
equivalent to ``Q' = (A(C(t)) - jw I) Q + B(C(t)) [R, jwR]`` (``A``, ``B`` real), so the
beam's instantaneous amplitude ``X = out . Q + feed R`` carries the whole transient: the slow
pole of the boom, and the lightly damped beam mode (time constant ``1 / |Re(lambda)|``, up to
about 2 s with the valve closed) that appears as a beat.  ``2 |X|`` is the predicted
peak-to-peak stroke.  The optimiser discretises it with ``C`` constant on each interval
between knots (exact matrix exponential).  :class:`LpvEnvelope` wraps any realisation (the
fluid compliance's Maxwell one of :mod:`.maxwell` too); :func:`predict` can also read the
stroke as the gauge does, ``max - min`` over each revolution.  :func:`steady_map` is the
network's frequency response (:func:`shakerctl.model.assembly.body_polynomials`).

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 10 and 14-15.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.analyses.schedule.realisation import Realisation
from shakerctl.model.params import ValveParams
from shakerctl.model.polynomials import Polynomials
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
    """The envelope ``Q' = (A(C) - jw I) Q + B(C) [R, jwR]`` of a realisation at ``omega``.

    Parameters
    ----------
    real
        the machine's realisation (:mod:`.realisation`, or :mod:`.maxwell`'s).
    omega
        the crank speed, rad/s.
    substeps_per_half_cycle
        envelope steps (C held) per half revolution that the planner uses.
    revolution_stroke
        predicted stroke: the gauge's revolution ``max - min`` (True) or ``2 |X|`` (False).
    """

    real: Realisation
    omega: float
    substeps_per_half_cycle: int = 1
    revolution_stroke: bool = False

    @property
    def n_states(self) -> int:
        return self.real.n_states

    @property
    def crank_throw_in(self) -> float:
        return self.real.crank_throw_in

    @property
    def u_env(self) -> NDArray[np.complex128]:
        """Envelope of the inputs ``[u, u']``: ``[R, jwR]``."""
        r = self.real.crank_throw_in
        return np.array([r, 1j * self.omega * r])

    @cached_property
    def _input(self) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
        return self.real.b0 @ self.u_env, self.real.b1 @ self.u_env

    @property
    def beam_feed(self) -> complex:
        """The beam's direct share of the crank, ``feed R``."""
        return complex(self.real.feed * self.real.crank_throw_in)

    def matrices(self, damping: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
        """``A`` (``(..., n, n)``) and the input ``B [R, jwR]`` (``(..., n)``) at the damping
        values (lb-s/in)."""
        p = self.real.parameter(damping)
        bu0, bu1 = self._input
        return (self.real.a0 + p[..., None, None] * self.real.a1,
                bu0 + p[..., None] * bu1)

    def beam(self, q: NDArray[np.complex128]) -> NDArray[np.complex128]:
        """The beam's complex amplitude ``out . Q + feed R`` of envelopes ``q`` (``(..., n)``)."""
        return np.asarray(q @ self.real.out + self.beam_feed)

    def steady(self, damping: ArrayLike) -> NDArray[np.complex128]:
        """Steady complex amplitudes ``Q = (jw - A)^-1 B [R, jwR]`` (shape ``(..., n)``)."""
        a, bu = self.matrices(np.asarray(damping, dtype=float))
        m = 1j * self.omega * np.eye(self.n_states) - a
        return np.asarray(np.linalg.solve(m, bu[..., None])[..., 0], dtype=complex)

    def steady_pp_in(self, damping: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(2.0 * np.abs(self.beam(self.steady(damping))))

    def step_maps(self, damping: NDArray[np.float64], h: float
                  ) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
        """Per-interval ``Phi = e^{Mh}``, ``Gam = int_0^h e^{Ms} ds B [R, jwR]`` with C
        constant (``M = A - jw I``)."""
        n, ns = damping.shape[0], self.n_states
        a, bu = self.matrices(damping)
        aug = np.zeros((n, ns + 1, ns + 1), dtype=complex)
        aug[:, :ns, :ns] = (a - 1j * self.omega * np.eye(ns)) * h
        aug[:, :ns, ns] = bu * h
        e = expm_batch(aug)
        return e[:, :ns, :ns], e[:, :ns, ns]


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

    The stroke is ``2 |X(t_k)|`` (``X`` the beam's amplitude); with ``revolution`` (default:
    the model's ``revolution_stroke``; knots half a revolution apart only, so that the odd
    knots' windows are the gauge's revolutions; else ignored) it is the gauge's reading
    instead, ``max - min`` of the beam's ``x = Im(X e^{jwt})`` over the revolution centred on
    each inner knot (:func:`_revolution_pp`).  The two differ while the stroke ramps: the peak
    and the trough of a revolution straddle a point up to a quarter revolution off its middle,
    and a slow drift of the beam's mean position enters ``|X|`` but not ``max - min``.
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
    xs = model.beam(qs)
    x_knots = xs[::m]
    amp = np.abs(x_knots)
    pp = 2.0 * amp
    if revolution is None:
        revolution = model.revolution_stroke
    revolution = revolution and n >= 2 and abs(h * model.omega / np.pi - 1.0) < 1e-9
    if revolution:
        pp[1:-1] = _revolution_pp(xs, hs, model.omega, m)[0]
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
    out = model.real.out
    nz = np.flatnonzero(out)
    # the beam's sensitivity: one state's row (scaled) when the beam reads a single state
    one = int(nz[0]) if nz.size == 1 else -1
    gain = float(out[one]) if one >= 0 else 1.0
    unit = gain * np.conj(x_knots) / np.maximum(amp, 1e-12)
    jac[0] = 2.0 * np.real(unit[0] * (sens[one] if one >= 0 else out @ sens))
    sens_x = np.zeros((ns + 1, n + 1), dtype=complex) if revolution else None
    if sens_x is not None:
        sens_x[0] = sens[one] if one >= 0 else out @ sens
    for k in range(ns):
        knot = k // m
        # only columns <= knot + 1 are non-zero (causality): propagate just those
        cols = knot + 2
        sens[:, :cols] = phi[k] @ sens[:, :cols]
        sens[:, knot] += w_lo[k] * g[k]
        sens[:, knot + 1] += w_hi[k] * g[k]
        if sens_x is not None or (k + 1) % m == 0:
            row = sens[one, :cols] if one >= 0 else out @ sens[:, :cols]
            if sens_x is not None:
                sens_x[k + 1, :cols] = row
            if (k + 1) % m == 0:
                jac[knot + 1, :cols] = 2.0 * np.real(unit[knot + 1] * row)
    if sens_x is not None and one >= 0:
        sens_x *= gain
    if sens_x is not None:
        jac[1:-1] = _revolution_pp(xs, hs, model.omega, m, sens_x)[1]
    return EnvelopeRun(pp, jac)


_FINE = 8  #: samples of the beam per envelope step in :func:`_revolution_pp`


def _revolution_pp(q_x: NDArray[np.complex128], hs: float, omega: float, m: int,
                   sens_x: NDArray[np.complex128] | None = None
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``max - min`` of the beam's ``x(t) = Im(X(t) e^{jwt})`` over the revolution about each
    inner knot.

    ``q_x``: the beam's envelope at the steps ``i hs`` (``m`` per knot interval, two intervals a
    revolution); between steps ``X`` is interpolated linearly and ``x`` sampled
    :data:`_FINE` times per step.  With ``sens_x`` (``dX / d theta`` at the steps) also the
    Jacobian rows (that of the extreme samples; ``max - min`` is piecewise smooth).
    """
    ns = q_x.shape[0] - 1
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

    x = np.imag((q_x[lo_idx] * (1.0 - w_hi) + q_x[hi_idx] * w_hi) * rot)
    span = 2 * m * _FINE
    pp = np.empty(n - 1)
    jac = np.zeros((n - 1, sens_x.shape[1] if sens_x is not None else 0))
    for k in range(1, n):
        a = (k - 1) * m * _FINE
        win = x[a:a + span + 1]
        i_max, i_min = a + int(np.argmax(win)), a + int(np.argmin(win))
        pp[k - 1] = x[i_max] - x[i_min]
        if sens_x is not None:
            jac[k - 1] = at(sens_x, i_max) - at(sens_x, i_min)
    return pp, jac


def steady_map(response: Polynomials, crank_throw_in: float, valve: ValveParams,
               omega_rad_s: float, n: int = 2001, env: LpvEnvelope | None = None
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Steady stroke against angle on ``[0, closed_deg]``: ``2 R |H(jw, C(theta))|``.

    Parameters
    ----------
    response
        the beam's frequency response from the network
        (:func:`shakerctl.model.assembly.body_polynomials`), a function of the valve
        coefficient.
    crank_throw_in
        the crank throw ``R``, in.
    valve, omega_rad_s
        the valve law and the crank speed (rad/s).
    n
        grid points on ``[0, closed_deg]``.
    env
        an envelope model whose steady amplitude replaces the network's response (the
        Maxwell realisation of :mod:`.maxwell` when planning on it).

    References
    ----------
    Kramer (1967), Eq. 10 (the thesis's variable machine).
    """
    grid = np.linspace(0.0, valve.closed_deg, n)
    c = damping_lb_s_in(grid, valve)
    if env is not None:
        return grid, env.steady_pp_in(c)
    return grid, np.asarray(2.0 * crank_throw_in * np.abs(response(omega_rad_s, c)))
