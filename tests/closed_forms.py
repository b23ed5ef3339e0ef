"""The thesis's closed forms: the references the network-derived models are tested against.

Constant machine, Kramer (1967) Eq. 3 and 8 (beam damping ``c_b`` added)::

    H(jw) = M1 (jw)^2 / ((M1 + M2)(jw)^2 + c_b jw + K)

Variable machine, the steady state of Eq. 14-15 (equal to the mobility result, Eq. 10)::

    H = M1 C s^2 / ((Mt s + C)(M3 s^2 + (C + c_b) s + K) - C^2 s),   s = jw,  Mt = M1 + M2

``C -> 0`` gives no stroke; ``C -> inf`` the rigid boom ``M1 s^2 / ((Mt + M3) s^2 + c_b s + K)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


def frf_constant(omega: ArrayLike, m1: ArrayLike, m2: ArrayLike, k: ArrayLike,
                 c_beam: ArrayLike = 0.0) -> NDArray[np.complex128]:
    """Beam displacement per unit crank displacement, constant machine (broadcasts)."""
    s = 1j * np.asarray(omega, dtype=float)
    m1_, m2_, k_, cb_ = (np.asarray(v, dtype=float) for v in (m1, m2, k, c_beam))
    den = (m1_ + m2_) * s**2 + cb_ * s + k_
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(m1_ * s**2 / den)


def frf_variable(omega: ArrayLike, m1: ArrayLike, m2: ArrayLike, m3: ArrayLike, k: ArrayLike,
                 damping_lb_s_in: ArrayLike, c_beam: ArrayLike = 0.0) -> NDArray[np.complex128]:
    """Beam displacement per unit crank displacement, variable machine (broadcasts)."""
    s = 1j * np.asarray(omega, dtype=float)
    c = np.asarray(damping_lb_s_in, dtype=float)
    m1_, m2_, m3_, k_, cb_ = (np.asarray(v, dtype=float) for v in (m1, m2, m3, k, c_beam))
    mt = m1_ + m2_
    den = (mt * s + c) * (m3_ * s**2 + (c + cb_) * s + k_) - c**2 * s
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(m1_ * c * s**2 / den)


@dataclass(frozen=True)
class Lumped:
    """The thesis's lumped parameters of one configuration of its two machines: M1, M2, M3
    (None for the constant machine), the beam spring and the beam's structural damping
    ``c_b = 2 zeta sqrt(K (M1 + M2 [+ M3]))``, the added weight in the beam's mass (Kramer
    (1967) Fig. 11 and 14)."""

    m1: float
    m2: float
    m3: float | None
    k: float
    c_beam: float
    crank_throw_in: float


def lumped(config: Any) -> Lumped:
    """:class:`Lumped` of a configuration of the thesis's machines, read from its bodies in the
    thesis's order (housing, then boom, or slide and rod) and its beam damping ratio: the
    closed forms' inputs, computed here apart from the network's assembly."""
    from shakerctl.model.machine import beam_damping_element
    from shakerctl.model.params import added_mass_lb_s2_in

    w = added_mass_lb_s2_in(config.added_weight_lb)
    m = [b.mass_lb_s2_in + (w if b.carries_added_weight else 0.0) for b in config.network.bodies]
    el = beam_damping_element(config.network)
    zeta = 0.0 if el is None else el.damping_ratio
    c_beam = 2.0 * zeta * math.sqrt(config.k * sum(m))
    return Lumped(m[0], m[1], m[2] if len(m) > 2 else None, config.k, c_beam,
                  config.crank_throw_in)
