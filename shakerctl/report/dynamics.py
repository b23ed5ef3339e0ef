"""Report sections of the machine in motion: closed-loop stroke control along a ramp, and the
valve program for a run-up through the beam's resonance.

Like :mod:`shakerctl.report.fitted`: each builder runs the analysis through the entry point its
CLI command uses (``shakerctl control``, ``shakerctl schedule --runup``), keeps the result
object in the build context and renders only its ``summary()``, fields and figure.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from shakerctl.report import figures
from shakerctl.report.sections import Para, Section, figure, fmt, kv_table, table
from shakerctl.report.summary import machine_phrase, valved_machines

if TYPE_CHECKING:
    from shakerctl.report.context import Context

CONTROL_RAMP = (0.3, 1.4, 8.0)
"""The ramp the report's loop is designed for: the README's, as in the Valve schedule."""
CONTROL_FREQ_CPM = 408.0
RUNUP = (0.0, 408.0, 5.0)
"""The report's run-up: from rest to the operating speed (cpm, cpm, s)."""
RUNUP_LIMIT_IN = 2.5


def _g(value: Any) -> str:
    return f"{float(value):g}"


def mismatch_words(scale: float) -> str:
    """A plant of the verification in words: ``valve damping 30 % low``."""
    if abs(scale - 1.0) < 1e-12:
        return "valve as designed"
    off = f"{abs(scale - 1.0) * 100:.0f} %"
    return f"valve damping {off} {'low' if scale < 1.0 else 'high'}"


def mismatch_percent(res: Any) -> str:
    """The mismatch of the verification plants, ``30 %`` (the largest of them)."""
    return f"{max(abs(c.damping_scale - 1.0) for c in res.mismatched) * 100:.0f} %"


def each_valved(ctx: Context, sec: Section,
                build: Callable[[Context, Section, str, str], None]) -> Section:
    """``sec`` built by ``build(ctx, section, machine, tag)`` for every machine with a valve
    (:func:`.summary.valved_machines`): the first into ``sec`` itself, each other into a
    subsection under its name, ``tag`` (``.NAME``) keying its result and tables."""
    first, *others = valved_machines(ctx)
    build(ctx, sec, first, "")
    for machine in others:
        sub = Section(f"{sec.id}-{machine}", f"Machine {machine}")
        build(ctx, sub, machine, f".{machine}")
        sec.subsections.append(sub)
    return sec


def control_section(ctx: Context) -> Section:
    sec = Section("control", "Closed-loop stroke control")
    sec.sources.append("shakerctl.analyses.control.stroke_control -> StrokeControl")
    return each_valved(ctx, sec, _control)


def _control(ctx: Context, sec: Section, machine: str, tag: str) -> None:
    """The loop of :data:`CONTROL_RAMP` on ``machine``, into ``sec`` (``tag`` keys the result
    and tables of a machine after the first)."""
    from shakerctl.analyses.control import stroke_control
    from shakerctl.analyses.control_plot import control_figure

    start, end, seconds = CONTROL_RAMP
    who = machine_phrase(machine)
    res = ctx.get(f"control{tag}", lambda: stroke_control(
        CONTROL_RAMP, freq_cpm=CONTROL_FREQ_CPM, scenario=ctx.scenario, machine=machine))
    sm = res.summary()
    ramp_txt = f"{_g(start)}:{_g(end)}:{_g(seconds)}"
    flag = f" --machine {machine}" if tag else ""
    cmd = f"shakerctl control --ramp {ramp_txt} --freq {_g(CONTROL_FREQ_CPM)}{flag} --json"
    off = mismatch_percent(res)
    sec.add(Para(
        f"A feedback loop on the measured stroke for the ramp from {_g(start)} to {_g(end)} in "
        f"p-p over {_g(seconds)} s at {fmt(sm['freq_cpm'], 'freq_cpm')} cpm on {who}: "
        "the gauge's stroke over each revolution, smoothed over one "
        "revolution, is compared with the target and a proportional-integral controller "
        "corrects the valve on top of the open-loop program of the Valve schedule.  Its gains "
        "are designed at operating points along the ramp and interpolated between them "
        "according to the target stroke.  The loop is then simulated on the machine as "
        f"designed and on machines whose valve damps {off} less and {off} more than the valve "
        "law says (the controller and the program unaware), beside the open-loop program on "
        "the same machines."))
    sec.add(kv_table("Loop design and verification", [
        ("gain_margin_db", sm["gain_margin_db"]), ("phase_margin_deg", sm["phase_margin_deg"]),
        ("crossover_hz", sm["crossover_hz"]),
        ("rms_error_rel_closed", sm["rms_error_rel_closed"]),
        ("rms_error_rel_open", sm["rms_error_rel_open"]),
        ("max_rate_deg_s", sm["max_rate_deg_s"]), ("rate_limit_deg_s", sm["rate_limit_deg_s"]),
        ("interval_s", sm["controller"]["interval_s"]),
        ("dead_time_s", sm["controller"]["dead_time_s"]),
        ("detector_tau_s", sm["controller"]["detector_tau_s"]),
    ], f"margins: the smallest over the operating points; tracking errors: the worst of the "
       f"two mismatched valves; same numbers: {cmd}", f"control{tag}.summary"))
    cols = ("stroke_pp_in", "valve_deg", "kp_deg_per_in", "ki_deg_per_in_s", "gain_margin_db",
            "phase_margin_deg", "crossover_hz", "stable")
    sec.add(table("Margins per operating point", ["point_stroke_pp_in", *cols[1:]],
                  [[p[c] for c in cols] for p in sm["operating_points"]],
                  "gain and phase margins of the loop designed at each operating point "
                  "(python-control), ordered along the ramp", f"control{tag}.points"))
    between = sm["between_points"]
    if between:
        gm = min(b["gain_margin_db"] for b in between)
        pm = min(b["phase_margin_deg"] for b in between)
        sec.add(Para(f"Midway between the operating points, with the interpolated gains, the "
                     f"loop keeps a gain margin of at least {fmt(gm, 'gain_margin_db')} dB "
                     f"and a phase margin of at least {fmt(pm, 'phase_margin_deg')} deg.",
                     "note"))
    rows = [[mismatch_words(c["damping_scale"]), c["rms_error_rel_open"],
             c["rms_error_rel_closed"], c["max_rate_deg_s_open"], c["max_rate_deg_s_closed"],
             sm["rate_limit_deg_s"]]
            for c in [sm["nominal"], *sm["mismatch"]]]
    sec.add(table("Closed vs open loop on the machine as designed and with the valve's damping "
                  "off", ["machine", "rms_error_rel_open", "rms_error_rel_closed",
                          "max_rate_deg_s_open", "max_rate_deg_s_closed", "rate_limit_deg_s"],
                  rows, "rms of the stroke's error per revolution against the target, after "
                  "the first two revolutions, over the end stroke; valve rates against the "
                  "actuator's slew limit", f"control{tag}.mismatch"))
    sec.add(figure(control_figure(res),
                   "Left: loop gain at each operating point, magnitude and phase against "
                   "frequency (the margins above).  Right: the stroke against time, open "
                   "(dotted) and closed loop (solid), on each machine, and the valve angle."))


