"""The stroke envelope with fluid compliance: a Maxwell element in place of the valve's dashpot.

:class:`shakerctl.effects.fluid_compliance.FluidCompliance` puts a hydraulic spring ``k_h``
(its ``hydraulic_stiffness_lb_in``) in series with the valve's dashpot ``C`` (a Maxwell
element).  Derived from the network: the valve dashpot joins bodies ``a`` and ``b``, and
``x_a - x_b = g . q + g_u u`` (its incidence, :func:`.realisation.valve_incidence`).  The
force ``F = k_h s`` through the series pair takes the dashpot's place in the equations of
motion (``C v_rel`` with ``v_rel = x_a' - x_b'``), and the spring's deflection obeys
``s' = v_rel - F / C``.  On the states of the generic realisation (:mod:`.realisation`,
``y = q - D2 u``, ``v = y'``, so ``q' = v + D2 u'``) one state ``F`` per valve dashpot is
added::

    M v' = -K y - C0 v - g F + (F0 - K D2) u + (F10 - C0 D2) u'
    F'   = k_h (g . v + (g . D2 + g_u) u') - (k_h / C) F

(``C0``, ``F10``: without the valve).  No state contains ``C``, so a moving valve is exact:
``A(C) = A0 + (1/C) A1`` and ``B`` does not depend on ``C``.  For a constant ``C`` its steady
state is the network's with the dashpot replaced by the impedance ``Z = C k_h / (k_h + jw C)``
(:meth:`FluidCompliance.impedance`, checked in the tests); ``k_h -> inf`` gives the
realisation without the effect.

Planning on it (measured, 0.3 -> 1.2 in in 4 s at 408 cpm, k_h = 800 lb/in): ``2 |X|`` at
the knots misreads the gauge's per-revolution ``max - min`` by up to 0.013 in while the stroke
ramps (peak and trough straddle a point up to a quarter revolution off the middle; a slow drift
of the beam's mean enters ``|X|``), which cost the SCP more than the naive program's lag.  So
this model predicts the revolution ``max - min`` itself (:func:`.envelope.predict` with
``revolution``), on 8 envelope steps per half revolution: 0.3e-4 in rms against the extended
simulation (1.2e-3 in max with 4 steps).  Only with knots half a revolution apart (ramps up to
:data:`.core.MAX_KNOTS` half revolutions); on longer ramps (coarser knots) it falls back to
``2 |X|`` (0.3 -> 1.2 in in 25 s at 535 cpm: rms_error_rel 6.8e-4, naive program 2.7e-4: both
well inside the target).

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 12 and 14-15.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from shakerctl.analyses.schedule.envelope import LpvEnvelope
from shakerctl.analyses.schedule.realisation import (
    Realisation,
    lpv_realisation,
    reduce,
    valve_incidence,
)
from shakerctl.effects.fluid_compliance import FluidCompliance
from shakerctl.model.assembly import Assembly
from shakerctl.model.network import Network

#: envelope steps per half revolution and the gauge's reading when planning on it (above)
MAXWELL_SUBSTEPS = 8


def maxwell_realisation(net: Network, asm: Assembly, hydraulic_stiffness_lb_in: float
                        ) -> Realisation:
    """The generic realisation with a Maxwell force state per valve dashpot.

    Parameters
    ----------
    net, asm
        the machine's network and one configuration's assembly.
    hydraulic_stiffness_lb_in
        the fluid compliance's spring ``k_h`` (lb/in), in series with every valve dashpot.

    Returns
    -------
    Realisation
        states ``[a, v, F]``, ``A = A0 + (1/C) A1``, ``B`` constant (``inverse``).
    """
    k_h = float(hydraulic_stiffness_lb_in)
    if not (k_h > 0.0 and math.isfinite(k_h)):
        raise ValueError(f"hydraulic stiffness must be positive and finite, got {k_h!r}")
    inc = valve_incidence(net, asm)
    if not inc:
        raise ValueError("the network has no valve dashpot to put the fluid compliance on")
    red = reduce(asm, net.beam)
    minv, d2, pos = red.minv, red.d2, red.positions
    n, na, nf = asm.n, pos.shape[1], len(inc)
    ns = na + n + nf
    a0 = np.zeros((ns, ns))
    a0[:na, na:na + n] = pos.T
    a0[na:na + n, :na] = -minv @ asm.k @ pos
    a0[na:na + n, na:na + n] = -minv @ asm.c
    b0 = np.zeros((ns, 2))
    b0[na:na + n, 0] = minv @ (asm.f0 - asm.k @ d2)
    b0[na:na + n, 1] = minv @ (asm.f1 - asm.c @ d2)
    a1 = np.zeros((ns, ns))
    for i, (g, g_u) in enumerate(inc):
        f = na + n + i
        a0[na:na + n, f] = -minv @ g
        a0[f, na:na + n] = k_h * g
        b0[f, 1] = k_h * float(g @ d2 + g_u)
        a1[f, f] = -k_h
    base = lpv_realisation(net, asm)
    return Realisation(a0, a1, b0, np.zeros((ns, 2)), np.r_[base.out, np.zeros(nf)],
                       base.feed, np.r_[base.vrel_out, np.zeros(nf)], base.vrel_du, pos, d2,
                       asm.crank_throw_in, inverse=True)


def maxwell_effect(effect: Any) -> FluidCompliance | None:
    """The fluid compliance among the effects (planned on as a Maxwell element), else None."""
    if isinstance(effect, FluidCompliance):
        effs: Sequence[Any] = (effect,)
    else:
        effs = effect if isinstance(effect, Sequence) else ()
    return next((e for e in effs if isinstance(e, FluidCompliance) and not e.is_off()), None)


def planning_model(net: Network, asm: Assembly, omega_rad_s: float, effect: Any
                   ) -> LpvEnvelope:
    """Envelope model to plan on: the Maxwell realisation for a fluid compliance (the gauge's
    revolution stroke on :data:`MAXWELL_SUBSTEPS` steps a half revolution), else the network's
    realisation (:func:`.realisation.lpv_realisation`)."""
    fc = maxwell_effect(effect)
    if fc is None:
        return LpvEnvelope(lpv_realisation(net, asm), float(omega_rad_s))
    return LpvEnvelope(maxwell_realisation(net, asm, fc.hydraulic_stiffness_lb_in),
                       float(omega_rad_s), substeps_per_half_cycle=MAXWELL_SUBSTEPS,
                       revolution_stroke=True)
