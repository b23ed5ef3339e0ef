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

G_IN_S2 = 386.088  #: standard gravity, in/s^2 (an added weight in lb -> mass in lb-s^2/in)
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
    return Assembly(names, tuple(names[i] for i in kept), t.T @ mb @ t, t.T @ cb @ t,
                    t.T @ cv @ t, t.T @ kb @ t, -t.T @ kb @ e, -t.T @ cb @ e, -t.T @ cv @ e,
                    -t.T @ mb @ e, t, e, net.crank_throw_in)


# --- frequency response: polynomials in s and the valve coefficient ----------------------------

Poly = NDArray[np.float64]  # P[i, j]: coefficient of s^i c^j


def _pmul(a: Poly, b: Poly) -> Poly:
    out = np.zeros((a.shape[0] + b.shape[0] - 1, a.shape[1] + b.shape[1] - 1))
    for (i, j), v in np.ndenumerate(a):
        if v != 0.0:
            out[i:i + b.shape[0], j:j + b.shape[1]] += v * b
    return out


def _padd(a: Poly, b: Poly, sign: float = 1.0) -> Poly:
    out = np.zeros((max(a.shape[0], b.shape[0]), max(a.shape[1], b.shape[1])))
    out[:a.shape[0], :a.shape[1]] += a
    out[:b.shape[0], :b.shape[1]] += sign * b
    return out


def _pdet(mat: list[list[Poly]]) -> Poly:
    """Determinant of a matrix of polynomials (Laplace expansion; small matrices)."""
    n = len(mat)
    if n == 1:
        return mat[0][0]
    out = np.zeros((1, 1))
    for j in range(n):
        minor = [row[:j] + row[j + 1:] for row in mat[1:]]
        out = _padd(out, _pmul(mat[0][j], _pdet(minor)), 1.0 if j % 2 == 0 else -1.0)
    return out


def _entry(m: float, c: float, cv: float, k: float) -> Poly:
    """``m s^2 + (c + cv c_valve) s + k`` as a polynomial in (s, c_valve)."""
    p = np.zeros((3, 2))
    p[0, 0], p[1, 0], p[1, 1], p[2, 0] = k, c, cv, m
    return p


@dataclass(frozen=True)
class Polynomials:
    """``X_body(s) / U(s) = num(s, c) / den(s, c)`` with ``c`` the valve's coefficient."""

    num: Poly
    den: Poly

    def __call__(self, omega: ArrayLike, valve_lb_s_in: ArrayLike = 0.0
                 ) -> NDArray[np.complex128]:
        """The response at ``s = j omega`` (broadcasts ``omega`` against the coefficient)."""
        nr, ni, dr, di = self.parts(omega, valve_lb_s_in)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.asarray((nr + 1j * ni) / (dr + 1j * di))

    def parts(self, omega: ArrayLike, valve_lb_s_in: ArrayLike = 0.0
              ) -> tuple[Arr, Arr, Arr, Arr]:
        """Real and imaginary parts of the numerator and the denominator at ``s = j omega``
        (real arithmetic: even powers of ``s`` are real, odd ones imaginary)."""
        w = np.asarray(omega, dtype=float)
        c = np.asarray(valve_lb_s_in, dtype=float)
        return (*_peval_jw(self.num, w, c), *_peval_jw(self.den, w, c))


def on_pole(p: Polynomials, w: Arr, c: Arr, nr: Arr, ni: Arr, dr: Arr, di: Arr,
            rtol: float = 1e-6) -> NDArray[np.bool_]:
    """Where the denominator vanishes to ``rtol`` of the sum of its terms' magnitudes and the
    numerator does not (an undamped resonance, where the response is unbounded), from the
    parts at ``s = j w`` already evaluated (:meth:`Polynomials.parts`).

    The terms' scale is evaluated only where the denominator is below ``rtol`` times its
    largest possible scale (at the largest ``|c|``): usually nowhere."""
    wa, ca = np.abs(w), np.abs(c)
    d2 = dr * dr + di * di
    bound = rtol * _pabs(p.den, wa, np.full((1,) * ca.ndim, ca.max(initial=0.0)))
    cand = np.flatnonzero(np.broadcast_to(d2 <= bound * bound, d2.shape))
    out = np.zeros(d2.shape, dtype=bool)
    if cand.size:
        shape = d2.shape
        wi = np.broadcast_to(wa, shape).ravel()[cand]
        ci = np.broadcast_to(ca, shape).ravel()[cand]
        scale = _pabs(p.den, wi, ci)
        hit = (d2.ravel()[cand] <= (rtol * scale) ** 2) & (
            (np.broadcast_to(nr, shape).ravel()[cand] != 0.0)
            | (np.broadcast_to(ni, shape).ravel()[cand] != 0.0))
        out.ravel()[cand[hit]] = True
    return out


