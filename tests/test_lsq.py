"""The surrogate fits' bounded least squares (:mod:`shakerctl.analyses.diagnose.lsq`) against
closed forms and ``scipy.optimize.least_squares``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares, lsq_linear

from shakerctl.analyses.diagnose.lsq import box_least_squares


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 6), extra=st.integers(0, 30))
def test_linear_problems_reach_the_bounded_optimum(seed: int, n: int, extra: int) -> None:
    """``||A x - b||^2`` on a box is convex: its minimum cost (scipy's ``lsq_linear``, an
    active-set solver run to machine precision) is reached to 1e-9 relative, at the bounds
    where the unconstrained optimum lies outside."""
    rng = np.random.default_rng(seed)
    m = n + extra
    a = rng.normal(size=(m, n)) * rng.uniform(0.1, 10.0, n)
    b = rng.normal(size=m) * 3.0
    lo, hi = -rng.uniform(0.0, 1.0, n), rng.uniform(0.0, 1.0, n)
    ref = lsq_linear(a, b, bounds=(lo, hi), method="bvls", tol=1e-14)
    got = box_least_squares(lambda x: (a @ x - b, a), np.zeros(n), lo, hi,
                            ftol=1e-14, xtol=1e-14, gtol=1e-12, max_nfev=500)
    c_ref = float(ref.fun @ ref.fun)
    assert got.cost <= c_ref * (1.0 + 1e-9) + 1e-12
    assert np.all(got.x >= lo) and np.all(got.x <= hi)


def test_rosenbrock_inside_and_against_a_bound() -> None:
    """Rosenbrock's valley: the minimum (1, 1) inside the box; with ``x_1 <= 0.5`` the
    bounded minimum on the bound, where scipy's trust-region reflective method finds it."""
    def rosen(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]])
        j = np.array([[-20.0 * x[0], 10.0], [-1.0, 0.0]])
        return r, j

    inside = box_least_squares(rosen, np.array([-1.2, 1.0]), np.array([-2.0, -2.0]),
                               np.array([2.0, 2.0]), max_nfev=500)
    np.testing.assert_allclose(inside.x, [1.0, 1.0], atol=1e-6)
    lo, hi = np.array([-2.0, -2.0]), np.array([0.5, 2.0])
    bounded = box_least_squares(rosen, np.array([-1.2, 1.0]), lo, hi, max_nfev=500)
    ref = least_squares(lambda x: rosen(x)[0], [-1.2, 1.0], jac=lambda x: rosen(x)[1],
                        bounds=(lo, hi), xtol=1e-12, ftol=1e-12, gtol=1e-12)
    assert bounded.x[0] == 0.5  # held at its bound, not near it
    assert bounded.x[1] == pytest.approx(0.25, abs=1e-6)
    assert bounded.cost == pytest.approx(float(ref.fun @ ref.fun), rel=1e-8)


def test_a_start_outside_the_box_is_moved_in_and_a_flat_problem_stops() -> None:
    got = box_least_squares(lambda x: (x - 3.0, np.eye(2)), np.array([5.0, -5.0]),
                            np.zeros(2), np.ones(2))
    np.testing.assert_array_equal(got.x, [1.0, 1.0])  # the nearest corner
    assert got.status == "gtol"
    flat = box_least_squares(lambda x: (np.ones(3), np.zeros((3, 2))), np.array([0.3, 0.4]),
                             np.zeros(2), np.ones(2))
    np.testing.assert_array_equal(flat.x, [0.3, 0.4])
    assert flat.nfev == 1


def test_a_start_next_to_a_bound_moves_to_the_inner_optimum() -> None:
    """A one-parameter fit started 1e-9 inside a bound (a table's edge node, clipped in) with
    its optimum inside the box reaches the optimum (a step scaled by the distance to the bound
    would stall at the start)."""
    got = box_least_squares(lambda x: (np.array([3.0 * (x[0] - 0.37), 1.0]),
                                       np.array([[3.0], [0.0]])),
                            np.array([1e-9]), np.zeros(1), np.ones(1))
    assert got.x[0] == pytest.approx(0.37, abs=1e-9)
    assert got.cost == pytest.approx(1.0, abs=1e-12)
