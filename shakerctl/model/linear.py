"""The shared linear model: python-control state space and its closed-form frequency response.

Input is the crank displacement ``u(t) = x_boom - x_housing`` (``u = R sin(wt)`` for a
sinusoidal crank, Kramer (1967) Eq. 1); the crank is a rigid displacement constraint between
the housing M1 and the boom or slide M2.  Outputs include the beam (clamp) displacement.

Constant machine, Kramer (1967) Eq. 6 with beam damping ``c_b`` added::

    (M1 + M2) x2'' + c_b x2' + K x2 = M1 u''

Variable machine, Kramer (1967) Eq. 14-15 with beam damping added::

    (M1 + M2) x2'' + C (x2' - x3') = M1 u''
    M3 x3'' + C (x3' - x2') + c_b x3' + K x3 = 0

State-space realisation (no derivative of ``u`` enters): with ``Mt = M1 + M2`` and the
momentum-like coordinate ``z = Mt x2 - M1 u = M1 x1 + M2 x2``,

* constant: states ``[z, p]`` with ``p = z' + c_b x2``: ``z' = p - c_b x2``, ``p' = -K x2``;
* variable: states ``[z, x3, y]`` with ``y = M3 x3' + c_b x3 - C (x2 - x3)``:
  ``z' = -C (x2 - x3)``, ``x3' = (y - c_b x3 + C (x2 - x3)) / M3``, ``y' = -K x3``,

and ``x2 = (z + M1 u) / Mt`` in both.  The variable realisation sets the conserved quantity
``z' + C (x2 - x3)`` (a free drift of the floating boom along the damper) to zero; it cannot
be excited from ``u`` and does not change any steady state.

Beam acceleration is not a proper output of a displacement input (the transfer function
from ``u`` to ``x''`` is improper): in the frequency domain it is ``-w^2 X`` (Kramer (1967)
Eq. 4 and 11); in the time domain :func:`beam_acceleration` evaluates it from the equations
of motion with the known ``u'`` and ``u''``.
"""

from __future__ import annotations

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.model.assembly import Polynomials, assemble, body_polynomials
from shakerctl.model.params import Plant


def frf_constant(omega: ArrayLike, m1: ArrayLike, m2: ArrayLike, k: ArrayLike,
                 c_beam: ArrayLike = 0.0) -> NDArray[np.complex128]:
    """Beam displacement per unit crank displacement, constant machine (broadcasts).

    ``H(jw) = M1 (jw)^2 / ((M1 + M2)(jw)^2 + c_b jw + K)``; Kramer (1967) Eq. 3 and 8.
    At undamped resonance the result is ``inf``.
    """
    s = 1j * np.asarray(omega, dtype=float)
    m1_, m2_, k_, cb_ = (np.asarray(v, dtype=float) for v in (m1, m2, k, c_beam))
    den = (m1_ + m2_) * s**2 + cb_ * s + k_
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(m1_ * s**2 / den)


def frf_variable(omega: ArrayLike, m1: ArrayLike, m2: ArrayLike, m3: ArrayLike, k: ArrayLike,
                 damping_lb_s_in: ArrayLike, c_beam: ArrayLike = 0.0) -> NDArray[np.complex128]:
    """Beam displacement per unit crank displacement, variable machine (broadcasts).

    ``H = M1 C s^2 / ((Mt s + C)(M3 s^2 + (C + c_b) s + K) - C^2 s)``, ``s = jw``,
    ``Mt = M1 + M2``: the steady-state solution of Kramer (1967) Eq. 14-15 (equal to the
    mobility result, Eq. 10).  ``C -> 0`` gives no stroke; ``C -> inf`` the rigid boom
    ``M1 s^2 / ((Mt + M3) s^2 + c_b s + K)``.
    """
    s = 1j * np.asarray(omega, dtype=float)
    c = np.asarray(damping_lb_s_in, dtype=float)
    m1_, m2_, m3_, k_, cb_ = (np.asarray(v, dtype=float) for v in (m1, m2, m3, k, c_beam))
    mt = m1_ + m2_
    den = (mt * s + c) * (m3_ * s**2 + (c + cb_) * s + k_) - c**2 * s
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(m1_ * c * s**2 / den)


def beam_response(plant: Plant) -> Polynomials:
    """The beam's displacement per unit crank displacement of one configuration, derived
    from its network (:attr:`shakerctl.model.params.Plant.network`) as a ratio of
    polynomials in ``s`` and the valve's damping coefficient
    (:func:`shakerctl.model.assembly.body_polynomials`)."""
    net = plant.network
    return body_polynomials(assemble(net, plant.k), net.beam)


def plant_frf(plant: Plant, omega: ArrayLike,
              damping_lb_s_in: ArrayLike | None = None) -> NDArray[np.complex128]:
    """Beam FRF of one plant on a grid of frequencies (and, variable machine, damping),
    from its network (:func:`beam_response`; equal to Kramer (1967) Eq. 3/8 and to the
    steady state of Eq. 14-15, :func:`frf_constant` and :func:`frf_variable`)."""
    if plant.m3 is not None and damping_lb_s_in is None:
        raise ValueError("the variable machine needs a damping coefficient")
    return beam_response(plant)(omega, 0.0 if damping_lb_s_in is None else damping_lb_s_in)


