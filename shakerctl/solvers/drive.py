"""The machine's time-varying drive: the crank's speed program and the valve program.

The crank's speed program (:class:`SpeedRamp`: ``phi(t) = integral of w dt``, ``u = u(phi)``,
``u' = w du/dphi``, ``u'' = w^2 d2u/dphi2 + w' du/dphi``) and the valve program, piecewise linear
through its knots and held outside them (:class:`Drive`); a :class:`ValveTable` turns the valve
angle (and, for a law that depends on it, the crank speed) into the coefficient the equations
take.  The time-domain simulator :mod:`shakerctl.solvers.timedomain` integrates the machine
under a drive.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FArray = NDArray[np.float64]


@dataclass(frozen=True)
class SpeedRamp:
    """A crank whose speed changes linearly: ``w(t) = w0 + alpha t`` for ``0 <= t <= ramp_s``,
    then held at ``w1`` for ``hold_s``.

    The crank phase is ``phi(t) = integral of w dt`` (``phi(0) = 0``), so ``u = R sin(phi)`` and
    ``u' = R w cos(phi)``.  ``w0 < w1`` is an engine run-up, ``w0 > w1`` a coast-down and
    ``w0 = w1`` a constant speed (:meth:`constant`).  Speeds are rad/s and zero or positive.
    Before ``t = 0`` the crank turns at ``w0``.

    References
    ----------
    Affeldt, H. A., Brown, G. K. & Gerrish, J. B. (1989). J. agric. Engng Res. 44 (start-up
    and shut-down displacements of a trunk shaker on cherry trees, 2-5 times the steady ones).
    """

    from_rad_s: float
    to_rad_s: float
    ramp_s: float
    hold_s: float = 0.0

    @classmethod
    def constant(cls, omega_rad_s: float, seconds: float = 0.0) -> SpeedRamp:
        """A crank at the constant speed ``omega_rad_s`` (``phi = w t``)."""
        return cls(float(omega_rad_s), float(omega_rad_s), 0.0, float(seconds))

    @property
    def total_s(self) -> float:
        return self.ramp_s + self.hold_s

    @property
    def alpha_rad_s2(self) -> float:
        return (self.to_rad_s - self.from_rad_s) / self.ramp_s if self.ramp_s > 0 else 0.0

    def speed(self, t: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """``w(t)``, rad/s."""
        tc = np.clip(np.asarray(t, dtype=float), 0.0, self.ramp_s)
        return np.asarray(self.from_rad_s + self.alpha_rad_s2 * tc)

    def accel(self, t: float) -> float:
        """``w'(t)``, rad/s^2."""
        return self.alpha_rad_s2 if 0.0 <= t < self.ramp_s else 0.0

    def phase(self, t: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """``phi(t)``, rad."""
        tt = np.asarray(t, dtype=float)
        tc = np.clip(tt, 0.0, self.ramp_s)
        ramp = self.from_rad_s * tc + 0.5 * self.alpha_rad_s2 * tc**2
        return np.asarray(ramp + self.to_rad_s * np.maximum(tt - self.ramp_s, 0.0))

    def at(self, t: float) -> tuple[float, float, float]:
        """``(phi, w, w')`` at one time ``t`` (s), in scalar arithmetic (the integrators'
        right-hand sides); up to ``t = 0`` (included) the crank turns at ``w0``, ``w' = 0``."""
        w0, t_r = self.from_rad_s, self.ramp_s
        if t <= 0.0:
            return w0 * t, w0, 0.0
        a = self.alpha_rad_s2
        if t < t_r:
            return w0 * t + 0.5 * a * t * t, w0 + a * t, a
        return w0 * t_r + 0.5 * a * t_r * t_r + self.to_rad_s * (t - t_r), self.to_rad_s, 0.0

    def time_at_phase(self, phi: NDArray[np.float64]) -> NDArray[np.float64]:
        """The inverse of :meth:`phase` (phases the crank reaches; ``w > 0`` there)."""
        p = np.asarray(phi, dtype=float)
        p_ramp = float(self.phase(self.ramp_s))
        w0, a = self.from_rad_s, self.alpha_rad_s2
        if abs(a) * self.ramp_s <= 1e-12 * max(w0, 1e-300):
            t_ramp = p / max(w0, 1e-300)
        else:
            pr = np.minimum(p, p_ramp)
            den = w0 + np.sqrt(np.maximum(w0 * w0 + 2.0 * a * pr, 0.0))
            t_ramp = np.divide(2.0 * pr, den, out=np.zeros_like(pr), where=den > 0)  # stable
        t_hold = (p - p_ramp) / max(self.to_rad_s, 1e-300)
        return np.asarray(np.where(p <= p_ramp, t_ramp, self.ramp_s + t_hold))

    def revolutions(self) -> int:
        """Whole crank revolutions completed in :attr:`total_s`."""
        return int(np.floor(float(self.phase(self.total_s)) / (2.0 * np.pi) + 1e-9))


@dataclass(frozen=True, eq=False)
class ValveTable:
    """The valve's coefficient tabulated over the angle (every ``step_deg`` from 0 deg), and,
    for a law that depends on it, over crank speeds (rows at ``speeds_rad_s``); interpolated
    linearly in both, held outside the table."""

    step_deg: float
    values: FArray  #: (n_speeds, n_angles)
    speeds_rad_s: FArray = field(default_factory=lambda: np.zeros(1))

    @classmethod
    def of(cls, angles_deg: FArray, values: FArray) -> ValveTable:
        """A speed-independent table on the equally spaced grid ``angles_deg`` from 0."""
        return cls(float(angles_deg[1] - angles_deg[0]), np.atleast_2d(np.asarray(values, float)))

    def lookup(self) -> Any:
        """``coefficient(theta_deg, w_rad_s)`` in scalar arithmetic."""
        rows = [r.tolist() for r in self.values]
        d_deg, top = self.step_deg, len(rows[0]) - 1 - 1e-9
        if len(rows) == 1:
            tab = rows[0]

            def one(theta_deg: float, w_rad_s: float) -> float:
                pos = min(max(theta_deg / d_deg, 0.0), top)
                i = int(pos)
                return float(tab[i] + (tab[i + 1] - tab[i]) * (pos - i))
            return one
        w_lo, n_w = float(self.speeds_rad_s[0]), len(rows)
        dw = float(self.speeds_rad_s[1] - w_lo) if self.speeds_rad_s[-1] > w_lo else 1.0

        def two(theta_deg: float, w_rad_s: float) -> float:
            pos = min(max(theta_deg / d_deg, 0.0), top)
            i = int(pos)
            sp = min(max((w_rad_s - w_lo) / dw, 0.0), n_w - 1 - 1e-9)
            j = int(sp)
            lo, hi = rows[j], rows[min(j + 1, n_w - 1)]
            a = lo[i] + (hi[i] - lo[i]) * (sp - j)
            b = lo[i + 1] + (hi[i + 1] - lo[i + 1]) * (sp - j)
            return float(a + (b - a) * (pos - i))
        return two


@dataclass(frozen=True, eq=False)
class Drive:
    """The machine's time-varying drive: the crank's speed program and the valve program (the
    angle ``valve_deg`` at the times ``t_knots_s``, piecewise linear, held outside them; a row
    per member of a batch; None: a system without a valve input)."""

    crank: SpeedRamp | tuple[SpeedRamp, ...]  #: one for all, or one a member (extended)
    t_knots_s: FArray | None = None
    valve_deg: FArray | None = None  #: (n_knots,) or (members, n_knots)

    def valve_at(self, t_s: FArray) -> FArray:
        """The valve angles (deg) at the times ``t_s``, ``(members, n_t)``."""
        assert self.t_knots_s is not None and self.valve_deg is not None
        knots = self.t_knots_s
        return np.array([np.interp(t_s, knots, row) for row in np.atleast_2d(self.valve_deg)])


def crank_program(cranks: SpeedRamp | tuple[SpeedRamp, ...]) -> Callable[[float], FArray]:
    """``t -> (phi, w, w')`` of every crank (rows ``(n_cranks, 3)``): :meth:`SpeedRamp.at`
    evaluated for all of them at once, in the same arithmetic."""
    if isinstance(cranks, SpeedRamp):  # one crank: the scalar arithmetic, no array calls
        one = cranks
        return lambda t: np.array([one.at(t)])
    cs = cranks
    w0 = np.array([c.from_rad_s for c in cs])
    w1 = np.array([c.to_rad_s for c in cs])
    t_r = np.array([c.ramp_s for c in cs])
    a = np.array([c.alpha_rad_s2 for c in cs])
    phi_r = w0 * t_r + 0.5 * a * t_r * t_r
    zero = np.zeros_like(w0)

    def at(t: float) -> FArray:
        if t <= 0.0:
            return np.stack([w0 * t, w0, zero], axis=1)
        ramp = t < t_r
        return np.stack([np.where(ramp, w0 * t + 0.5 * a * t * t, phi_r + w1 * (t - t_r)),
                         np.where(ramp, w0 + a * t, w1), np.where(ramp, a, 0.0)], axis=1)
    return at
