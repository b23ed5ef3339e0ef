"""A machine's equations as a linear parameter-varying system in the valve coefficient.

The network's assembly (:mod:`shakerctl.model.assembly`) gives
``M q'' + C q' + K q = F0 u + F1 u' + F2 u''`` with ``C = C0 + c Cv`` and ``F1 = F10 + c F1v``
affine in the valve coefficient ``c`` (``u`` is the crank displacement).  With
``D2 = M^-1 F2`` (no ``c`` in it) and ``y = q - D2 u`` the input's second derivative
cancels; states ``[y, v = y']``, inputs ``[u, u']``::

    y' = v
    M v' = -K y - C(t) v + (F0 - K D2) u + (F1(t) - C(t) D2) u'

No state depends on ``c``, so the realisation is exact for a valve coefficient that moves in
time, ``c = c(t)``: ``A = A0 + c A1``, ``B = B0 + c B1``.  Every body follows from
``x = T (y + D2 u) + e u``; the beam's displacement is ``out . state + feed u``.

Free drift.  A body with no spring to ground (the variable machine's housing and slide,
Kramer (1967) Fig. 14) gives displacement directions ``z`` with ``K z = 0``: their positions
are pure integrals of the velocities and act on nothing (``K y`` does not see them).  When the
beam does not see them either (``T_beam z = 0``) they are dropped: with ``W`` an orthonormal
basis of the range of ``K`` the position states are ``a = W' y`` (``y = W a`` up to the
drift) and ``K y = K W a``.  The reduced system has the same beam response without the
drift's poles at ``s = 0`` (unobservable from the beam), so the steady map and the integration
see only the modes that move the beam.  When the beam does see a free direction the positions
are kept whole (the steady map, at ``w > 0``, is unaffected by a pole at ``s = 0``).

The same realisation serves the stroke envelope (:mod:`.envelope`, the optimiser's model) and
the verification simulation (:mod:`.simulate`); :mod:`.maxwell` adds the fluid compliance's
force state to it.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 12 and 14-15 (this assembly for the thesis's variable machine).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shakerctl.errors import InputError
from shakerctl.model.assembly import Assembly
from shakerctl.model.machine import NetworkMachine
from shakerctl.model.network import GROUND, Network, ValveDashpot
from shakerctl.model.scenario import Scenario

Arr = NDArray[np.float64]

_NULL_RTOL = 1e-10  #: an eigenvalue of K below this times the largest is a free direction


@dataclass(frozen=True)
class Realisation:
    """``x' = A(p) x + B(p) [u, u']`` with ``A = a0 + p a1``, ``B = b0 + p b1``.

    ``p`` is the valve coefficient ``c`` (lb-s/in), or ``1 / c`` when ``inverse`` (the
    fluid compliance's Maxwell realisation, :mod:`.maxwell`).  The beam's displacement is
    ``out . x + feed u``; ``vrel_out . x + vrel_du u'`` is the relative velocity across the
    valve dashpot (the first, ``x_a' - x_b'`` of its ends).

    ``positions`` (``(n_q, n_a)``) maps the position states back to ``y`` (up to the dropped
    drift); ``d2`` is ``M^-1 F2``: ``q = positions a + d2 u`` and ``q' = v + d2 u'``.
    """

    a0: Arr
    a1: Arr
    b0: Arr  #: (n, 2): columns u and u'
    b1: Arr
    out: Arr
    feed: float
    vrel_out: Arr
    vrel_du: float
    positions: Arr
    d2: Arr
    crank_throw_in: float
    inverse: bool = False

    @property
    def n_states(self) -> int:
        return int(self.a0.shape[0])

    @property
    def n_positions(self) -> int:
        return int(self.positions.shape[1])

    def parameter(self, damping_lb_s_in: NDArray[np.float64]) -> NDArray[np.float64]:
        """``p``: the valve coefficient, or its inverse."""
        c = np.asarray(damping_lb_s_in, dtype=float)
        return np.asarray(1.0 / c) if self.inverse else c

    def matrices(self, damping_lb_s_in: NDArray[np.float64]) -> tuple[Arr, Arr]:
        """``A`` (``(..., n, n)``) and ``B`` (``(..., n, 2)``) at the valve coefficients."""
        p = self.parameter(damping_lb_s_in)
        return (self.a0 + p[..., None, None] * self.a1,
                self.b0 + p[..., None, None] * self.b1)

    def coordinates(self, x: Arr, u: Arr, du: Arr) -> tuple[Arr, Arr]:
        """``q`` and ``q'`` (``(n_q, ...)``) of states ``x`` (``(n, ...)``) and the crank's
        ``u``, ``u'`` (the dropped drift set to zero)."""
        na = self.n_positions
        nq = self.positions.shape[0]
        q = self.positions @ x[:na] + np.multiply.outer(self.d2, u)
        qd = x[na:na + nq] + np.multiply.outer(self.d2, du)
        return q, qd


def valved_machine(scenario: Scenario, name: str | None = None) -> str:
    """The scenario's machine the schedule turns the valve of.

    ``name`` if given (an :class:`InputError` when the scenario has no such machine or it has
    no valve dashpot); else the thesis's machine with a valve when the scenario has one, else
    its only machine with a valve (an :class:`InputError` listing them when there are several,
    or naming the machines when none has a valve).
    """
    names = scenario.machine_names
    valved = [n for n in names if scenario.machine(n).has_valve]
    src = str(scenario.source)
    if name is not None:
        if name not in names:
            raise InputError(f"--machine: the scenario has no machine {name!r} (it has: "
                             f"{', '.join(names)})", path=src)
        if name not in valved:
            raise InputError(f"--machine: machine {name!r} has no valve dashpot, so it has no "
                             "valve to schedule (machines with a valve: "
                             f"{', '.join(valved) or 'none'})", path=src)
        return name
    thesis = [n for n in valved if n in scenario.thesis]
    if len(thesis) == 1:
        return thesis[0]
    if len(valved) == 1:
        return valved[0]
    if not valved:
        raise InputError(f"no machine of the scenario has a valve dashpot, so none has a valve "
                         f"to schedule (machines: {', '.join(names)})", path=src)
    raise InputError(f"the scenario has several machines with a valve ({', '.join(valved)}); "
                     "choose one with --machine NAME", path=src)


def configuration(machine: NetworkMachine, spring_lb_in: float, added_weight_lb: float
                  ) -> tuple[Network, Assembly]:
    """The network and the assembly of one test configuration of ``machine``."""
    cfg = machine.plant(spring_lb_in, added_weight_lb)
    return cfg.network, cfg.assembly()


def valve_incidence(net: Network, asm: Assembly) -> list[tuple[Arr, float]]:
    """Every valve dashpot's ``(g, g_u)``: ``x_a - x_b = g . q + g_u u`` across its ends.

    Its stamp per unit coefficient is ``g g'`` in ``C`` and ``-g g_u`` in ``F1``.
    """
    out: list[tuple[Arr, float]] = []
    zero = np.zeros(asm.n)
    for el in net.elements:
        if isinstance(el, ValveDashpot):
            ta = zero if el.a == GROUND else asm.t[asm.index(el.a)]
            tb = zero if el.b == GROUND else asm.t[asm.index(el.b)]
            ea = 0.0 if el.a == GROUND else float(asm.e[asm.index(el.a)])
            eb = 0.0 if el.b == GROUND else float(asm.e[asm.index(el.b)])
            out.append((np.asarray(ta - tb, dtype=float), ea - eb))
    return out


@dataclass(frozen=True)
class Reduced:
    """The pieces every realisation of one configuration shares (see the module docstring):
    ``M^-1``, ``D2``, the position basis, the beam's row and feed-through."""

    minv: Arr
    d2: Arr
    positions: Arr  #: (n_q, n_a): ``y = positions a`` (up to the dropped drift)
    out_y: Arr  #: the beam's row on the position states
    feed: float


def reduce(asm: Assembly, beam: str) -> Reduced:
    """``M^-1``, ``D2 = M^-1 F2`` and the position states that the beam and ``K`` see."""
    minv = np.linalg.inv(asm.m)
    d2 = minv @ asm.f2
    row = asm.t[asm.index(beam)]
    feed = float(row @ d2 + asm.e[asm.index(beam)])
    k = 0.5 * (asm.k + asm.k.T)
    lam, vec = np.linalg.eigh(k)
    scale = float(np.max(np.abs(lam))) if lam.size else 0.0
    free = np.abs(lam) <= _NULL_RTOL * max(scale, 1e-300)
    positions = np.eye(asm.n)
    if np.any(free):
        z = vec[:, free]
        if float(np.linalg.norm(row @ z)) <= 1e-9 * max(float(np.linalg.norm(row)), 1e-300):
            positions = vec[:, ~free]
    return Reduced(np.asarray(minv, dtype=float), np.asarray(d2, dtype=float), positions,
                   np.asarray(row @ positions, dtype=float), feed)


def lpv_realisation(net: Network, asm: Assembly) -> Realisation:
    """The realisation of the module docstring, affine in the valve coefficient.

    Parameters
    ----------
    net
        the machine's network (its beam body, its valve dashpots).
    asm
        the assembly of one test configuration of ``net``.

    Returns
    -------
    Realisation
        states ``[a, v]`` (``a``: the position states, ``v = y'``), inputs ``u``, ``u'``.

    References
    ----------
    Kramer (1967), Eq. 14-15 (the thesis's variable machine).
    """
    red = reduce(asm, net.beam)
    minv, d2, pos = red.minv, red.d2, red.positions
    n, na = asm.n, pos.shape[1]
    ns = na + n

    def system(c: Arr, f1: Arr) -> tuple[Arr, Arr]:
        a = np.zeros((ns, ns))
        a[:na, na:] = pos.T
        a[na:, :na] = -minv @ asm.k @ pos
        a[na:, na:] = -minv @ c
        b = np.zeros((ns, 2))
        b[na:, 0] = minv @ (asm.f0 - asm.k @ d2)
        b[na:, 1] = minv @ (f1 - c @ d2)
        return a, b

    a0, b0 = system(asm.c, asm.f1)
    a_1, b_1 = system(asm.c + asm.c_valve, asm.f1 + asm.f1_valve)
    a1, b1 = a_1 - a0, b_1 - b0
    b1[:, 0] = 0.0  # the u column does not see the valve (exact; removes round-off)
    a1[:na] = 0.0
    a1[na:, :na] = 0.0
    inc = valve_incidence(net, asm)
    g, g_u = inc[0] if inc else (np.zeros(n), 0.0)
    vrel_out = np.r_[np.zeros(na), g]
    return Realisation(a0, a1, b0, b1, np.r_[red.out_y, np.zeros(n)], red.feed, vrel_out,
                       float(g @ d2 + g_u), pos, d2, asm.crank_throw_in)


def decay_s(real: Realisation, damping_lb_s_in: float, decay: float = 1e-3) -> float:
    """Time for the slowest decaying mode at ``damping_lb_s_in`` to fall by ``decay`` (s)."""
    a, _ = real.matrices(np.asarray(damping_lb_s_in, dtype=float))
    poles = np.linalg.eigvals(a)
    damped = -poles.real[poles.real < -1e-9]
    sigma = float(np.min(damped)) if damped.size else 0.05
    return float(np.log(1.0 / decay) / sigma)
