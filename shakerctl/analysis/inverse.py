"""The inverse problem: the damping coefficient C that reproduces a measured stroke.

Kramer (1967) found the cylinder-valve damping coefficient of each test point by trial and error:
his program evaluated the mobility result (Eq. 10) for increasing C until the theoretical stroke
was within 0.001 in of the test stroke (Tables 5 and 6).  Here the inverse is solved in closed
form.  The beam FRF of the variable machine (:func:`shakerctl.model.linear.frf_variable`) is a
Moebius transform of C::

    H(C) = M1 s^2 C / (A + C B),   A = Mt s (M3 s^2 + c_b s + K),
                                   B = (Mt + M3) s^2 + c_b s + K,   s = jw, Mt = M1 + M2,

so with ``t = 1/C`` the squared stroke is ``S^2 = (2 R M1 w^2)^2 / q(t)`` where
``q(t) = |A|^2 t^2 + 2 beta t + |B|^2`` and ``beta = Re(A conj(B))``.  Solving
``q(t) = (2 R M1 w^2 / S)^2`` is a quadratic in ``t``:

* ``beta >= 0``: ``S(C)`` rises monotonically from 0 (C = 0) to the rigid-boom limit
  ``2 R M1 w^2 / |B|`` (C -> inf, the damper locked); each stroke below that bound has exactly
  one coefficient and none exists above it.  For this model ``beta = Mt^2 c_b w^4 >= 0``, so
  the curve is always monotone (checked numerically in ``tests/test_inverse.py``);
* ``beta < 0`` (kept for generality): ``S(C)`` peaks above the rigid limit at
  ``C* = |A|^2 / (-beta)``; strokes between the rigid limit and the peak have two
  coefficients, and both are reported.

A stroke above the supremum over C returns ``status = "above_bound"`` with the bound and no
coefficient: nothing is clipped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.errors import InputError
from shakerctl.model.linear import frf_variable, stroke_pp_in
from shakerctl.model.params import Plant
from shakerctl.model.units import cpm_to_rad_s

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Status values of :class:`InverseResult`.
STATUS_OK = "ok"  #: exactly one coefficient reproduces the stroke
STATUS_TWO = "two_roots"  #: non-monotone curve, two coefficients (both reported)
STATUS_ABOVE = "above_bound"  #: stroke above the supremum over C: no coefficient exists
STATUS_ZERO = "zero"  #: zero stroke: C = 0 (no damping couples the boom)
STATUS_FLAT = "independent_of_damping"  #: K = M3 w^2 (undamped beam): stroke does not depend on C

_FLAT_RTOL = 1e-12


def _moebius(plant: Plant, omega: NDArray[np.float64]) -> tuple[NDArray[Any], NDArray[Any]]:
    """``A`` and ``B`` of ``H = M1 s^2 C / (A + C B)`` (see the module docstring)."""
    if plant.m3 is None:
        raise ValueError("the inverse needs the variable machine (a plant with M3)")
    s = 1j * omega
    mt = plant.m1 + plant.m2
    p3 = plant.m3 * s**2 + plant.c_beam * s + plant.k
    a = mt * s * p3
    b = (mt + plant.m3) * s**2 + plant.c_beam * s + plant.k
    return a, b


def stroke_vs_damping(plant: Plant, freq_cpm: ArrayLike,
                      damping_lb_s_in: ArrayLike) -> NDArray[np.float64]:
    """Peak-to-peak stroke of the variable machine for given C (broadcasts; Kramer Eq. 10)."""
    omega = cpm_to_rad_s(freq_cpm)
    if plant.m3 is None:
        raise ValueError("the inverse needs the variable machine (a plant with M3)")
    h = frf_variable(omega, plant.m1, plant.m2, plant.m3, plant.k, damping_lb_s_in, plant.c_beam)
    return stroke_pp_in(h, plant.crank_throw_in)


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

    plant: Plant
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


def solve_damping(plant: Plant, freq_cpm: ArrayLike, stroke_pp_in: ArrayLike) -> InverseResult:
    """Damping coefficient(s) C that reproduce ``stroke_pp_in`` at ``freq_cpm`` (vectorised).

    Parameters
    ----------
    plant
        A variable-machine plant (``VariableMachine.plant(spring, added_weight)``).
    freq_cpm, stroke_pp_in
        Test frequencies and measured peak-to-peak strokes; broadcast together.

    Returns
    -------
    InverseResult
        Closed-form solution of ``|H(C)| = S / 2R`` (Kramer (1967), Eq. 10 inverted; see the
        module docstring), with the supremum over C and a status per point.

    Raises
    ------
    InputError
        On a negative or non-finite stroke or a non-positive frequency.
    """
    f, s_target = np.broadcast_arrays(np.asarray(freq_cpm, dtype=float),
                                      np.asarray(stroke_pp_in, dtype=float))
    f = np.array(f, dtype=float)
    s_target = np.array(s_target, dtype=float)
    if not np.all(np.isfinite(s_target)) or np.any(s_target < 0):
        raise InputError(f"stroke must be a finite number >= 0 in, got {s_target!r}")
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise InputError(f"frequency must be positive, got {f!r}")
    omega = cpm_to_rad_s(f)
    a_c, b_c = _moebius(plant, omega)
    aa = np.abs(a_c) ** 2
    bb = np.abs(b_c) ** 2
    beta = np.real(a_c * np.conj(b_c))
    num = 2.0 * plant.crank_throw_in * plant.m1 * omega**2  # stroke = num / sqrt(q(t))
    m3 = float(plant.m3) if plant.m3 is not None else 0.0
    scale = (plant.m1 + plant.m2) * omega * (m3 * omega**2 + plant.k)
    flat = np.abs(a_c) <= _FLAT_RTOL * scale
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rigid = num / np.sqrt(bb)
        # supremum over t = 1/C >= 0 of num / sqrt(q(t))
        qmin = np.where(beta < 0, bb - beta**2 / np.where(flat, 1.0, aa), bb)
        bound = np.where(qmin > 0, num / np.sqrt(np.maximum(qmin, 0.0)), np.inf)
        c_at_bound = np.where(beta < 0, aa / -np.where(beta < 0, beta, -1.0), np.inf)
        qq = (num / s_target) ** 2  # target q
        disc = beta**2 + aa * (qq - bb)
        sq = np.sqrt(np.maximum(disc, 0.0))
        # t_plus: larger root of aa t^2 + 2 beta t + (bb - qq) = 0, in a cancellation-free form
        t_plus = np.where(beta < 0, (-beta + sq) / np.where(flat, 1.0, aa),
                          (qq - bb) / (beta + sq))
        t_minus = (bb - qq) / (np.where(flat, 1.0, aa) * t_plus)
        above = (s_target > bound) | (disc < 0)
        two = ~above & (beta < 0) & (qq < bb) & (t_minus > 0)
        zero = s_target == 0
        c_main = np.where(above | flat, np.nan, 1.0 / t_plus)  # the smaller C (larger t)
        c_main = np.where(zero, 0.0, c_main)
        c_alt = np.where(two & ~zero & ~flat, 1.0 / np.where(two, t_minus, 1.0), np.nan)
    status = np.full(f.shape, STATUS_OK, dtype="<U24")
    status[two] = STATUS_TWO
    status[above] = STATUS_ABOVE
    status[zero] = STATUS_ZERO
    status[flat & ~zero] = STATUS_FLAT
    # an exact hit of the rigid limit (C = inf) is "ok" with C = inf; the bound itself for a
    # monotone curve is not attained by any finite C
    return InverseResult(
        plant=plant, freq_cpm=f, stroke_target_pp_in=s_target,
        damping_lb_s_in=np.asarray(c_main, dtype=float),
        damping_alt_lb_s_in=np.asarray(c_alt, dtype=float),
        bound_pp_in=np.asarray(bound, dtype=float),
        rigid_limit_pp_in=np.asarray(rigid, dtype=float),
        damping_at_bound_lb_s_in=np.asarray(c_at_bound, dtype=float),
        status=status,
    )


def damping_band(plant: Plant, freq_cpm: ArrayLike, stroke_pp_in: ArrayLike,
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
