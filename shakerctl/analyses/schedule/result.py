"""The one result object of `shakerctl schedule`: :class:`ValveSchedule`."""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.io import write_atomic

FArray = NDArray[np.float64]

CSV_COLUMNS = ("t_s", "valve_deg", "target_pp_in", "predicted_pp_in", "simulated_pp_in",
               "naive_valve_deg", "naive_simulated_pp_in")


@dataclass(frozen=True)
class ProgramStats:
    """Tracking of one valve program, simulated (after the first two shaking cycles)."""

    rms_error_in: float
    rms_error_rel: float
    max_error_in: float
    max_rate_deg_s: float
    solve_s: float

    def summary(self) -> dict[str, float]:
        return {"rms_error_in": self.rms_error_in, "rms_error_rel": self.rms_error_rel,
                "max_error_in": self.max_error_in, "max_rate_deg_s": self.max_rate_deg_s,
                "solve_s": self.solve_s}


@dataclass(frozen=True)
class ValveSchedule:
    """A valve program for a target stroke ramp, verified in a time-domain simulation.

    Knot arrays (``t_knots_s``, ``valve_deg``, ...) are the decision grid (half a crank
    revolution apart, angle piecewise linear between knots); ``cycle_*`` arrays are one value
    per shaking cycle (its mid-time), where the simulated stroke is read as max - min.
    ``machine`` names the scenario's machine whose valve is scheduled.
    """

    machine: str
    freq_cpm: float
    added_weight_lb: float
    spring_lb_in: float
    model: str
    profile: str
    requested_start_pp_in: float
    requested_end_pp_in: float
    start_pp_in: float  # scheduled (clipped to the reachable range)
    end_pp_in: float
    ramp_s: float
    hold_s: float
    reachable_pp_in: tuple[float, float]
    rate_limit_deg_s: float
    t_knots_s: FArray
    valve_deg: FArray
    target_knots_pp_in: FArray
    predicted_knots_pp_in: FArray
    naive_valve_deg: FArray
    naive_predicted_knots_pp_in: FArray
    cycle_t_s: FArray
    cycle_valve_deg: FArray
    cycle_target_pp_in: FArray
    cycle_predicted_pp_in: FArray
    cycle_simulated_pp_in: FArray
    cycle_naive_valve_deg: FArray
    cycle_naive_simulated_pp_in: FArray
    stats: ProgramStats
    naive_stats: ProgramStats
    solver: str
    solver_status: str
    scp_iterations: int
    status: str  # "optimal" | "clipped_to_reachable"
    unreachable: tuple[dict[str, Any], ...] = ()
    simulate_s: float = 0.0
    notes: tuple[str, ...] = field(default_factory=tuple)
    model_detail: dict[str, Any] = field(default_factory=dict)  # extended: effect, params

    # the flat summary keys
    @property
    def rms_error_in(self) -> float:
        return self.stats.rms_error_in

    @property
    def rms_error_rel(self) -> float:
        return self.stats.rms_error_rel

    @property
    def max_rate_deg_s(self) -> float:
        return self.stats.max_rate_deg_s

    @property
    def solve_s(self) -> float:
        return self.stats.solve_s

    def samples(self) -> list[dict[str, float]]:
        return [{"t_s": float(t), "valve_deg": float(a), "target_pp_in": float(r),
                 "predicted_pp_in": float(p), "simulated_pp_in": float(s)}
                for t, a, r, p, s in zip(self.cycle_t_s, self.cycle_valve_deg,
                                         self.cycle_target_pp_in, self.cycle_predicted_pp_in,
                                         self.cycle_simulated_pp_in, strict=True)]

    def summary(self) -> dict[str, Any]:
        """Plain JSON-ready dict (the flat summary keys, plus the naive program and details)."""
        return {
            "machine": self.machine,
            "freq_cpm": self.freq_cpm,
            "added_weight_lb": self.added_weight_lb,
            "spring_lb_in": self.spring_lb_in,
            "model": self.model,
            "model_detail": dict(self.model_detail),
            "profile": self.profile,
            "target": {"start": self.start_pp_in, "end": self.end_pp_in,
                       "seconds": self.ramp_s, "hold_s": self.hold_s,
                       "requested_start": self.requested_start_pp_in,
                       "requested_end": self.requested_end_pp_in},
            "reachable_pp_in": [self.reachable_pp_in[0], self.reachable_pp_in[1]],
            "rms_error_in": self.rms_error_in,
            "rms_error_rel": self.rms_error_rel,
            "max_error_in": self.stats.max_error_in,
            "max_rate_deg_s": self.max_rate_deg_s,
            "rate_limit_deg_s": self.rate_limit_deg_s,
            "solve_s": self.solve_s,
            "simulate_s": self.simulate_s,
            "solver": self.solver,
            "solver_status": self.solver_status,
            "scp_iterations": self.scp_iterations,
            "status": self.status,
            "unreachable": [dict(u) for u in self.unreachable],
            "naive": self.naive_stats.summary(),
            "notes": list(self.notes),
            "samples": self.samples(),
        }

    def csv_text(self) -> str:
        buf = io.StringIO()
        buf.write(",".join(CSV_COLUMNS) + "\n")
        rows = zip(self.cycle_t_s, self.cycle_valve_deg, self.cycle_target_pp_in,
                   self.cycle_predicted_pp_in, self.cycle_simulated_pp_in,
                   self.cycle_naive_valve_deg, self.cycle_naive_simulated_pp_in, strict=True)
        for row in rows:
            buf.write(",".join(f"{float(v):.6g}" for v in row) + "\n")
        return buf.getvalue()

    def write_csv(self, path: str | Path) -> Path:
        """One row per shaking cycle (atomic write)."""
        return write_atomic(path, self.csv_text())

    def plot(self) -> Any:
        """Target, predicted and simulated stroke, and the valve angle, against time."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8.0, 6.0), layout="constrained")
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        ax1.plot(self.t_knots_s, self.target_knots_pp_in, "k--", lw=1.2, label="target")
        ax1.plot(self.t_knots_s, self.predicted_knots_pp_in, "C0-", lw=1.2,
                 label="predicted (envelope model)")
        ax1.plot(self.cycle_t_s, self.cycle_simulated_pp_in, "C1o", ms=3,
                 label="simulated (per cycle)")
        ax1.plot(self.cycle_t_s, self.cycle_naive_simulated_pp_in, "C2x", ms=3,
                 label="naive program, simulated")
        lo, hi = self.reachable_pp_in
        ax1.axhspan(lo, hi, color="0.92", zorder=0, label="reachable")
        ax1.set_ylabel("stroke, peak-to-peak (in)")
        ax1.set_title(f"Valve schedule, {self.freq_cpm:g} cpm, {self.added_weight_lb:g} lb added, "
                      f"K = {self.spring_lb_in:g} lb/in ({self.status})")
        ax1.legend(loc="lower right", fontsize=8)
        ax1.grid(True, alpha=0.3)
        ax2.plot(self.t_knots_s, self.valve_deg, "C0-", label="schedule (SCP)")
        ax2.plot(self.t_knots_s, self.naive_valve_deg, "C2--", label="naive")
        ax2.set_xlabel("time (s)")
        ax2.set_ylabel("valve angle (deg)")
        ax2.legend(loc="lower right", fontsize=8)
        ax2.grid(True, alpha=0.3)
        return fig
