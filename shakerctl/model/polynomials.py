"""A frequency response as a ratio of polynomials in ``s`` and the valve's coefficient.

``P[i, j]`` is the coefficient of ``s^i c^j`` (``c`` the valve dashpot's coefficient, which
enters the equations affinely, :mod:`shakerctl.model.assembly`).  The response is evaluated at
``s = j w`` in real arithmetic on broadcast grids of ``w`` and ``c`` (even powers of ``s`` are
real, odd ones imaginary), and the undamped resonances, where the denominator vanishes, are
found to a relative tolerance of the sum of its terms' magnitudes.

References
----------
Kramer (1967), Eq. 3/8 and 10: the thesis's two responses are instances of this form
(``tests/test_network.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Arr = NDArray[np.float64]
Poly = NDArray[np.float64]  # P[i, j]: coefficient of s^i c^j


def pmul(a: Poly, b: Poly) -> Poly:
    out = np.zeros((a.shape[0] + b.shape[0] - 1, a.shape[1] + b.shape[1] - 1))
    for (i, j), v in np.ndenumerate(a):
        if v != 0.0:
            out[i:i + b.shape[0], j:j + b.shape[1]] += v * b
    return out


def padd(a: Poly, b: Poly, sign: float = 1.0) -> Poly:
    out = np.zeros((max(a.shape[0], b.shape[0]), max(a.shape[1], b.shape[1])))
    out[:a.shape[0], :a.shape[1]] += a
    out[:b.shape[0], :b.shape[1]] += sign * b
    return out


def pdet(mat: list[list[Poly]]) -> Poly:
    """Determinant of a matrix of polynomials (Laplace expansion; small matrices)."""
    n = len(mat)
    if n == 1:
        return mat[0][0]
    out = np.zeros((1, 1))
    for j in range(n):
        minor = [row[:j] + row[j + 1:] for row in mat[1:]]
        out = padd(out, pmul(mat[0][j], pdet(minor)), 1.0 if j % 2 == 0 else -1.0)
    return out


def entry(m: float, c: float, cv: float, k: float) -> Poly:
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


def parts_into(p: Polynomials, w: Arr, c: Arr, out: tuple[Arr, Arr, Arr, Arr]) -> None:
    """:meth:`Polynomials.parts` written into the four arrays ``out`` (shape
    ``(c.size, w.size)`` for a column ``c`` and a row ``w``), with the same operations in the
    same order, so the same numbers, and no temporary of the grid's size."""
    neg_w2 = -(w * w)
    for poly, (re, im) in ((p.num, out[:2]), (p.den, out[2:])):
        co = _coefficients(poly, c)
        for first, acc in ((0, re), (1, im)):
            terms = co[first::2]
            if not terms:
                acc[...] = 0.0
                continue
            if len(terms) == 1:
                acc[...] = terms[0]
                continue
            np.multiply(terms[-1], neg_w2, out=acc)
            acc += terms[-2]
            for ci in reversed(terms[:-2]):
                acc *= neg_w2
                acc += ci
        im *= w


def on_pole(p: Polynomials, w: Arr, c: Arr, nr: Arr, ni: Arr, dr: Arr, di: Arr,
            rtol: float = 1e-6, d2: Arr | None = None) -> NDArray[np.bool_]:
    """Where the denominator vanishes to ``rtol`` of the sum of its terms' magnitudes and the
    numerator does not (an undamped resonance, where the response is unbounded), from the
    parts at ``s = j w`` already evaluated (:meth:`Polynomials.parts`).

    The terms' scale is evaluated only where the denominator is below ``rtol`` times its
    largest possible scale (at the largest ``|c|``): usually nowhere.  ``d2``: ``dr^2 + di^2``
    if already evaluated."""
    wa, ca = np.abs(w), np.abs(c)
    if d2 is None:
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


def column_parts(p: Poly, w: ArrayLike) -> tuple[Arr, Arr, Arr]:
    """Every power of ``c`` of ``P`` at ``s = j w`` separately: real and imaginary parts, and
    the sum of its terms' magnitudes (its scale), each of shape ``(n_powers_of_c, *w.shape)``.
    """
    wa = np.asarray(w, dtype=float)
    zero = np.zeros(1)
    re, im, sc = [], [], []
    for j in range(p.shape[1]):
        r, i = _peval_jw(p[:, j:j + 1], wa, zero)
        re.append(np.broadcast_to(r, wa.shape))
        im.append(np.broadcast_to(i, wa.shape))
        sc.append(np.broadcast_to(_pabs(p[:, j:j + 1], np.abs(wa), zero), wa.shape))
    return np.array(re), np.array(im), np.array(sc)
