"""Gain-scheduled PI design on the linearised plant (:mod:`.plant`).

The controller is ``K(s) = kp + ki / s`` (deg of valve per in of stroke error), added to the
open-loop schedule's valve program (feedforward).  At each operating point it is chosen to
maximise the integral gain ``ki`` (the low-frequency disturbance rejection, the criterion of
Astrom and Hagglund's MIGO design) subject to a gain margin of at least
:data:`GM_DESIGN_DB` and a phase margin of at least :data:`PM_DESIGN_DEG`, a little above
the required 6 dB and 45 deg so that the gains interpolated between the operating points keep
the requirement.  For each integral time ``ti = kp / ki`` of a logarithmic grid the largest
``kp`` meeting both margins is found by bisection on the loop gain's frequency response
(:func:`grid_margins`, a dense frequency sweep); the chosen design's margins are then the
ones python-control's :func:`control.stability_margins` reports, and its closed loop is
checked stable (the poles of ``feedback(L)``).

The thesis's variable machine runs above its beam resonance: the envelope's poles sit at
``lambda - jw`` about ``w - w_n`` and ``w + w_n`` (a beat of the free vibration against the
crank), lightly damped with the valve closed.  That beat, through the detector's low-pass,
limits the proportional gain (the gain margin binds near ``w - w_n``); the integral gain is
limited by the phase lost to the detector's lag and the dead times.

References
----------
Astrom, K. J. and Hagglund, T. (2006). Advanced PID Control, ISA (MIGO design: maximise the
integral gain under a robustness constraint).
python-control developers. python-control: ``stability_margins``, ``feedback``, ``tf``.
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.control.plant import LinearPlant

GM_REQUIRED_DB = 6.0
PM_REQUIRED_DEG = 45.0
GM_DESIGN_DB = 7.0  #: designed to, at each operating point
PM_DESIGN_DEG = 48.0
TI_GRID_S = tuple(float(v) for v in np.geomspace(0.02, 20.0, 31))  #: integral times tried, s
_BISECT = 40


def pi_tf(kp: float, ki: float) -> ct.TransferFunction:
    """``kp + ki / s`` as a python-control transfer function."""
    return ct.tf([kp, ki], [1.0, 0.0])


def frequency_grid(plant: LinearPlant, n: int = 6000) -> NDArray[np.float64]:
    """A log grid (rad/s) from far below the slowest pole to far above the fastest."""
    poles = np.r_[plant.loop.poles(), plant.loop.zeros()]
    mags = np.abs(poles[np.abs(poles) > 0])
    lo = min(1e-3, float(mags.min()) / 100.0) if mags.size else 1e-3
    hi = max(1e3, float(mags.max()) * 100.0) if mags.size else 1e3
    parts = [np.geomspace(lo, hi, n)]
    for p in poles:  # lightly damped poles and zeros: a fine grid across each peak
        w, sig = abs(p.imag), abs(p.real)
        if w > 0 and sig < 0.2 * w:
            parts.append(np.linspace(max(w - 8.0 * sig, w / 2), w + 8.0 * sig, 801))
    return np.unique(np.concatenate(parts))


def grid_margins(resp: NDArray[np.complex128], omega: NDArray[np.float64]
                 ) -> tuple[float, float, float]:
    """Gain margin (dB), phase margin (deg) and gain crossover (rad/s) of a loop gain sampled
    at ``omega``: the smallest over every crossing, located by linear interpolation.

    The gain margin is ``inf`` without a phase crossover of -180 deg (mod 360), the phase
    margin ``inf`` without a gain crossover.
    """
    return log_grid_margins(np.log(np.abs(resp)), np.unwrap(np.angle(resp)), omega)


def log_grid_margins(log_mag: NDArray[np.float64], phase_rad: NDArray[np.float64],
                     omega: NDArray[np.float64]) -> tuple[float, float, float]:
    """:func:`grid_margins` of a loop gain given as its log magnitude and unwrapped phase
    (rad) at ``omega``: a gain ``k > 0`` times the loop is ``log_mag + log k`` with the same
    phase, so a search over ``k`` unwraps the phase once."""
    ph, lm = phase_rad, log_mag
    gm = np.inf
    k = (ph + np.pi) / (2.0 * np.pi)  # integer at a phase crossover
    cross = np.flatnonzero(np.floor(k[:-1]) != np.floor(k[1:]))
    for i in cross:
        target = np.floor(max(k[i], k[i + 1]))
        f = (target - k[i]) / (k[i + 1] - k[i])
        gm = min(gm, float(-20.0 * (lm[i] + f * (lm[i + 1] - lm[i])) / np.log(10.0)))
    pm, wc = np.inf, np.nan
    cross = np.flatnonzero(np.sign(lm[:-1]) != np.sign(lm[1:]))
    for i in cross:
        f = -lm[i] / (lm[i + 1] - lm[i])
        p = ph[i] + f * (ph[i + 1] - ph[i])
        margin = float(np.degrees((p + np.pi) % (2.0 * np.pi) - np.pi) + 180.0) % 360.0
        margin = margin - 360.0 if margin > 180.0 else margin
        if margin < pm:
            pm = margin
            wc = float(np.exp(np.log(omega[i]) + f * (np.log(omega[i + 1]) - np.log(omega[i]))))
    return gm, pm, wc


@dataclass(frozen=True)
class PointDesign:
    """The PI gains of one operating point and its loop's margins (python-control)."""

    plant: LinearPlant
    kp_deg_per_in: float
    ki_deg_per_in_s: float
    gain_margin_db: float
    phase_margin_deg: float
    crossover_hz: float
    phase_crossover_hz: float
    stable: bool

    @property
    def loop_gain(self) -> ct.TransferFunction:
        """``L(s) = K(s) P(s)``."""
        return pi_tf(self.kp_deg_per_in, self.ki_deg_per_in_s) * self.plant.loop

    @property
    def meets(self) -> bool:
        return bool(self.stable and self.gain_margin_db >= GM_REQUIRED_DB
                    and self.phase_margin_deg >= PM_REQUIRED_DEG)

    def summary(self) -> dict[str, object]:
        return {"stroke_pp_in": self.plant.stroke_pp_in, "valve_deg": self.plant.valve_deg,
                "kp_deg_per_in": self.kp_deg_per_in, "ki_deg_per_in_s": self.ki_deg_per_in_s,
                "gain_margin_db": self.gain_margin_db,
                "phase_margin_deg": self.phase_margin_deg,
                "crossover_hz": self.crossover_hz,
                "phase_crossover_hz": self.phase_crossover_hz, "stable": self.stable,
                "plant": self.plant.summary()}


