"""The loop's plant: valve angle -> measured beam stroke, linearised about an operating point.

Stroke envelope (:mod:`shakerctl.analyses.schedule.envelope`).  The machine's complex
amplitude obeys ``Q' = M(p) Q + b(p)`` with ``M = A(p) - jw I``, ``b = B(p) [R, jwR]``,
``A = a0 + p a1``, ``b = bu0 + p bu1`` (``p`` the valve coefficient ``C`` or ``1 / C``), and the
stroke is ``s = 2 |X|``, ``X = out . Q + feed R``.  About the steady state ``Q0`` of an angle
``theta0`` a small valve motion ``d theta`` gives, exactly to first order::

    dQ' = M0 dQ + g d theta,      g = (a1 Q0 + bu1) (dp / dC) (dC / d theta)
    ds  = 2 Re(conj(u0) out . dQ), u0 = X0 / |X0|

(``dC / d theta`` the slope of the valve law, :func:`shakerctl.model.valve.damping_lb_s_in`).
In the modes of ``M0`` (``M0 = V diag(lambda) V^-1``) each mode adds the real second-order
term ``r / (s - lambda) + conj(r) / (s - conj(lambda))`` with residue
``r_i = (conj(u0) out V)_i (V^-1 g)_i`` (times 2 on the real part).  The dominant poles are the
slow ones, ``|lambda| < w / 2``: the beam mode near the crank frequency appears at
``lambda - jw``, a slow pole or a slow beat.  The fast ones (a mode's image near ``-2jw``, the
double-frequency ripple the detector removes) are residualised: their steady gain is kept as a
static term, so the reduced model's steady gain is the steady map's slope exactly,
``d(2R|H(jw, C(theta))|) / d theta``.

Measurement and actuation, both documented here and in the result's ``controller`` notes:

* the stroke is measured on the beam (displacement transducer, or an accelerometer integrated
  twice) as ``max - min`` over the last crank revolution (a lag of about half a revolution,
  modelled as a dead time ``T / 2``) and smoothed by the envelope detector, a first-order
  low-pass of time constant :data:`DETECTOR_REVOLUTIONS` revolutions;
* the controller runs every half revolution ``h`` and the valve moves linearly to each new
  command over the next interval (a dead time ``h``), at most at the slew limit.

The dead times (``T / 2 + h``) enter the loop's model as a Pade approximant of order
:data:`PADE_ORDER`.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 10 and 14-15.
python-control developers. python-control: ``TransferFunction``, ``pade``, ``step_response``.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.schedule.envelope import LpvEnvelope, damping_and_slope
from shakerctl.model.params import ValveParams

DETECTOR_REVOLUTIONS = 1.0  #: the envelope detector's time constant, crank revolutions
PADE_ORDER = 2  #: order of the Pade approximant of the measurement and actuation dead time
FAST_FACTOR = 20.0  #: a mode is kept when ``|lambda| < FAST_FACTOR * w``, else residualised


@dataclass(frozen=True)
class LinearPlant:
    """The linearised plant at one operating point (valve angle ``valve_deg``).

    ``envelope`` is the reduced stroke envelope, d(stroke)/d(angle) (in per deg) with the
    dominant poles; ``loop`` adds the detector's lag and the dead times (the plant the
    controller sees).  ``poles_rad_s`` are the dominant poles of ``A(C) - jwI``.
    """

    valve_deg: float
    damping_lb_s_in: float
    stroke_pp_in: float
    gain_in_per_deg: float  #: steady slope d(stroke)/d(angle), in/deg
    poles_rad_s: tuple[complex, ...]
    envelope: ct.TransferFunction
    loop: ct.TransferFunction
    detector_tau_s: float
    dead_time_s: float

    def summary(self) -> dict[str, object]:
        return {"valve_deg": self.valve_deg, "damping_lb_s_in": self.damping_lb_s_in,
                "stroke_pp_in": self.stroke_pp_in, "gain_in_per_deg": self.gain_in_per_deg,
                "dominant_poles_rad_s": [[p.real, p.imag] for p in self.poles_rad_s]}


def _modal_terms(env: LpvEnvelope, valve: ValveParams, valve_deg: float
                 ) -> tuple[NDArray[np.complex128], NDArray[np.complex128], float, float, float]:
    """Envelope poles, their residues on d(stroke)/d(angle), the stroke, ``C`` and the slope."""
    c, dc = damping_and_slope(np.array([valve_deg]), valve)
    c0, dc0 = float(c[0]), float(dc[0])
    real = env.real
    q0 = env.steady(np.array([c0]))[0]
    x0 = complex(env.beam(q0))
    u0 = x0 / max(abs(x0), 1e-300)
    dp_dc = -1.0 / c0**2 if real.inverse else 1.0
    bu1 = real.b1 @ env.u_env
    g = (real.a1 @ q0 + bu1) * dp_dc * dc0
    a, _ = env.matrices(np.array([c0]))
    m0 = a[0] - 1j * env.omega * np.eye(env.n_states)
    lam, vec = np.linalg.eig(m0)
    beta = np.linalg.solve(vec, g)
    gamma = np.conj(u0) * (real.out @ vec)
    return lam, gamma * beta, 2.0 * abs(x0), c0, dc0


def _pair(r: complex, lam: complex) -> ct.TransferFunction:
    """``r / (s - lam) + conj(r) / (s - conj(lam))``, real coefficients."""
    num = [2.0 * r.real, -2.0 * (r * np.conj(lam)).real]
    den = [1.0, -2.0 * lam.real, abs(lam) ** 2]
    return ct.tf(num, den)


def _clean(tf: ct.TransferFunction) -> ct.TransferFunction:
    """``tf`` with its numerator's round-off leading coefficients (below 1e-12 of the largest)
    removed."""
    num = np.asarray(tf.num[0][0], dtype=float)
    den = np.asarray(tf.den[0][0], dtype=float)
    big = float(np.max(np.abs(num))) if num.size else 0.0
    keep = np.flatnonzero(np.abs(num) > 1e-12 * big)
    num = num[keep[0]:] if keep.size else np.zeros(1)
    return ct.tf(num, den)


def envelope_tf(env: LpvEnvelope, valve: ValveParams, valve_deg: float
                ) -> tuple[ct.TransferFunction, tuple[complex, ...], float, float, float]:
    """Reduced d(stroke)/d(angle) at ``valve_deg``: dominant modes plus the fast ones' static gain.

    Returns ``(tf, dominant poles, stroke_pp_in, C, steady slope in/deg)``.
    """
    lam, res, stroke, c0, _ = _modal_terms(env, valve, valve_deg)
    slow = np.abs(lam) < FAST_FACTOR * env.omega
    static = float(np.sum((-2.0 * res[~slow] / lam[~slow]).real))
    tf = ct.tf([static], [1.0])
    for r, p in zip(res[slow], lam[slow], strict=True):
        tf = tf + _pair(complex(r), complex(p))
    gain = float(np.sum((-2.0 * res / lam).real))
    order = np.argsort(np.abs(lam[slow].real))  # dominant (slowest decaying) first
    return _clean(tf), tuple(complex(p) for p in lam[slow][order]), stroke, c0, gain


def linearise(env: LpvEnvelope, valve: ValveParams, valve_deg: float,
              interval_s: float) -> LinearPlant:
    """The plant of the loop at ``valve_deg`` (see the module docstring).

    Parameters
    ----------
    env
        the envelope model the schedule plans on (:func:`.schedule.maxwell.planning_model`).
    valve
        the valve law.
    valve_deg
        the operating point's angle, deg.
    interval_s
        the controller's interval ``h`` (half a revolution), s.

    References
    ----------
    Kramer (1967), Eq. 10 and 14-15; python-control ``pade``.
    """
    tf, poles, stroke, c0, gain = envelope_tf(env, valve, valve_deg)
    period = 2.0 * np.pi / env.omega
    tau = DETECTOR_REVOLUTIONS * period
    dead = 0.5 * period + interval_s
    num, den = ct.pade(dead, PADE_ORDER)
    loop = _clean(tf * ct.tf([1.0], [tau, 1.0]) * ct.tf(num, den))
    return LinearPlant(float(valve_deg), c0, stroke, gain, poles, tf, loop, tau, dead)
