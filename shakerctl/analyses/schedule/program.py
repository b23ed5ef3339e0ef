"""The valve programs: the convex (sequential convex programming) schedule and the naive one.

Decision variable: the valve angle at knots ``t_k = k h`` (``h`` half a crank revolution),
piecewise linear in between, so the slew limit ``|theta_{k+1} - theta_k| <= rate h`` holds at
every instant.  Each iteration linearises the envelope model (:mod:`.envelope`) around the
current schedule, ``pp ~ pp_i + J (theta - theta_i)``, and solves the DCP quadratic program

    minimise   mean(((pp_i + J d - r) / r_end)^2)
               + mu1 mean((D1 theta / (rate h))^2) + mu2 mean((D2 theta / (rate h))^2)
    subject to 0 <= theta <= max_deg,  |D1 theta| <= rate h,  |theta - theta_i| <= Delta,
               theta_0 within the angles whose steady stroke is the start stroke (+/- 2 %)

in cvxpy (Clarabel by default); the step is accepted when the true (envelope) cost drops,
and the trust region ``Delta`` grows or shrinks as in standard SCP.  Angles past full closure
(``closed_deg``, where the damping no longer changes) are parked at closure at the end.  The
start is the naive program, so the result is never worse than it in the model's cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from shakerctl.analyses.schedule.envelope import LpvEnvelope, predict
from shakerctl.model.params import ValveParams

MU_RATE = 1e-5  #: weight of the first-difference (rate) penalty
MU_SMOOTH = 1e-3  #: weight of the second-difference (smoothness) penalty


def naive_program(target_pp: NDArray[np.float64], map_deg: NDArray[np.float64],
                  map_pp: NDArray[np.float64], step_deg: float) -> NDArray[np.float64]:
    """Invert the steady-state stroke(angle) map point by point, then clip to the slew limit."""
    want = np.interp(target_pp, map_pp, map_deg)
    out = np.empty_like(want)
    out[0] = want[0]
    for k in range(1, want.shape[0]):
        out[k] = out[k - 1] + np.clip(want[k] - out[k - 1], -step_deg, step_deg)
    return out


@dataclass(frozen=True)
class ScpResult:
    theta: NDArray[np.float64]
    predicted_pp: NDArray[np.float64]
    iterations: int
    cost: float
    cost_start: float
    solver: str
    status: str


def _cost(pp: NDArray[np.float64], theta: NDArray[np.float64], target: NDArray[np.float64],
          scale: float, step_deg: float) -> float:
    e = (pp - target) / scale
    d1 = np.diff(theta) / step_deg
    d2 = np.diff(theta, 2) / step_deg
    return float(np.mean(e**2) + MU_RATE * np.mean(d1**2)
                 + MU_SMOOTH * (np.mean(d2**2) if d2.size else 0.0))


def scp_program(model: LpvEnvelope, valve: ValveParams, target: NDArray[np.float64],
                h: float, step_deg: float, theta_start: NDArray[np.float64],
                solver: str = "CLARABEL", max_iter: int = 15, tol: float = 1e-4,
                substeps: int = 1,
                start_range: tuple[float, float] | None = None) -> ScpResult:
    """Sequential convex programming from ``theta_start`` (see the module docstring).

    ``start_range``: bounds on the first angle (the shaker runs in the steady state of the
    start stroke before the ramp begins, so the program cannot pre-position the valve beyond
    the angles that give that stroke); None leaves it free.
    """
    n = target.shape[0]
    scale = float(max(abs(target[-1]), 1e-6))
    hi = float(valve.max_deg)

    def qp(jac: NDArray[np.float64], offset: NDArray[np.float64], center: NDArray[np.float64],
           radius: float) -> tuple[cp.Problem, cp.Variable]:
        # a fresh problem per iteration with the (causal, lower-triangular) Jacobian as a sparse
        # constant: faster to canonicalise and solve than a dense DPP parameter
        th_var = cp.Variable(n)
        jac_sp = sparse.csr_matrix(np.where(np.abs(jac) > 1e-12 * np.abs(jac).max(), jac, 0.0))
        d1 = cp.diff(th_var) / step_deg
        objective = (cp.sum_squares(jac_sp @ th_var + offset) / n
                     + MU_RATE * cp.sum_squares(d1) / max(n - 1, 1))
        if n > 2:
            d2 = cp.diff(th_var, 2) / step_deg
            objective = objective + MU_SMOOTH * cp.sum_squares(d2) / (n - 2)
        cons = [th_var >= 0.0, th_var <= hi, cp.abs(cp.diff(th_var)) <= step_deg,
                cp.abs(th_var - center) <= radius]
        if start_range is not None:
            cons += [th_var[0] >= start_range[0], th_var[0] <= start_range[1]]
        return cp.Problem(cp.Minimize(objective), cons), th_var

    theta = np.clip(theta_start.astype(float), 0.0, hi)
    run = predict(model, valve, theta, h, with_jac=True, substeps=substeps)
    cost = _cost(run.pp_in, theta, target, scale, step_deg)
    cost0 = cost
    delta = 8.0
    it = 0
    status = "optimal"
    for it in range(1, max_iter + 1):  # noqa: B007
        assert run.jac is not None
        prob, th_var = qp(run.jac / scale, (run.pp_in - run.jac @ theta - target) / scale,
                          theta, delta)
        try:
            prob.solve(solver=solver)
        except cp.error.SolverError:
            status = "solver_error"
            break
        if th_var.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
            status = str(prob.status)
            break
        cand = np.clip(np.asarray(th_var.value, dtype=float), 0.0, hi)
        if start_range is not None:
            cand[0] = float(np.clip(cand[0], start_range[0], start_range[1]))
        # re-impose the slew limit exactly (the solver's tolerance may exceed it by ~1e-8)
        for k in range(1, n):
            cand[k] = cand[k - 1] + np.clip(cand[k] - cand[k - 1], -step_deg, step_deg)
        new = predict(model, valve, cand, h, with_jac=True, substeps=substeps)
        new_cost = _cost(new.pp_in, cand, target, scale, step_deg)
        predicted_drop = cost - float(prob.value)
        actual_drop = cost - new_cost
        if actual_drop > 0.0:
            ratio = actual_drop / max(predicted_drop, 1e-300)
            theta, run, old, cost = cand, new, cost, new_cost
            delta = min(delta * 2.0, hi) if ratio > 0.5 else delta
            if old - cost < tol * old:
                break
        else:
            delta /= 4.0
            if delta < 1e-3:
                break
    # past full closure the angle has no effect (C is flat): park it at closure (clipping is
    # 1-Lipschitz, so the slew limit still holds and the damping is unchanged)
    theta = np.minimum(theta, valve.closed_deg)
    return ScpResult(theta, run.pp_in, it, cost, cost0, solver, status)
