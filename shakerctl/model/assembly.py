"""From a network to its equations: ``M q'' + C q' + K q = F0 u + F1 u' + F2 u''``.

The crank link ``x_b - x_a = u`` removes one coordinate: ``x = T q + e u`` with ``q`` the
displacements of every body but ``b``, ``T`` the map from them to every body (``b`` moves with
``a``) and ``e`` the unit vector of ``b``.  Projecting the bodies' equations onto ``T`` (the
crank's constraint force does no virtual work) gives::

    M = T' Mb T,  C = T' Cb T,  K = T' Kb T,
    F0 = -T' Kb e,  F1 = -T' Cb e,  F2 = -T' Mb e

with ``Mb, Cb, Kb`` the bodies' mass matrix and the elements' damping and stiffness stamps.
Everything else is derived from these: the python-control state space
(:func:`state_space`), the frequency response as a ratio of polynomials in ``s`` and the
valve's coefficient (:func:`beam_polynomials`, evaluated on broadcast grids), and the
time-domain right-hand side.

References
----------
Kramer (1967), Eq. 6 (constant machine) and Eq. 14-15 (variable machine) are this assembly for
the thesis's two networks; they are kept as tests of it (``tests/test_network.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.model.network import (
    GROUND,
    Dashpot,
    Network,
    Spring,
    StructuralDamping,
    ValveDashpot,
)
from shakerctl.model.params import G_IN_S2
from shakerctl.model.polynomials import Poly, Polynomials, entry, padd, pdet

__all__ = ["Assembly", "Realisation", "assemble", "body_polynomials", "incidence", "realise",
           "state_matrices", "state_space"]

Arr = NDArray[np.float64]


@dataclass(frozen=True)
class Assembly:
    """The equations of one test configuration (see the module docstring).

    ``c_valve`` is the valve dashpots' stamp in ``q`` (``C = c + c_valve * coefficient``):
    the valve's coefficient enters affinely, which the frequency response's polynomials use.
    """

    bodies: tuple[str, ...]  #: every body, in the network's order
    coords: tuple[str, ...]  #: the independent coordinates ``q`` (every body but the driven)
    m: Arr
    c: Arr  #: damping without the valve
    c_valve: Arr  #: the valve dashpots' stamp per unit coefficient
    k: Arr
    f0: Arr
    f1: Arr  #: without the valve
    f1_valve: Arr
    f2: Arr
    t: Arr  #: (n_bodies, n) map from ``q`` to every body
    e: Arr  #: (n_bodies,) the crank's direct share of every body's displacement
    crank_throw_in: float
    beam: str = ""  #: the body at the clamp (its displacement is the stroke)
    #: every valve dashpot: its name and the indices of its ends ``a, b`` (None: ground)
    valves: tuple[tuple[str, int | None, int | None], ...] = ()

    @property
    def has_valve(self) -> bool:
        return bool(self.valves)

    @property
    def n(self) -> int:
        return len(self.coords)

    def index(self, body: str) -> int:
        return self.bodies.index(body)

    def damping(self, valve_lb_s_in: float | None) -> tuple[Arr, Arr]:
        """``C`` and ``F1`` with the valve at ``valve_lb_s_in`` (0 if None)."""
        cv = 0.0 if valve_lb_s_in is None else float(valve_lb_s_in)
        return self.c + cv * self.c_valve, self.f1 + cv * self.f1_valve


def _stamp(mat: Arr, ia: int | None, ib: int | None, value: float) -> None:
    for i, j, sgn in ((ia, ia, 1.0), (ib, ib, 1.0), (ia, ib, -1.0), (ib, ia, -1.0)):
        if i is not None and j is not None:
            mat[i, j] += sgn * value


def assemble(net: Network, spring_lb_in: float, added_weight_lb: float = 0.0, *,
             keep: str | None = None, crank_rigid: bool = True) -> Assembly:
    """The equations of ``net`` with the beam spring ``spring_lb_in`` (lb/in) and the steel
    blocks ``added_weight_lb`` (lb) clamped to the body that carries them.

    Parameters
    ----------
    net
        a validated :class:`~shakerctl.model.network.Network`.
    spring_lb_in
        the configuration's beam spring ``K`` (springs without a stiffness of their own).
    added_weight_lb
        the configuration's added weight, mass ``W / g``.
    keep
        a body that must stay an independent coordinate: when it is the one the crank drives
        (``b``), the crank's other end ``a`` is eliminated instead (``x_a = x_b - u``).  The
        time-domain models keep the beam's body, so that its motion is a state.
    crank_rigid
        False: the crank is not a constraint (an effect replaces it by a contact law between
        its two bodies), every body is a coordinate and the input maps are zero.

    Returns
    -------
    Assembly
    """
    names = tuple(b.name for b in net.bodies)
    nb = len(names)
    idx = {n: i for i, n in enumerate(names)}
    mass = np.array([b.mass_lb_s2_in + (added_weight_lb / G_IN_S2 if b.carries_added_weight
                                        else 0.0) for b in net.bodies])
    mb = np.diag(mass)
    kb = np.zeros((nb, nb))
    cb = np.zeros((nb, nb))
    cv = np.zeros((nb, nb))
    total = float(mass.sum())
    for el in net.elements:
        ia = None if el.a == GROUND else idx[el.a]
        ib = None if el.b == GROUND else idx[el.b]
        if isinstance(el, Spring):
            k = spring_lb_in if el.stiffness_lb_in is None else el.stiffness_lb_in
            _stamp(kb, ia, ib, float(k))
        elif isinstance(el, Dashpot):
            _stamp(cb, ia, ib, el.damping_lb_s_in)
        elif isinstance(el, StructuralDamping):
            _stamp(cb, ia, ib, 2.0 * el.damping_ratio * math.sqrt(spring_lb_in * total))
        elif isinstance(el, ValveDashpot):
            _stamp(cv, ia, ib, 1.0)
    crank = net.crank
    e = np.zeros(nb)
    if crank_rigid:
        driven, other, sign = idx[crank.b], idx[crank.a], 1.0
        if keep is not None and keep == crank.b:
            driven, other, sign = other, driven, -1.0
        kept = [i for i in range(nb) if i != driven]
        t = np.zeros((nb, nb - 1))
        for j, i in enumerate(kept):
            t[i, j] = 1.0
        t[driven] = t[other]
        e[driven] = sign
    else:
        kept = list(range(nb))
        t = np.eye(nb)
    valves = tuple((el.name, None if el.a == GROUND else idx[el.a],
                    None if el.b == GROUND else idx[el.b])
                   for el in net.elements if isinstance(el, ValveDashpot))
    return Assembly(names, tuple(names[i] for i in kept), t.T @ mb @ t, t.T @ cb @ t,
                    t.T @ cv @ t, t.T @ kb @ t, -t.T @ kb @ e, -t.T @ cb @ e, -t.T @ cv @ e,
                    -t.T @ mb @ e, t, e, net.crank_throw_in, net.beam, valves)


# --- frequency response: polynomials in s and the valve coefficient ----------------------------

def body_polynomials(asm: Assembly, body: str) -> Polynomials:
    """The frequency response of ``body``'s displacement per unit crank displacement, as a
    ratio of polynomials in ``s`` and the valve's coefficient (Cramer's rule on
    ``(M s^2 + C s + K) q = F0 + F1 s + F2 s^2``, ``x = T q + e``)."""
    n = asm.n
    a = [[entry(asm.m[i, j], asm.c[i, j], asm.c_valve[i, j], asm.k[i, j]) for j in range(n)]
         for i in range(n)]
    f = [entry(asm.f2[i], asm.f1[i], asm.f1_valve[i], asm.f0[i]) for i in range(n)]
    den = pdet(a)
    row = asm.t[asm.index(body)]
    num = asm.e[asm.index(body)] * den
    for j in range(n):
        if row[j] != 0.0:
            aj = [[f[r] if col == j else a[r][col] for col in range(n)] for r in range(n)]
            num = padd(num, row[j] * pdet(aj))
    num, den = _trim(num), _trim(den)
    # a common power of s (a free drift of a floating body: a pole and a zero at s = 0)
    low = min(_lowest_power(num), _lowest_power(den))
    return Polynomials(num[low:], den[low:])


def _lowest_power(p: Poly) -> int:
    rows = np.flatnonzero(np.any(p != 0.0, axis=1))
    return int(rows[0]) if rows.size else p.shape[0] - 1


def _trim(p: Poly) -> Poly:
    """Drop trailing all-zero rows and columns (exact zeros of the expansion)."""
    rows = np.flatnonzero(np.any(p != 0.0, axis=1))
    cols = np.flatnonzero(np.any(p != 0.0, axis=0))
    if rows.size == 0:
        return np.zeros((1, 1))
    return np.asarray(p[:rows[-1] + 1, :cols[-1] + 1])


# --- the state space -------------------------------------------------------------------------

@dataclass(frozen=True)
class Realisation:
    """A state-space realisation of one configuration at one valve coefficient (see
    :func:`realise`): ``s' = A s + B u``, every body's displacement ``x = C s + D u``.

    ``full`` maps the states to the coordinates ``[y, p]`` of the unreduced realisation
    (``y = q - M^-1 F2 u``, ``p = M y' + C y - G u``).
    """

    asm: Assembly
    valve_lb_s_in: float | None
    a: Arr
    b: Arr
    c: Arr
    d: Arr
    states: tuple[str, ...]
    full: Arr

    def accelerations(self, states: ArrayLike, u: ArrayLike, udot: ArrayLike,
                      uddot: ArrayLike) -> Arr:
        """Every body's acceleration, shape ``(n_bodies, n_t)``, along a state trajectory
        ``states`` (``(n_states, n_t)``) with the crank displacement ``u`` and its derivatives
        at the same instants: ``x'' = T q'' + e u''``, ``q''`` from the equations of motion
        ``M q'' = F0 u + F1 u' + F2 u'' - C q' - K q``."""
        asm = self.asm
        n = asm.n
        c, f1 = asm.damping(self.valve_lb_s_in)
        minv = np.linalg.inv(asm.m)
        d2 = minv @ asm.f2
        g = f1 - c @ d2
        u_, ud, udd = (np.asarray(v, dtype=float) for v in (u, udot, uddot))
        yp = self.full @ np.asarray(states, dtype=float)
        y, p = yp[:n], yp[n:]
        q = y + np.outer(d2, u_)
        ydot = minv @ (p - c @ y + np.outer(g, u_))
        qdot = ydot + np.outer(d2, ud)
        rhs = (np.outer(asm.f0, u_) + np.outer(f1, ud) + np.outer(asm.f2, udd)
               - c @ qdot - asm.k @ q)
        return np.asarray(asm.t @ (minv @ rhs) + np.outer(asm.e, udd))


def _floating_groups(asm: Assembly, h: Arr) -> list[list[int]]:
    """The groups of coordinates joined to ground by no spring and pushed by no spring force
    of the crank: components of the stiffness graph whose rows of ``K`` and of ``h`` sum to
    zero, so that their total momentum ``sum_g p`` is conserved."""
    n = asm.n
    scale = max(float(np.max(np.abs(asm.k), initial=0.0)), 1e-300)
    seen: set[int] = set()
    groups = []
    for start in range(n):
        if start in seen:
            continue
        comp, todo = [start], [start]
        seen.add(start)
        while todo:
            i = todo.pop()
            for j in range(n):
                if j not in seen and (asm.k[i, j] != 0.0 or asm.k[j, i] != 0.0):
                    seen.add(j)
                    comp.append(j)
                    todo.append(j)
        comp.sort()
        if (np.max(np.abs(asm.k[comp].sum(axis=0)), initial=0.0) <= 1e-12 * scale
                and abs(float(h[comp].sum())) <= 1e-12 * max(float(np.abs(h).max()), 1e-300)):
            groups.append(comp)
    return groups


def realise(asm: Assembly, valve_lb_s_in: float | None = None) -> Realisation:
    """A realisation with the crank displacement ``u`` as input and no derivative of it.

    With ``y = q - D2 u`` (``D2 = M^-1 F2``) the equations become
    ``M y'' + C y' + K y = H u + G u'`` (``G = F1 - C D2``, ``H = F0 - K D2``), and with the
    momenta ``p = M y' + C y - G u``::

        y' = M^-1 (p - C y + G u),    p' = H u - K y.

    A group of bodies joined to ground by no spring (the thesis's boom, floating on the
    cylinder) has a conserved total momentum ``sum_g p``: a free drift that ``u`` cannot
    excite.  It is set to zero and dropped, the group's position replaced by its
    mass-weighted displacement ``z = sum_g (M y)`` (state ``z_<first body>``), so that the
    realisation is minimal: for the variable machine its states are Kramer's ``z = M1 x1 +
    M2 x2``, ``x3`` and ``y = M3 x3' + c_b x3 - C (x2 - x3)`` (Eq. 14-15).  Other states:
    ``y_<body>``, ``p_<body>``.

    References
    ----------
    Kramer (1967), Eq. 6 and 14-15.
    """
    if asm.has_valve and valve_lb_s_in is None:
        raise ValueError("a machine with a valve dashpot needs its damping coefficient")
    c, f1 = asm.damping(valve_lb_s_in)
    n = asm.n
    minv = np.linalg.inv(asm.m)
    d2 = minv @ asm.f2
    g = f1 - c @ d2
    h = asm.f0 - asm.k @ d2
    a_full = np.block([[-minv @ c, minv], [-asm.k, np.zeros((n, n))]])
    b_full = np.concatenate([minv @ g, h])
    rows, names, conserved = [], [], []
    groups = _floating_groups(asm, h)
    first = {grp[0]: grp for grp in groups}
    for i in range(n):
        row = np.zeros(2 * n)
        if i in first:
            row[:n] = asm.m[first[i]].sum(axis=0)
            names.append(f"z_{asm.coords[i]}")
        else:
            row[i] = 1.0
            names.append(f"y_{asm.coords[i]}")
        rows.append(row)
    for i in range(n):
        row = np.zeros(2 * n)
        if i in first:
            row[[n + j for j in first[i]]] = 1.0
            conserved.append(row)
            continue
        row[n + i] = 1.0
        rows.append(row)
        names.append(f"p_{asm.coords[i]}")
    p = np.array(rows)
    full = np.linalg.inv(np.vstack([p, *conserved]))[:, :p.shape[0]]
    out = np.hstack([asm.t, np.zeros((len(asm.bodies), n))]) @ full
    return Realisation(asm, valve_lb_s_in, p @ a_full @ full, (p @ b_full)[:, None], out,
                       (asm.t @ d2 + asm.e)[:, None], tuple(names), full)


def state_matrices(asm: Assembly, valve_lb_s_in: float | None = None
                   ) -> tuple[Arr, Arr, Arr, Arr]:
    """``A, B, C, D`` of :func:`realise`, outputs every body's displacement."""
    r = realise(asm, valve_lb_s_in)
    return r.a, r.b, r.c, r.d


def output_map(asm: Assembly, real: Realisation) -> tuple[list[str], Arr, Arr]:
    """The outputs of :func:`state_space`: names and the rows of ``C`` and ``D``.

    ``x_<beam>`` is repeated first as ``x_beam`` (the clamp); then every body; then the
    stretch ``x_b - x_a`` of every valve dashpot (``x_<element name>``, the cylinder's
    extension)."""
    names = [f"x_{b}" for b in asm.bodies]
    c_rows, d_rows = list(real.c), list(real.d)
    for name, ia, ib in asm.valves:
        cr, dr = np.zeros(real.c.shape[1]), np.zeros(1)
        for i, sgn in ((ib, 1.0), (ia, -1.0)):
            if i is not None:
                cr, dr = cr + sgn * real.c[i], dr + sgn * real.d[i]
        names.append(f"x_{name}")
        c_rows.append(cr)
        d_rows.append(dr)
    if asm.beam:
        ib = asm.index(asm.beam)
        names.insert(0, "x_beam")
        c_rows.insert(0, real.c[ib])
        d_rows.insert(0, real.d[ib])
    return names, np.array(c_rows), np.array(d_rows)


def state_space(asm: Assembly, valve_lb_s_in: float | None = None, name: str = "shaker"):  # type: ignore[no-untyped-def]
    """The python-control ``StateSpace`` of the configuration (:func:`realise`): input ``u``
    (crank displacement, in); outputs (in) ``x_beam``, ``x_<body>`` for every body and the
    stretch ``x_<element>`` of every valve dashpot (:func:`output_map`)."""
    import control

    real = realise(asm, valve_lb_s_in)
    outs, c, d = output_map(asm, real)
    return control.ss(real.a, real.b, c, d, inputs=["u"], outputs=outs,
                      states=list(real.states), name=name)


def incidence(asm: Assembly, a: str, b: str) -> Arr:
    """The element joining ``a`` to ``b`` as a row over the bodies: its stretch is
    ``g . x = x_b - x_a`` (ground has no entry)."""
    g = np.zeros(len(asm.bodies))
    if b != GROUND:
        g[asm.index(b)] += 1.0
    if a != GROUND:
        g[asm.index(a)] -= 1.0
    return g