def runup_section(ctx: Context) -> Section:
    sec = Section("runup", "Run-up through resonance")
    sec.sources.append("shakerctl.analyses.schedule.runup.runup -> RunupProgram")
    return each_valved(ctx, sec, _runup)


def _runup(ctx: Context, sec: Section, machine: str, tag: str) -> None:
    """The run-up of :data:`RUNUP` under :data:`RUNUP_LIMIT_IN` on ``machine``, into ``sec``
    (``tag`` keys the result and tables of a machine after the first)."""
    from shakerctl.analyses.schedule.runup import runup

    who = machine_phrase(machine)
    res = ctx.get(f"runup{tag}", lambda: runup(RUNUP, RUNUP_LIMIT_IN, scenario=ctx.scenario,
                                               machine=machine))
    sm = res.summary()
    ru = sm["runup"]
    speeds = f"{_g(ru['from_cpm'])}:{_g(ru['to_cpm'])}:{_g(ru['seconds'])}"
    flag = f" --machine {machine}" if tag else ""
    cmd = (f"shakerctl schedule --runup {speeds} --stroke-limit {_g(RUNUP_LIMIT_IN)}{flag} "
           "--json")
    valve = ctx.scenario.machine(machine).valve
    closed = valve is not None and abs(sm["operating_valve_deg"] - valve.closed_deg) < 1e-9
    sec.add(Para(
        f"Starting {who} from rest to {fmt(ru['to_cpm'], 'freq_cpm')} "
        f"cpm in {_g(ru['seconds'])} s takes the crank through the beam's resonance.  With the "
        f"valve held at its operating setting ({fmt(sm['operating_valve_deg'], 'valve_deg')} "
        f"deg{', closed' if closed else ''}) the stroke swells there; a valve program (a "
        "convex program on the swept envelope of the linear model, within the valve's slew "
        "limit) opens the valve while the speed passes the resonances and closes it as the "
        "speed rises, to keep the "
        f"stroke under {fmt(sm['stroke_limit_in'], 'stroke_limit_in')} in.  Both are "
        "simulated through the run-up; the constant-stroke machine, which has no valve, is "
        "run up the same way beside them."))
    sec.add(kv_table("Run-up peaks", [
        ("peak_stroke_pp_in", sm["peak_stroke_pp_in"]),
        ("peak_stroke_pp_in_uncontrolled", sm["peak_stroke_pp_in_uncontrolled"]),
        ("constant_machine_peak_pp_in", sm["constant_machine_peak_pp_in"]),
        ("stroke_limit_in", sm["stroke_limit_in"]), ("reachable", sm["reachable"]),
        ("operating_valve_deg", sm["operating_valve_deg"]),
        ("operating_stroke_pp_in", sm["operating_stroke_pp_in"]),
        ("steady_peak_pp_in_uncontrolled", sm["steady_peak_pp_in_uncontrolled"]),
        ("steady_peak_cpm_uncontrolled", sm["steady_peak_cpm_uncontrolled"]),
        ("max_rate_deg_s", sm["max_rate_deg_s"]), ("rate_limit_deg_s", sm["rate_limit_deg_s"]),
        ("spring_lb_in", sm["spring_lb_in"]), ("added_weight_lb", sm["added_weight_lb"]),
    ], f"stroke: the gauge's max - min of the beam over each crank revolution "
       f"({sm['model']} model); same numbers: {cmd}", f"runup{tag}.summary"))
    sec.add(figure(figures.legends_off_data(res.plot()),
                   "The stroke per revolution against time and against crank speed, with the "
                   "valve held and with the program; the valve program; the constant machine's "
                   f"run-up beside that of {who} where the scenario has a constant machine."))