def margins(loop: ct.TransferFunction) -> tuple[float, float, float, float]:
    """``(gain margin dB, phase margin deg, gain crossover Hz, phase crossover Hz)`` from
    :func:`control.stability_margins`."""
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(loop)
    gm_db = float(20.0 * np.log10(gm)) if np.isfinite(gm) and gm > 0 else float("inf")
    return (gm_db, float(pm), float(wgc) / (2.0 * np.pi),
            float(wpc) / (2.0 * np.pi) if np.isfinite(wpc) else float("nan"))


def evaluate(plant: LinearPlant, kp: float, ki: float) -> PointDesign:
    """Margins and closed-loop stability of ``kp + ki / s`` on ``plant``."""
    loop = pi_tf(kp, ki) * plant.loop
    gm, pm, wc, wp = margins(loop)
    cl = ct.feedback(loop, 1)
    stable = bool(np.all(np.real(cl.poles()) < 0.0))
    return PointDesign(plant, float(kp), float(ki), gm, pm, wc, wp, stable)


def design_point(plant: LinearPlant) -> PointDesign:
    """The PI of largest ``ki`` with ``GM >= GM_DESIGN_DB`` and ``PM >= PM_DESIGN_DEG``
    (see the module docstring)."""
    omega = frequency_grid(plant)
    p = np.asarray(plant.loop(1j * omega), dtype=complex)
    k0 = 1.0 / max(abs(plant.gain_in_per_deg), 1e-12)  # unit static loop gain, deg/in
    best: tuple[float, float] | None = None
    for ti in TI_GRID_S:
        f = (1.0 + 1.0 / (1j * omega * ti)) * p
        lm, ph = np.log(np.abs(f)), np.unwrap(np.angle(f))

        def ok(kp: float, lm: NDArray[np.float64] = lm, ph: NDArray[np.float64] = ph) -> bool:
            gm, pm, _ = log_grid_margins(lm + np.log(kp), ph, omega)
            return gm >= GM_DESIGN_DB and pm >= PM_DESIGN_DEG

        lo, hi = 0.0, 100.0 * k0
        if ok(hi):
            lo = hi
        else:
            for _ in range(_BISECT):
                mid = np.sqrt(max(lo, 1e-6 * k0) * hi)
                lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        if lo > 0 and (best is None or lo / ti > best[0] / best[1]):
            best = (lo, ti)
    if best is None:
        return evaluate(plant, 0.0, 1e-6 * k0)
    return evaluate(plant, best[0], best[0] / best[1])


@dataclass(frozen=True)
class GainTable:
    """PI gains against the operating stroke (interpolated linearly in log gain)."""

    stroke_pp_in: NDArray[np.float64]
    valve_deg: NDArray[np.float64]
    kp_deg_per_in: NDArray[np.float64]
    ki_deg_per_in_s: NDArray[np.float64]

    def at(self, stroke_pp_in: float) -> tuple[float, float]:
        """``(kp, ki)`` at an operating stroke (held beyond the table's ends)."""
        s = self.stroke_pp_in
        if s.size == 1:
            return float(self.kp_deg_per_in[0]), float(self.ki_deg_per_in_s[0])
        kp = np.exp(np.interp(stroke_pp_in, s, np.log(np.maximum(self.kp_deg_per_in, 1e-300))))
        ki = np.exp(np.interp(stroke_pp_in, s, np.log(np.maximum(self.ki_deg_per_in_s, 1e-300))))
        return float(kp), float(ki)

    def rows(self) -> list[dict[str, float]]:
        return [{"stroke_pp_in": float(a), "valve_deg": float(b), "kp_deg_per_in": float(c),
                 "ki_deg_per_in_s": float(d)}
                for a, b, c, d in zip(self.stroke_pp_in, self.valve_deg, self.kp_deg_per_in,
                                      self.ki_deg_per_in_s, strict=True)]


def gain_table(points: list[PointDesign]) -> GainTable:
    """The schedule of gains of the designed points, ordered by stroke."""
    order = np.argsort([p.plant.stroke_pp_in for p in points])
    pts = [points[i] for i in order]
    return GainTable(np.array([p.plant.stroke_pp_in for p in pts]),
                     np.array([p.plant.valve_deg for p in pts]),
                     np.array([p.kp_deg_per_in for p in pts]),
                     np.array([p.ki_deg_per_in_s for p in pts]))
