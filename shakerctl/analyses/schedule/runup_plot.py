"""The figure of a run-up valve program (:class:`.runup.RunupProgram`).

Stroke (the gauge's ``max - min`` per crank revolution) against time and against crank speed,
with and without the program, the limit, the valve angle, and the constant machine's run-up
transient beside it (no valve: its stroke through the resonance is what it is).

References
----------
Affeldt, H. A., Brown, G. K. & Gerrish, J. B. (1989). J. agric. Engng Res. 44 (start-up and
shut-down displacements of a trunk shaker on cherry trees).
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Test Apparatus (the stroke gauge).
"""

from __future__ import annotations

from typing import Any


def runup_figure(res: Any) -> Any:
    """A :class:`.runup.RunupProgram`'s four panels: stroke vs time, stroke vs crank speed,
    the valve angle, the constant machine."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 7.0), layout="constrained")
    (ax_t, ax_w), (ax_v, ax_c) = fig.subplots(2, 2)
    chk = res.check
    what = "run-up" if res.to_cpm > res.from_cpm else "coast-down"
    for ax, x, xlabel in ((ax_t, res.rev_t_s, "time (s)"),
                          (ax_w, res.rev_speed_cpm, "crank speed (cpm)")):
        ax.plot(x, chk.pp_in_uncontrolled, "C3.-", ms=3, lw=0.8,
                label=f"valve held at {res.operating_valve_deg:.1f} deg")
        ax.plot(x, chk.pp_in, "C0.-", ms=3, lw=0.8, label="valve program")
        ax.axhline(res.stroke_limit_in, color="k", ls="--", lw=1.0, label="stroke limit")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("beam stroke, peak-to-peak (in)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    ax_t.set_title(f"Machine {res.machine}: {what} {res.from_cpm:g} -> {res.to_cpm:g} cpm in "
                   f"{res.ramp_s:g} s\n({chk.model} model; peak {chk.peak_pp_in:.2f} vs "
                   f"{chk.peak_pp_in_uncontrolled:.2f} in)", fontsize=9)
    ax_w.set_title(f"steady peak with the valve held: {res.steady_peak_pp_in_uncontrolled:.2f} in "
                   f"at {res.steady_peak_cpm_uncontrolled:.0f} cpm", fontsize=9)
    ax_v.plot(res.t_knots_s, res.valve_deg, "C0-", label="valve program")
    ax_v.axhline(res.operating_valve_deg, color="C3", ls=":", label="operating setting")
    ax_v.set_xlabel("time (s)")
    ax_v.set_ylabel("valve angle (deg)")
    ax_v.set_title(f"max rate {res.max_rate_deg_s:.1f} deg/s (limit "
                   f"{res.rate_limit_deg_s:g} deg/s)", fontsize=9)
    ax_v.grid(True, alpha=0.3)
    ax_v.legend(loc="lower right", fontsize=8)
    if res.constant_pp_in is not None:
        ax_c.plot(res.rev_t_s, res.constant_pp_in, "C2.-", ms=3, lw=0.8,
                  label="constant machine (no valve)")
        ax_c.plot(res.rev_t_s, res.linear.pp_in, "C0-", lw=0.8, alpha=0.6,
                  label="variable machine, program (linear)")
        ax_c.axhline(res.stroke_limit_in, color="k", ls="--", lw=1.0)
        ax_c.set_title(f"constant machine, same {what}: peak "
                       f"{float(res.constant_pp_in.max()):.2f} in", fontsize=9)
        ax_c.legend(loc="upper right", fontsize=8)
    else:
        ax_c.text(0.5, 0.5, "the scenario has no constant machine", ha="center",
                  transform=ax_c.transAxes)
    ax_c.set_xlabel("time (s)")
    ax_c.set_ylabel("beam stroke, peak-to-peak (in)")
    ax_c.grid(True, alpha=0.3)
    return fig
