"""The result of `shakerctl control`: :class:`StrokeControl` (JSON summary, CSV)."""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.control.design import GainTable, PointDesign
from shakerctl.analyses.control.simulation import Run
from shakerctl.io import write_atomic

Arr = NDArray[np.float64]


@dataclass(frozen=True)
class CaseRun:
    """One plant (nominal or mismatched): the open-loop schedule and the closed loop on it."""

    name: str
    damping_scale: float
    params_shift_stderr: float  #: fitted parameters moved by this many standard errors
    params: dict[str, dict[str, float]]
    open_loop: Run
    closed_loop: Run
    rms_error_rel_open: float
    rms_error_rel_closed: float

    def summary(self) -> dict[str, Any]:
        return {"name": self.name, "damping_scale": self.damping_scale,
                "params_shift_stderr": self.params_shift_stderr, "params": self.params,
                "rms_error_rel_open": self.rms_error_rel_open,
                "rms_error_rel_closed": self.rms_error_rel_closed,
                "max_rate_deg_s_open": self.open_loop.max_rate_deg_s,
                "max_rate_deg_s_closed": self.closed_loop.max_rate_deg_s}


@dataclass(frozen=True)
class StrokeControl:
    """Closed-loop stroke control of one machine for a stroke ramp.

    ``points`` are the scheduled operating points (design and python-control margins);
    ``between`` the loops at the strokes midway between them with the interpolated gains;
    ``cases[0]`` is the nominal plant, the others the mismatched ones.
    """

    machine: str
    freq_cpm: float
    model: str  #: "linear" or "extended" (the verification model)
    ramp: tuple[float, float, float]
    hold_s: float
    reachable_pp_in: tuple[float, float]
    end_pp_in: float
    rate_limit_deg_s: float
    detector_tau_s: float
    dead_time_s: float
    interval_s: float
    points: tuple[PointDesign, ...]
    between: tuple[PointDesign, ...]
    gains: GainTable
    cases: tuple[CaseRun, ...]
    target_t_s: Arr
    target_pp_in: Arr
    schedule_t_s: Arr
    schedule_valve_deg: Arr
    run_s: float
    model_detail: dict[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def mismatched(self) -> tuple[CaseRun, ...]:
        return self.cases[1:]

    @property
    def gain_margin_db(self) -> float:
        return float(min(p.gain_margin_db for p in self.points))

    @property
    def phase_margin_deg(self) -> float:
        return float(min(p.phase_margin_deg for p in self.points))

    @property
    def crossover_hz(self) -> float:
        """The lowest gain crossover over the operating points (the slowest loop)."""
        return float(min(p.crossover_hz for p in self.points))

    @property
    def max_rate_deg_s(self) -> float:
        return float(max(c.closed_loop.max_rate_deg_s for c in self.cases))

    @property
    def rms_error_rel_closed(self) -> float:
        """Worst over the mismatched plants."""
        return float(max(c.rms_error_rel_closed for c in self.mismatched))

    @property
    def rms_error_rel_open(self) -> float:
        """Worst over the mismatched plants."""
        return float(max(c.rms_error_rel_open for c in self.mismatched))

    def summary(self) -> dict[str, Any]:
        """Plain JSON-ready dict."""
        nominal = self.cases[0]
        return {
            "machine": self.machine, "freq_cpm": self.freq_cpm, "model": self.model,
            "model_detail": dict(self.model_detail),
            "target": {"start": self.ramp[0], "end": self.ramp[1], "seconds": self.ramp[2],
                       "hold_s": self.hold_s},
            "reachable_pp_in": list(self.reachable_pp_in),
            "gain_margin_db": self.gain_margin_db,
            "phase_margin_deg": self.phase_margin_deg,
            "crossover_hz": self.crossover_hz,
            "rms_error_rel_closed": self.rms_error_rel_closed,
            "rms_error_rel_open": self.rms_error_rel_open,
            "max_rate_deg_s": self.max_rate_deg_s,
            "rate_limit_deg_s": self.rate_limit_deg_s,
            "mismatch": [c.summary() for c in self.mismatched],
            "nominal": nominal.summary(),
            "controller": {
                "type": "PI, gain-scheduled on the target stroke, plus the schedule's valve "
                        "program as feedforward",
                "interval_s": self.interval_s,
                "detector_tau_s": self.detector_tau_s,
                "dead_time_s": self.dead_time_s,
                "anti_windup": "back-calculation, t_t = kp / ki (at least one interval)",
                "gains": self.gains.rows(),
            },
            "operating_points": [p.summary() for p in self.points],
            "between_points": [{k: v for k, v in p.summary().items() if k != "plant"}
                               for p in self.between],
            "run_s": self.run_s,
            "notes": list(self.notes),
        }

    def csv_text(self) -> str:
        """One row per revolution: the target and each case's stroke, open and closed loop."""
        cols = ["t_s", "target_pp_in"]
        data = [self.cases[0].closed_loop.cycle_t_s, self.target_pp_in]
        for c in self.cases:
            key = c.name.replace(" ", "_")
            cols += [f"{key}_open_pp_in", f"{key}_closed_pp_in"]
            data += [c.open_loop.cycle_pp_in, c.closed_loop.cycle_pp_in]
        n = min(len(d) for d in data)
        buf = io.StringIO()
        buf.write(",".join(cols) + "\n")
        for i in range(n):
            buf.write(",".join(f"{float(d[i]):.6g}" for d in data) + "\n")
        return buf.getvalue()

    def write_csv(self, path: str | Path) -> Path:
        return write_atomic(path, self.csv_text())