def _coefficients(p: Poly, c: Arr) -> list[Arr]:
    """The coefficient of every power of ``s``: a polynomial in ``c`` (Horner)."""
    out = []
    for i in range(p.shape[0]):
        ci = np.full(c.shape, p[i, -1])
        for j in range(p.shape[1] - 2, -1, -1):
            ci = ci * c + p[i, j]
        out.append(ci)
    return out


def _peval_jw(p: Poly, w: Arr, c: Arr) -> tuple[Arr, Arr]:
    """``P(j w, c)`` as its real and imaginary parts: the even and odd powers of ``s``, each a
    polynomial in ``-w^2`` (Horner)."""
    co = _coefficients(p, c)
    neg_w2 = -(w * w)
    shape = np.broadcast_shapes(w.shape, c.shape)
    parts = []
    for first in (0, 1):
        terms = co[first::2]
        if not terms:
            parts.append(np.zeros(shape))
            continue
        acc = np.broadcast_to(terms[-1], shape)
        for ci in reversed(terms[:-1]):
            acc = acc * neg_w2 + ci
        parts.append(np.broadcast_to(acc, shape))
    return parts[0], parts[1] * w


def _pabs(p: Poly, w: Arr, c: Arr) -> Arr:
    """The sum of the magnitudes of ``P``'s terms at ``|s| = w`` (its scale)."""
    co = _coefficients(np.abs(p), c)
    out: Arr = np.zeros(np.broadcast_shapes(w.shape, c.shape))
    for ci in reversed(co):
        out = out * w + ci
    return out


def body_polynomials(asm: Assembly, body: str) -> Polynomials:
    """The frequency response of ``body``'s displacement per unit crank displacement, as a
    ratio of polynomials in ``s`` and the valve's coefficient (Cramer's rule on
    ``(M s^2 + C s + K) q = F0 + F1 s + F2 s^2``, ``x = T q + e``)."""
    n = asm.n
    a = [[_entry(asm.m[i, j], asm.c[i, j], asm.c_valve[i, j], asm.k[i, j]) for j in range(n)]
         for i in range(n)]
    f = [_entry(asm.f2[i], asm.f1[i], asm.f1_valve[i], asm.f0[i]) for i in range(n)]
    den = _pdet(a)
    row = asm.t[asm.index(body)]
    num = asm.e[asm.index(body)] * den
    for j in range(n):
        if row[j] != 0.0:
            aj = [[f[r] if col == j else a[r][col] for col in range(n)] for r in range(n)]
            num = _padd(num, row[j] * _pdet(aj))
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

def state_matrices(asm: Assembly, valve_lb_s_in: float | None = None
                   ) -> tuple[Arr, Arr, Arr, Arr]:
    """``A, B, C, D`` of a realisation with the crank displacement ``u`` as input and no
    derivative of it.

    With ``q = y + D2 u`` (``D2 = M^-1 F2``) and ``y' = v + D1 u``
    (``D1 = M^-1 (F1 - C D2)``) the input's derivatives cancel: states ``[y, v]``,
    ``y' = v + D1 u``, ``v' = M^-1 ((F0 - K D2 - C D1) u - C v - K y)``; outputs every body's
    displacement ``x = T y + (T D2 + e) u``.
    """
    c, f1 = asm.damping(valve_lb_s_in)
    minv = np.linalg.inv(asm.m)
    n = asm.n
    d2 = minv @ asm.f2
    d1 = minv @ (f1 - c @ d2)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ asm.k, -minv @ c]])
    b = np.concatenate([d1, minv @ (asm.f0 - asm.k @ d2 - c @ d1)])[:, None]
    cc = np.hstack([asm.t, np.zeros((len(asm.bodies), n))])
    d = (asm.t @ d2 + asm.e)[:, None]
    return a, b, cc, d


def state_space(asm: Assembly, valve_lb_s_in: float | None = None, name: str = "shaker"):  # type: ignore[no-untyped-def]
    """The python-control ``StateSpace`` of the configuration: input ``u`` (crank
    displacement, in), outputs ``x_<body>`` (in) for every body; states ``y_<body>``,
    ``v_<body>`` of the independent coordinates."""
    import control

    a, b, c, d = state_matrices(asm, valve_lb_s_in)
    return control.ss(a, b, c, d, inputs=["u"], outputs=[f"x_{n}" for n in asm.bodies],
                      states=[f"y_{n}" for n in asm.coords] + [f"v_{n}" for n in asm.coords],
                      name=name)


def incidence(asm: Assembly, a: str, b: str) -> Arr:
    """The element joining ``a`` to ``b`` as a row over the bodies: its stretch is
    ``g . x = x_b - x_a`` (ground has no entry)."""
    g = np.zeros(len(asm.bodies))
    if b != GROUND:
        g[asm.index(b)] += 1.0
    if a != GROUND:
        g[asm.index(a)] -= 1.0
    return g
