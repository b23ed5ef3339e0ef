"""Report text of numbers and field names: one format per quantity, headers in words.

:func:`fmt` is the one number formatter of the report; the format follows the quantity a
field holds (:func:`quantity`): strokes to 0.0001 in, accelerations to 0.1 in/s^2, relative
residuals in percent, settings as set.  :func:`label` turns a field name into a header.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

SIG = 4

SETTINGS = ("freq_cpm", "spring_lb_in", "added_weight_lb", "valve_deg")
"""Fields that are settings of a test point: shown as set (``325``, ``457.5``)."""


VARIANTS = ("_uncontrolled", "_open", "_closed")
"""Field endings naming the run a quantity is of (valve held, open and closed loop)."""


def quantity(field_name: str) -> str:
    """The kind of quantity a field holds, which sets its format.

    ``setting``, ``stroke`` (in), ``accel`` (in/s^2), ``relative`` (a fraction, shown in
    percent), ``seconds``, ``32nds``, ``decibels`` (to 0.1 dB) or ``number`` (4 significant
    digits).
    """
    f = field_name
    for tail in VARIANTS:  # the same quantity of another run: formatted alike
        if f.endswith(tail):
            f = f[: -len(tail)]
            break
    if f.endswith("_db"):
        return "decibels"
    if "_deg_s" in f:
        return "seconds"  # a valve rate: 3 significant digits, as a time
    if "_per_" in f:
        return "number"  # a gain (deg per in)
    if f in SETTINGS or f.endswith(("_cpm", "_deg", "_lo", "_hi")) and "damping" not in f:
        return "setting"
    if f.endswith("_in_s2"):
        return "accel"
    if "rel" in f.split("_") or f.endswith("_rel"):
        return "relative"
    if f.endswith("_32nds"):
        return "32nds"
    if f.endswith("_in") and not f.endswith(("_lb_s_in", "_lb_in", "_lb_s2_in")):
        return "stroke"
    if f.endswith("_s") and not f.endswith("_lb_s"):
        return "seconds"
    return "number"


def fmt(value: Any, field_name: str = "", sig: int = SIG) -> str:
    """One number as report text, in the format of its quantity (:func:`quantity`).

    Without a field name: ``sig`` significant digits, no exponent between 1e-3 and 1e6.
    ``None`` and non-finite values show as an em dash; booleans as yes/no; strings as is.
    """
    if value is None:
        return "\u2014"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, str):
        return value
    if isinstance(value, int | np.integer):
        return str(int(value))
    v = float(value)
    if not math.isfinite(v):
        return "\u2014"
    kind = quantity(field_name) if field_name else "number"
    if kind == "setting":
        text = f"{v:.2f}".rstrip("0").rstrip(".")
    elif kind == "stroke":
        text = f"{v:.4f}"
    elif kind in ("accel", "decibels"):
        text = f"{v:.1f}"
    elif kind == "32nds":
        text = f"{v:.2f}"
    elif kind == "relative":
        return _percent(v)
    elif kind == "seconds":
        return _significant(v, 3)
    else:
        return _significant(v, sig)
    return "0" if float(text) == 0.0 else text


def _significant(v: float, sig: int) -> str:
    if v == 0.0:
        return "0"
    a = abs(v)
    if 1e-3 <= a < 1e6:
        decimals = max(sig - 1 - math.floor(math.log10(a)), 0)
        text = f"{v:.{decimals}f}"
        return "0" if float(text) == 0.0 else text
    return f"{v:.{sig - 1}e}"


def _percent(v: float) -> str:
    """A fraction in percent, 3 significant digits (at least 2 decimals)."""
    p = 100.0 * v
    if p == 0.0:
        return "0 %"
    decimals = max(3 - 1 - math.floor(math.log10(abs(p))), 0)
    return f"{p:.{min(decimals, 4)}f} %"


LABELS: dict[str, str] = {
    "freq_cpm": "crank speed (cpm)",
    "spring_lb_in": "beam spring K (lb/in)",
    "added_weight_lb": "added weight (lb)",
    "valve_deg": "valve angle (deg)",
    "damping_lb_s_in": "damping C (lb-s/in)",
    "stroke_pp_in": "stroke p-p (in)",
    "accel_0p_in_s2": "acceleration 0-p (in/s^2)",
    "phase_deg": "phase, beam vs crank (deg)",
    "stroke_thesis_pp_in": "stroke, thesis (in)",
    "stroke_model_pp_in": "stroke, this model (in)",
    "stroke_residual_in": "stroke residual, thesis - model (in)",
    "accel_thesis_0p_in_s2": "acceleration, thesis (in/s^2)",
    "accel_model_0p_in_s2": "acceleration, this model (in/s^2)",
    "accel_rel_residual": "acceleration residual, thesis - model",
    "damping_thesis_lb_s_in": "C printed (lb-s/in)",
    "stroke_measured_pp_in": "stroke, measured (in)",
    "stroke_from_printed_pp_in": "stroke with printed C (in)",
    "residual_in": "stroke residual, measured - with printed C (in)",
    "residual_32nds": "residual (1/32 in steps)",
    "damping_inverse_lb_s_in": "C from measured stroke (lb-s/in)",
    "damping_rel_deviation": "C from measured / printed - 1",
    "inverse_status": "inverse",
    "consistent_printed": "within printed precision",
    "apparent_freq_cpm": "crank speed the printed C fits (cpm)",
    "stroke_td_pp_in": "stroke, simulation (in)",
    "stroke_frf_pp_in": "stroke, frequency response (in)",
    "accel_td_0p_in_s2": "acceleration, simulation (in/s^2)",
    "accel_frf_0p_in_s2": "acceleration, frequency response (in/s^2)",
    "stroke_model_residual_in": "stroke residual, measured - model (in)",
    "accel_log_ratio": "acceleration, ln(measured / model)",
    "stroke_thesis_residual_in": "stroke residual, measured - thesis (in)",
    "accel_measured_0p_in_s2": "acceleration, measured (in/s^2)",
    "accel_model_rel_residual": "acceleration residual, measured - model",
    "accel_thesis_rel_residual": "acceleration residual, measured - thesis",
    "damping_valve_lb_s_in": "C from the valve law (lb-s/in)",
    "stroke_valve_pp_in": "stroke with the valve law (in)",
    "accel_valve_0p_in_s2": "acceleration with the valve law (in/s^2)",
    "stroke_bound_pp_in": "largest viscous stroke (in)",
    "explanation": "explanation",
    "note": "note",
    "points": "points",
    "mean_rel_residual": "mean stroke residual, measured - with printed C (relative)",
    "apparent_freq_min": "fitting crank speed, lowest (cpm)",
    "apparent_freq_max": "fitting crank speed, highest (cpm)",
    "common_freq_lo": "common band from (cpm)",
    "common_freq_hi": "common band to (cpm)",
    "common_freq_exists": "common band exists",
    "nominal_in_common_band": "nominal speed in the band",
    "stroke_rms_in": "stroke RMS residual (in)",
    "accel_log_rms": "acceleration RMS log residual",
    "cv_stroke_rms_in": "cross-validated stroke RMS residual (in)",
    "score": "score",
    "score_tolerance": "score reproducible to +/-",
    "effect": "cause",
    "params": "fitted parameters",
    "stroke_rms_ratio": "stroke RMS, baseline / extended",
    "accel_log_rms_ratio": "acceleration log RMS, baseline / extended",
    "cv_stroke_rms_ratio": "cross-validated stroke RMS, baseline / extended",
    "rms_error_in": "RMS tracking error (in)",
    "rms_error_rel": "RMS tracking error / end stroke",
    "max_error_in": "largest error (in)",
    "max_rate_deg_s": "largest slew rate (deg/s)",
    "t_s": "time (s)",
    "model": "verification model",
    "profile": "ramp profile",
    "target_start_pp_in": "target start (in p-p)",
    "target_end_pp_in": "target end (in p-p)",
    "ramp_s": "ramp (s)",
    "hold_s": "hold (s)",
    "reachable_low_pp_in": "reachable, lowest (in p-p)",
    "reachable_high_pp_in": "reachable, highest (in p-p)",
    "rate_limit_deg_s": "slew limit (deg/s)",
    "solver": "solver",
    "scp_iterations": "SCP iterations",
    "status": "status",
    "program": "program",
    "target_pp_in": "target stroke (in)",
    "predicted_pp_in": "predicted stroke (in)",
    "simulated_pp_in": "simulated stroke (in)",
    "valve_low_deg": "valve angle of the lowest (deg)",
    "valve_high_deg": "valve angle of the highest (deg)",
    "accel_gain": "acceleration gain",
    "hydraulic_stiffness_lb_in": "oil stiffness in series with the valve (lb/in)",
    "support_stiffness_lb_in": "stiffness of the beam's restraint to ground (lb/in)",
    "throw_scale": "crank throw over its printed value",
    "gap_in": "crank-link clearance (in)",
    "contact_stiffness_lb_in": "contact stiffness (lb/in)",
    "rod_length_in": "connecting-rod length (in)",
    "friction_lb": "dry friction force (lb)",
    "hitch_stiffness_lb_in": "hitch stiffness (lb/in)",
    "hitch_mass_lb_s2_in": "mass moving with the housing on the hitch (lb-s^2/in)",
    "block_mass_scale": "added blocks' effective mass over their weight / g",
    "bracket_hz": "resonance of the accelerometer's mount (Hz)",
    "gain_margin_db": "gain margin (dB)",
    "phase_margin_deg": "phase margin (deg)",
    "crossover_hz": "gain crossover (Hz)",
    "point_stroke_pp_in": "stroke at the operating point, p-p (in)",
    "kp_deg_per_in": "proportional gain (deg per in)",
    "ki_deg_per_in_s": "integral gain (deg per in-s)",
    "stable": "closed loop stable",
    "rms_error_rel_closed": "RMS error / end stroke, closed loop",
    "rms_error_rel_open": "RMS error / end stroke, open-loop program",
    "max_rate_deg_s_closed": "largest valve rate, closed loop (deg/s)",
    "max_rate_deg_s_open": "largest valve rate, open-loop program (deg/s)",
    "interval_s": "controller interval (s)",
    "dead_time_s": "dead time in the loop (s)",
    "detector_tau_s": "stroke smoothing time constant (s)",
    "peak_stroke_pp_in": "peak stroke with the valve program, p-p (in)",
    "peak_stroke_pp_in_uncontrolled": "peak stroke with the valve held, p-p (in)",
    "constant_machine_peak_pp_in": "peak stroke of the constant machine, p-p (in)",
    "stroke_limit_in": "stroke limit, p-p (in)",
    "reachable": "limit met",
    "operating_valve_deg": "valve's operating setting (deg)",
    "operating_stroke_pp_in": "steady stroke at the operating speed, p-p (in)",
    "steady_peak_pp_in_uncontrolled": "largest steady stroke with the valve held, p-p (in)",
    "steady_peak_cpm_uncontrolled": "crank speed of that steady stroke (cpm)",
    "periodic_points": "periodic",
    "stable_points": "stable",
    "unstable_points": "unstable",
    "jump_points": "jumps",
    "largest_stroke_difference_rel": "largest stroke difference, fitted / linear - 1",
    "stroke_linear_pp_in": "stroke, linear model p-p (in)",
    "stroke_fitted_pp_in": "stroke, fitted model p-p (in)",
    "stroke_difference_rel": "fitted / linear - 1",
    "table4_worst_stroke_error_in": "Table 4: largest stroke residual (in)",
    "table4_worst_accel_rel_error": "Table 4: largest acceleration residual",
    "tables56_worst_damping_rel_deviation": "Tables 5-6: largest C difference, inverse vs "
                                            "printed",
    "tables56_worst_stroke_deviation_in": "Tables 5-6: largest stroke residual with the "
                                          "printed C (in)",
    "table7_worst_stroke_td_vs_thesis_in": "Table 7: largest stroke difference, simulation vs "
                                           "thesis (in)",
    "table7_worst_stroke_td_vs_frf_rel": "Table 7: largest stroke difference, simulation vs "
                                         "frequency response",
    "table7_worst_accel_td_vs_frf_rel": "Table 7: largest acceleration difference, "
                                        "simulation vs frequency response",
}

_UNITS = (("_pp_in", " p-p (in)"), ("_0p_in_s2", " 0-p (in/s^2)"), ("_in_s2", " (in/s^2)"),
          ("_lb_s2_in", " (lb-s^2/in)"), ("_lb_s_in", " (lb-s/in)"), ("_lb_in", " (lb/in)"),
          ("_cpm", " (cpm)"),
          ("_deg_s", " (deg/s)"), ("_deg", " (deg)"), ("_lb", " (lb)"), ("_in", " (in)"),
          ("_s", " (s)"))


def label(field_name: str) -> str:
    """The header of a field: plain words and its unit (``stroke p-p (in)``)."""
    if field_name in LABELS:
        return LABELS[field_name]
    text = field_name
    unit = ""
    for suffix, u in _UNITS:
        if text.endswith(suffix):
            text, unit = text[: -len(suffix)], u
            break
    text = re.sub(r"\brel\b", "relative", text.replace("_", " ")).strip()
    return (text + unit).strip()
