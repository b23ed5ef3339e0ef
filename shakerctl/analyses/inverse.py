"""The inverse problem: the damping coefficient C that reproduces a measured stroke.

Kramer (1967) found the cylinder-valve damping coefficient of each test point by trial and error:
his program evaluated the mobility result (Eq. 10) for increasing C until the theoretical stroke
was within 0.001 in of the test stroke (Tables 5 and 6).  Here the inverse is solved from the
configuration's network: its beam response is a ratio of polynomials in ``s`` and ``C``
(:func:`shakerctl.model.linear.beam_response`), ``H = N(jw, C) / D(jw, C)``, so at one frequency
``|N|^2`` and ``|D|^2`` are real polynomials ``P(C)``, ``Q(C)`` and a target stroke ``S`` is a
root of the polynomial equation::

    F(C) = P(C) - (S / 2R)^2 Q(C) = 0,     C >= 0,

solved by the eigenvalues of its companion matrix (every point at once) and polished by
Newton's method.  The supremum of the stroke over ``C`` in ``[0, inf)`` is the largest of the
open valve (``C = 0``), the locked damper (``C -> inf``, the rigid boom: the ratio of the
leading coefficients) and the stationary points, the positive roots of ``P' Q - P Q'``:

* for the thesis's machine ``N = M1 s^2 C``, ``D = A + C B`` (a Moebius transform of ``C``),
  ``F`` is a quadratic and ``P' Q - P Q' = |M1 w^2|^2 (2 |A|^2 C + 2 Re(A conj B) C^2)``;
  ``Re(A conj B) = Mt^2 c_b w^4 >= 0``, so ``S(C)`` rises monotonically from 0 to the rigid
  limit and each stroke below it has exactly one coefficient (``tests/test_inverse.py``);
* where ``S(C)`` peaks above the rigid limit (e.g. a negative beam damping), strokes between
  the rigid limit and the peak have two coefficients, and both are reported.

A stroke above the supremum returns ``status = "above_bound"`` with the bound and no
coefficient, one below the infimum ``"below_bound"``: nothing is clipped.  Where the response
does not depend on ``C`` at all (``N`` and ``D`` proportional, the thesis's ``K = M3 w^2`` with
no beam damping) the status is ``"independent_of_damping"``.

References
----------
Kramer (1967), Eq. 10 and Tables 5-6.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.errors import InputError
from shakerctl.model.linear import Config, beam_response, stroke_pp_in
from shakerctl.model.machine import Configuration
from shakerctl.model.polynomials import Polynomials, column_parts
from shakerctl.model.units import cpm_to_rad_s

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Status values of :class:`InverseResult`.
STATUS_OK = "ok"  #: exactly one coefficient reproduces the stroke
STATUS_TWO = "two_roots"  #: non-monotone curve, two coefficients (both reported)
STATUS_ABOVE = "above_bound"  #: stroke above the supremum over C: no coefficient exists
STATUS_BELOW = "below_bound"  #: stroke below the infimum over C: no coefficient exists
STATUS_ZERO = "zero"  #: zero stroke: C = 0 (no damping couples the boom)
STATUS_FLAT = "independent_of_damping"  #: the stroke does not depend on C

_FLAT_RTOL = 1e-12
_ROOT_ITMAG = 1e-7  #: a root counts as real when its imaginary part is below this share


def _response(config: Config) -> Polynomials:
    resp = beam_response(config)
    if resp.den.shape[1] < 2:
        raise ValueError("the inverse needs a machine with a valve dashpot")
    return resp


def stroke_vs_damping(config: Config, freq_cpm: ArrayLike,
                      damping_lb_s_in: ArrayLike) -> NDArray[np.float64]:
    """Peak-to-peak stroke of a machine with a valve for given C (broadcasts; for the thesis's
    machine Kramer (1967) Eq. 10)."""
    omega = cpm_to_rad_s(freq_cpm)
    h = _response(config)(omega, damping_lb_s_in)
    return stroke_pp_in(h, config.crank_throw_in)


@dataclass(frozen=True, eq=False)
class InverseResult:
    """Damping coefficients reproducing target strokes (arrays broadcast to one shape).

    Attributes
    ----------
    freq_cpm, stroke_target_pp_in
        The test points (broadcast).
    damping_lb_s_in
        The coefficient reproducing the stroke (the smaller one when there are two); NaN when
        none exists (``above_bound``) or the stroke does not depend on C.
    damping_alt_lb_s_in
        The second coefficient of a non-monotone curve; NaN otherwise.
    bound_pp_in
        Supremum of the stroke over all C in [0, inf) (inf at the rigid resonance).
    rigid_limit_pp_in
        The C -> inf limit (rigid boom, damper locked).
    damping_at_bound_lb_s_in
        Where the supremum is attained (inf when it is the rigid limit).
    status
        One of ``ok``, ``two_roots``, ``above_bound``, ``zero``, ``independent_of_damping``.
    """

    plant: Configuration
    freq_cpm: NDArray[np.float64]
    stroke_target_pp_in: NDArray[np.float64]
    damping_lb_s_in: NDArray[np.float64]
    damping_alt_lb_s_in: NDArray[np.float64]
    bound_pp_in: NDArray[np.float64]
    rigid_limit_pp_in: NDArray[np.float64]
    damping_at_bound_lb_s_in: NDArray[np.float64]
    status: NDArray[np.str_]

    @property
    def exists(self) -> NDArray[np.bool_]:
        """True where at least one coefficient reproduces the stroke."""
        return np.isin(self.status, (STATUS_OK, STATUS_TWO, STATUS_ZERO))

    @property
    def monotone(self) -> NDArray[np.bool_]:
        """True where the stroke rises monotonically with C (the supremum is the rigid limit)."""
        return np.asarray(np.isinf(self.damping_at_bound_lb_s_in))

    def roots(self, index: int | tuple[int, ...] = ()) -> tuple[float, ...]:
        """All coefficients (ascending) reproducing the stroke at one point."""
        vals = [float(self.damping_lb_s_in[index]), float(self.damping_alt_lb_s_in[index])]
        return tuple(sorted(v for v in vals if np.isfinite(v)))

    def points(self) -> list[dict[str, Any]]:
        """One plain dict per point (JSON-ready; NaN/inf become None via shakerctl.io)."""
        out = []
        for idx in np.ndindex(self.status.shape):
            st = str(self.status[idx])
            d: dict[str, Any] = {
                "machine": self.plant.machine,
                "freq_cpm": float(self.freq_cpm[idx]),
                "spring_lb_in": self.plant.k,
                "added_weight_lb": self.plant.added_weight_lb,
                "stroke_target_pp_in": float(self.stroke_target_pp_in[idx]),
                "status": st,
                "damping_lb_s_in": list(self.roots(idx)),
                "bound_pp_in": float(self.bound_pp_in[idx]),
                "rigid_limit_pp_in": float(self.rigid_limit_pp_in[idx]),
                "damping_at_bound_lb_s_in": float(self.damping_at_bound_lb_s_in[idx]),
                "monotone": bool(self.monotone[idx]),
            }
            if st == STATUS_ABOVE:
                d["message"] = (
                    f"no damping coefficient gives {d['stroke_target_pp_in']:.4g} in: the "
                    f"largest stroke any C gives here is {d['bound_pp_in']:.4g} in")
            out.append(d)
        return out

    def plot(self, max_curves: int = 8) -> Figure:
        """Stroke against C (log axis) for up to ``max_curves`` points: the target stroke, the
        coefficient(s) found, and the bound (dashed)."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8.0, 5.0), layout="constrained")
        ax = fig.subplots()
        c = np.logspace(-2, 3, 600)
        for n, idx in enumerate(np.ndindex(self.status.shape)):
            if n >= max_curves:
                break
            f = float(self.freq_cpm[idx])
            line, = ax.plot(c, stroke_vs_damping(self.plant, f, c), lw=1.3,
                            label=f"{f:g} cpm, target {float(self.stroke_target_pp_in[idx]):.3g}"
                                  f" in: {self.status[idx]}")
            col = line.get_color()
            ax.axhline(float(self.stroke_target_pp_in[idx]), color=col, lw=0.7, ls=":")
            ax.axhline(float(self.bound_pp_in[idx]), color=col, lw=0.7, ls="--")
            for r in self.roots(idx):
                ax.plot([r], [float(self.stroke_target_pp_in[idx])], "o", color=col)
        ax.set_xscale("log")
        ax.set(xlabel="damping coefficient C (lb-s/in)", ylabel="stroke, peak-to-peak (in)",
               title=f"Inverse: K = {self.plant.k:g} lb/in, W = {self.plant.added_weight_lb:g} "
                     "lb (dashed: supremum over C)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        return fig

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: counts by status and every point."""
        statuses, counts = np.unique(self.status, return_counts=True)
        return {"counts": {str(s): int(c) for s, c in zip(statuses, counts, strict=True)},
                "points": self.points()}


def _mag2(re: NDArray[np.float64], im: NDArray[np.float64]) -> NDArray[np.float64]:
    """``|sum_j c^j (re_j + i im_j)|^2`` as coefficients in ``c`` (ascending, first axis)."""
    n = re.shape[0]
    out = np.zeros((2 * n - 1, *re.shape[1:]))
    for i in range(n):
        for j in range(n):
            out[i + j] += re[i] * re[j] + im[i] * im[j]
    return out


def _real_roots(coeffs: NDArray[np.float64]) -> NDArray[np.float64]:
    """The real roots ``>= 0`` of one polynomial (ascending coefficients), found as the
    eigenvalues of its companion matrix (:func:`numpy.roots`) and polished by Newton's
    method; ascending."""
    big = float(np.max(np.abs(coeffs), initial=0.0))
    if not big > 0.0:
        return np.zeros(0)
    # leading terms below 1e-200 of the largest only move roots beyond C = 1e200
    keep = np.flatnonzero(np.abs(coeffs) > 1e-200 * big)
    r = np.roots(coeffs[:keep[-1] + 1][::-1] / big)
    r = r[np.abs(r.imag) <= _ROOT_ITMAG * np.maximum(np.abs(r), 1e-300)].real
    r = r[r > 0.0]
    der = coeffs[1:] * np.arange(1, coeffs.size)
    for _ in range(4):
        f = np.polynomial.polynomial.polyval(r, coeffs)
        d = np.polynomial.polynomial.polyval(r, der)
        step = np.where(d != 0.0, f / np.where(d != 0.0, d, 1.0), 0.0)
        r = np.where(np.abs(step) < 0.5 * r, r - step, r)
    return np.sort(r)


def _top(coeffs: NDArray[np.float64]) -> tuple[int, float]:
    nz = np.flatnonzero(coeffs)
    return (int(nz[-1]), float(coeffs[nz[-1]])) if nz.size else (-1, 0.0)


def solve_damping(plant: Configuration, freq_cpm: ArrayLike,
                  stroke_pp_in: ArrayLike) -> InverseResult:
    """Damping coefficient(s) C that reproduce ``stroke_pp_in`` at ``freq_cpm`` (broadcast).

    Parameters
    ----------
    plant
        A configuration of a machine with a valve dashpot (``machine.plant(spring,
        added_weight)``).
    freq_cpm, stroke_pp_in
        Test frequencies and measured peak-to-peak strokes; broadcast together.

    Returns
    -------
    InverseResult
        The roots of ``|N(jw, C)|^2 = (S / 2R)^2 |D(jw, C)|^2`` in ``C >= 0`` (Kramer (1967),
        Eq. 10 inverted; see the module docstring), with the supremum over C and a status per
        point.

    Raises
    ------
    InputError
        On a negative or non-finite stroke or a non-positive frequency.
    ValueError
        For a machine without a valve dashpot.
    """
    f, s_target = np.broadcast_arrays(np.asarray(freq_cpm, dtype=float),
                                      np.asarray(stroke_pp_in, dtype=float))
    f = np.array(f, dtype=float)
    s_target = np.array(s_target, dtype=float)
    if not np.all(np.isfinite(s_target)) or np.any(s_target < 0):
        raise InputError(f"stroke must be a finite number >= 0 in, got {s_target!r}")
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise InputError(f"frequency must be positive, got {f!r}")
    resp = _response(plant)
    two_r = 2.0 * plant.crank_throw_in
    omega = np.asarray(cpm_to_rad_s(f), dtype=float).ravel()
    nr, ni, ns = column_parts(resp.num, omega)
    dr, di, ds = column_parts(resp.den, omega)
    width = max(nr.shape[0], dr.shape[0])
    nr, ni, ns, dr, di, ds = (np.concatenate([x, np.zeros((width - x.shape[0], omega.size))])
                              for x in (nr, ni, ns, dr, di, ds))
    p_c, q_c = _mag2(nr, ni), _mag2(dr, di)  # |N|^2, |D|^2 as polynomials in C
    # N and D proportional (every 2x2 minor of their coefficients vanishes): H independent of C
    flat = np.ones(omega.size, dtype=bool)
    for i in range(width):
        for j in range(i + 1, width):
            minor = np.hypot(nr[i] * dr[j] - ni[i] * di[j] - nr[j] * dr[i] + ni[j] * di[i],
                             nr[i] * di[j] + ni[i] * dr[j] - nr[j] * di[i] - ni[j] * dr[i])
            flat &= minor <= _FLAT_RTOL * (ns[i] * ds[j] + ns[j] * ds[i])
    g2 = (s_target.ravel() / two_r) ** 2
    kk = np.arange(p_c.shape[0])
    n_pts = omega.size
    c_main, c_alt = np.full(n_pts, np.nan), np.full(n_pts, np.nan)
    bound, rigid, c_bound = np.empty(n_pts), np.empty(n_pts), np.empty(n_pts)
    status = np.full(n_pts, STATUS_OK, dtype="<U24")
    for n in range(n_pts):
        pc, qc = p_c[:, n], q_c[:, n]
        (dp, pt), (dq, qt) = _top(pc), _top(qc)
        with np.errstate(divide="ignore", invalid="ignore"):
            rig = np.inf if dp > dq or qt == 0.0 else (0.0 if dp < dq else np.sqrt(pt / qt))
            at_zero = np.sqrt(pc[0] / qc[0]) if qc[0] > 0 else np.inf
        # stationary points of |H|^2 = P / Q: roots of P' Q - P Q' (top term exactly zero
        # when P and Q have one degree)
        w_c = np.zeros(max(2 * kk.size - 2, 1))
        for i in range(kk.size):
            for j in range(kk.size):
                if i + j >= 1:
                    w_c[i + j - 1] += (i - j) * pc[i] * qc[j]
        best, c_best = rig, np.inf
        for cs in _real_roots(w_c):
            v = float(np.sqrt(np.polynomial.polynomial.polyval(cs, pc)
                              / np.polynomial.polynomial.polyval(cs, qc)))
            if v > best * (1.0 + 1e-12):
                best, c_best = v, float(cs)
        if at_zero > best * (1.0 + 1e-12):
            best, c_best = at_zero, 0.0
        rigid[n], bound[n], c_bound[n] = two_r * rig, two_r * best, c_best
        if flat[n]:
            status[n] = STATUS_ZERO if (g2[n] == 0.0 and at_zero == 0.0) else STATUS_FLAT
            c_main[n] = 0.0 if status[n] == STATUS_ZERO else np.nan
            continue
        if g2[n] == 0.0 and pc[0] == 0.0:
            status[n], c_main[n] = STATUS_ZERO, 0.0
            continue
        roots = _real_roots(pc - g2[n] * qc)
        if roots.size == 0:
            status[n] = STATUS_BELOW if np.sqrt(g2[n]) < min(at_zero, rig) else STATUS_ABOVE
        else:
            c_main[n] = roots[0]
            if roots.size > 1:
                status[n], c_alt[n] = STATUS_TWO, roots[1]
    shape = f.shape
    return InverseResult(
        plant=plant, freq_cpm=f, stroke_target_pp_in=s_target,
        damping_lb_s_in=c_main.reshape(shape), damping_alt_lb_s_in=c_alt.reshape(shape),
        bound_pp_in=bound.reshape(shape), rigid_limit_pp_in=rigid.reshape(shape),
        damping_at_bound_lb_s_in=c_bound.reshape(shape), status=status.reshape(shape),
    )


def damping_band(plant: Configuration, freq_cpm: ArrayLike, stroke_pp_in: ArrayLike,
                 half_width_in: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Coefficients reproducing ``stroke +/- half_width_in`` (a reading's precision).

    Returns ``(c_low, c_high)``; ``c_high`` is ``inf`` where ``stroke + half_width`` is above
    the bound (any large enough C is then consistent with the reading).  Monotone curves only.
    """
    s = np.asarray(stroke_pp_in, dtype=float)
    lo = solve_damping(plant, freq_cpm, np.maximum(s - half_width_in, 0.0))
    hi = solve_damping(plant, freq_cpm, s + half_width_in)
    c_hi = np.where(hi.status == STATUS_ABOVE, np.inf, hi.damping_lb_s_in)
    return lo.damping_lb_s_in, np.asarray(c_hi, dtype=float)