def stroke_pp_in(h: ArrayLike, crank_throw_in: float) -> NDArray[np.float64]:
    """Peak-to-peak beam stroke for a sinusoidal crank of throw R: ``2 R |H|``."""
    return 2.0 * crank_throw_in * np.abs(np.asarray(h))


def accel_0p_in_s2(h: ArrayLike, omega: ArrayLike, crank_throw_in: float) -> NDArray[np.float64]:
    """Zero-to-peak beam acceleration: ``w^2 R |H|`` (Kramer (1967) Eq. 4, 11)."""
    return np.asarray(omega, dtype=float) ** 2 * crank_throw_in * np.abs(np.asarray(h))


def statespace(plant: Plant, damping_lb_s_in: float | None = None) -> control.StateSpace:
    """The python-control model of one configuration (input ``u``, crank displacement, in).

    Outputs: constant ``['x_beam', 'x_housing']``; variable
    ``['x_beam', 'x_slide', 'x_housing', 'x_piston']`` (``x_piston = x2 - x3``, the
    cylinder's extension).  ``x_beam`` is the clamp displacement in both.
    """
    m1, m2, k, cb = plant.m1, plant.m2, plant.k, plant.c_beam
    mt = m1 + m2
    if plant.m3 is None:
        # x2 = z/Mt + (M1/Mt) u
        a = np.array([[-cb / mt, 1.0], [-k / mt, 0.0]])
        b = np.array([[-cb * m1 / mt], [-k * m1 / mt]])
        c = np.array([[1.0 / mt, 0.0], [1.0 / mt, 0.0]])
        d = np.array([[m1 / mt], [m1 / mt - 1.0]])
        return control.ss(a, b, c, d, inputs=["u"], outputs=["x_beam", "x_housing"],
                          states=["z", "p"], name="constant")
    if damping_lb_s_in is None:
        raise ValueError("the variable machine needs a damping coefficient")
    cc = float(damping_lb_s_in)
    m3 = plant.m3
    a = np.array([
        [-cc / mt, cc, 0.0],
        [cc / (mt * m3), -(cb + cc) / m3, 1.0 / m3],
        [0.0, -k, 0.0],
    ])
    b = np.array([[-cc * m1 / mt], [cc * m1 / (mt * m3)], [0.0]])
    c = np.array([
        [0.0, 1.0, 0.0],
        [1.0 / mt, 0.0, 0.0],
        [1.0 / mt, 0.0, 0.0],
        [1.0 / mt, -1.0, 0.0],
    ])
    d = np.array([[0.0], [m1 / mt], [m1 / mt - 1.0], [m1 / mt]])
    return control.ss(a, b, c, d, inputs=["u"],
                      outputs=["x_beam", "x_slide", "x_housing", "x_piston"],
                      states=["z", "x3", "y"], name="variable")


def beam_acceleration(plant: Plant, x: NDArray[np.float64], u: ArrayLike, udot: ArrayLike,
                      uddot: ArrayLike,
                      damping_lb_s_in: float | None = None) -> NDArray[np.float64]:
    """Beam acceleration in the time domain from the equations of motion.

    ``x`` is the state trajectory of :func:`statespace` (shape ``(n_states, n_t)``) and
    ``u, u', u''`` the crank displacement and its derivatives at the same instants.

    Constant: ``x2'' = (M1 u'' - c_b x2' - K x2) / Mt`` (Kramer (1967) Eq. 6).
    Variable: ``x3'' = (C (x2' - x3') - c_b x3' - K x3) / M3`` (Eq. 13), with
    ``x2' = (z' + M1 u') / Mt`` and ``z' = -C (x2 - x3)``.
    """
    m1, m2, k, cb = plant.m1, plant.m2, plant.k, plant.c_beam
    mt = m1 + m2
    u = np.asarray(u, dtype=float)
    udot = np.asarray(udot, dtype=float)
    uddot = np.asarray(uddot, dtype=float)
    if plant.m3 is None:
        z, p = x[0], x[1]
        x2 = (z + m1 * u) / mt
        zdot = p - cb * x2
        x2dot = (zdot + m1 * udot) / mt
        return np.asarray((m1 * uddot - cb * x2dot - k * x2) / mt)
    if damping_lb_s_in is None:
        raise ValueError("the variable machine needs a damping coefficient")
    cc = float(damping_lb_s_in)
    m3 = plant.m3
    z, x3, y = x[0], x[1], x[2]
    x2 = (z + m1 * u) / mt
    zdot = -cc * (x2 - x3)
    x2dot = (zdot + m1 * udot) / mt
    x3dot = (y - cb * x3 + cc * (x2 - x3)) / m3
    return np.asarray((cc * (x2dot - x3dot) - cb * x3dot - k * x3) / m3)
