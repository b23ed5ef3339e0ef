"""Test-data generator for the diagnosis: a hidden effect, brute-force physics, the measurement.

``generate(machine, effect, seed)`` makes a dataset on the thesis's test grid (the points of
``scenarios/data/kramer1967_measured.csv`` for that machine) with one hidden effect whose global
parameters are drawn at random inside their ranges of interest (or none), by plain time integration
of the full nonlinear equations (:func:`bruteforce_batch`: the time-domain simulator that
:func:`shakerctl.solvers.steady.simulate_bruteforce` uses, python-control's
``input_output_response``, independent of the fast periodic solver the diagnosis uses), followed
by the measurement model:

* stroke: reading error N(0, 0.008 in), then quantised to 1/32 in (bolt-head gauge);
* acceleration: relative reading error N(0, 3 %), then quantised to 0.25 g = 96.5 in/s^2;
* about 10 % of the cells blank (each stroke/acceleration cell independently, p = 0.1).

Per-angle damping of the variable machine: the scenario's calibrated valve law at each angle
(for ``orifice_quadratic``: ``c2 = 3 pi C / (8 V)`` with ``V`` the relative piston velocity
amplitude of the linear machine at 408 cpm, so that the quadratic damper matches the valve law
there and departs from it elsewhere).  The structural beam damping ratio is 0.05 ("a few
percent"); the returned scenario carries it so the diagnosis uses the same.

Beyond one drawn effect it hides (:data:`FIXED`, at parameters the data can show): a pair of
effects on different elements (``a+b``, both instances in one model), one effect of shared
hardware on both machines with the shared chain's gain applied to both when the two-machine
file is written (:func:`two_machine_file`), the test setup's effects, and a cause outside the
catalogue (:data:`OUTSIDE`, a hardening beam spring closed around the machine as a force on
the beam's body).  The time integration is in :func:`bruteforce_batch` only, on the project's
time-domain simulator (:mod:`shakerctl.solvers.timedomain`).

Nothing is cached outside the caller's directory; a dataset is a function of its seed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shakerctl.analyses.measured import COLUMNS, load_measured
from shakerctl.effects import EFFECTS
from shakerctl.model.linear import plant_frf
from shakerctl.model.machine import NetworkMachine
from shakerctl.model.scenario import Scenario, default_scenario_path, load_scenario
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.model.valve import damping_lb_s_in

BEAM_DAMPING_RATIO = 0.05
STROKE_NOISE_IN = 0.008
ACCEL_NOISE_REL = 0.03
BLANK_P = 0.10
LOG_PARAMS = {"gap_in", "contact_stiffness_lb_in", "rod_length_in", "hydraulic_stiffness_lb_in"}

#: the catalogue's extra candidates, fitted alongside the effects: the sensor-gain alternative
#: and the combinations of an effect with it
EXTRA_CANDIDATES = {
    "constant": ("support_stiffness", "crank_throw", "hitch", "block_mass", "bracket",
                 "sensor_gain", "clearance+sensor_gain"),
    "variable": ("support_stiffness", "crank_throw", "hitch", "block_mass", "bracket",
                 "sensor_gain", "clearance+sensor_gain", "fluid_compliance+sensor_gain"),
}

#: a cause outside the catalogue: the beam spring hardening as ``K x + k3 x^3`` (the 2 x 4
#: cantilever's large deflection, or a clamp that tightens); the right answer is "unexplained"
OUTSIDE = "cubic_beam"
OUTSIDE_PARAMS = ("cubic_beam_lb_in3",)

EFFECTS_BY_MACHINE = {
    "constant": ("clearance", "rod_kinematics"),
    "variable": ("clearance", "rod_kinematics", "coulomb_friction", "orifice_quadratic",
                 "fluid_compliance"),
}


@dataclass(frozen=True)
class Dataset:
    machine: str
    effect: str  # "none" or the effect name
    params: dict[str, float]  # hidden global parameters
    seed: int
    csv_text: str
    scenario: Scenario
    stroke_true: np.ndarray
    accel_true: np.ndarray

    def write(self, directory: Path) -> Path:
        p = Path(directory) / f"gen_{self.machine}_{self.effect}_{self.seed}.csv"
        p.write_text(self.csv_text, encoding="utf-8")
        return p


def test_scenario() -> Scenario:
    sc = load_scenario()
    return dataclasses.replace(sc, machines={
        name: m.with_beam_damping_ratio(BEAM_DAMPING_RATIO)
        for name, m in sc.machines.items()})


def network_points(sc: Scenario, machine: str) -> list[tuple[float, float, float, float]]:
    """(freq, spring, weight, valve) of every point of ``machine``'s test grid in ``sc`` (valve
    NaN for a machine without a valve dashpot)."""
    g = sc.grid(machine)
    valves = g.valve_deg if sc.machine(machine).has_valve else (math.nan,)
    return [(float(f), float(k), float(w), float(v)) for k in g.spring_lb_in
            for w in g.added_weight_lb for v in valves for f in g.freq_cpm]


def grid_points(machine: str) -> list[tuple[float, float, float, float]]:
    """(freq, spring, weight, valve) of the thesis's test points for ``machine``."""
    path = default_scenario_path().parent / "data" / "kramer1967_measured.csv"
    d = load_measured(path)[machine]
    return [(float(f), float(k), float(w), float(v)) for f, k, w, v in
            zip(d.freq_cpm, d.spring_lb_in, d.added_weight_lb, d.valve_deg, strict=True)]


def draw_params(effect: str, rng: np.random.Generator) -> dict[str, float]:
    """Global parameters drawn in their ranges of interest (log-uniform for scale parameters);
    a pair ``a+b``: both effects' parameters."""
    if effect == "none":
        return {}
    out = {}
    ranges = {p.name: p.interest for e in effect.split("+") for p in EFFECTS[e].parameters}
    for name, (lo, hi) in ranges.items():
        if name in LOG_PARAMS:
            out[name] = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
        else:
            out[name] = float(rng.uniform(lo, hi))
    return out


def relative_velocity_amp(machine: NetworkMachine, spring: float, weight: float,
                          freq_cpm: float, c: float) -> float:
    """``|V|`` of the piston relative to the cylinder, linear machine (Kramer (1967) Eq. 14-15:
    the force on M3 through the dashpot is ``C (x2' - x3')``)."""
    from tests.closed_forms import lumped

    p = machine.plant(spring, weight)
    w = float(cpm_to_rad_s(freq_cpm))
    s = 1j * w
    x3 = complex(plant_frf(p, w, c)) * machine.crank_throw_in
    q = lumped(p)  # M3 with the blocks, the beam's structural damping
    assert q.m3 is not None
    rel = x3 * (q.m3 * s**2 + q.c_beam * s + q.k) / (c * s)
    return abs(s * rel)


def per_angle_damping(sc: Scenario, effect: str, valve_deg: float, spring: float,
                      weight: float, machine: str = "variable") -> float:
    mach = sc.machine(machine)
    c = float(damping_lb_s_in(valve_deg, mach.valve_law))
    if "orifice_quadratic" not in effect.split("+"):
        return c
    v = relative_velocity_amp(mach, spring, 0.0, 408.0, c)
    return 3.0 * math.pi * c / (8.0 * v)


def effects_of(effect: str, params: dict[str, float]) -> tuple[object, ...]:
    """The effect instances of ``effect`` (``none``, one name, or a pair ``a+b``) at
    ``params`` (each effect takes the parameters it declares)."""
    if effect in ("none", OUTSIDE):
        return ()
    out = []
    for name in effect.split("+"):
        cls = EFFECTS[name]
        out.append(cls(**{k: params[k] for k in (p.name for p in cls.parameters)}))
    return tuple(out)


def simulate(machine: str, effect: str, params: dict[str, float], sc: Scenario,
             points: list[tuple[float, float, float, float]], **kw: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """Brute-force readings (no noise) at every point: :func:`bruteforce_batch`.  ``effect``
    is ``none``, an effect, a pair ``a+b`` of effects on different elements, or a cause
    outside the catalogue (:data:`OUTSIDE`, its parameter in ``params``)."""
    effs = effects_of(effect, {k: v for k, v in params.items() if k not in OUTSIDE_PARAMS})
    eff = None if not effs else effs[0] if len(effs) == 1 else effs
    kw = {**kw, **{k: v for k, v in params.items() if k in OUTSIDE_PARAMS}}
    m = sc.machine(machine)
    plants = [m.plant(k, w) for (_, k, w, _) in points]
    freq = np.array([p[0] for p in points])
    damping = None if not m.has_valve else np.array(
        [per_angle_damping(sc, effect, v, k, w, machine) for (_, k, w, v) in points])
    if "clearance" not in effect.split("+"):
        return bruteforce_batch(plants, freq, damping, eff, sc.measurement, **kw)
    # impacts: an adaptive step shared by a batch shrinks at every point's impact, so the
    # clearance cases are integrated point by point
    s = np.zeros(len(points))
    a = np.zeros(len(points))
    for i in range(len(points)):
        d = None if damping is None else damping[i:i + 1]
        si, ai = bruteforce_batch(plants[i:i + 1], freq[i:i + 1], d, eff, sc.measurement, **kw)
        s[i], a[i] = si[0], ai[0]
    return s, a


def bruteforce_batch(plants: list, freq: np.ndarray, damping: np.ndarray | None,  # type: ignore[type-arg]
                     effect: object, meas: object, seconds: float | None = None,
                     cycles: int = 6, samples_per_cycle: int = 400, rtol: float = 1e-6,
                     cubic_beam_lb_in3: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Plain time integration of the full equations for a batch of points at once.

    The same brute-force principle as :func:`shakerctl.solvers.steady.simulate_bruteforce`
    and the same simulator (:func:`shakerctl.solvers.timedomain.extended_system` of the
    batch, each point at its own crank speed, integrated by
    :func:`shakerctl.solvers.timedomain.simulate` with adaptive RK45): from the linear steady
    state for the settling time of the slowest linear mode, the accelerometer's chain (the
    low-pass, and a ``bracket`` effect's mount) integrated as more states, readings = medians
    over the last ``cycles`` crank cycles of the stroke's peak-to-peak and the filtered
    acceleration's peak, read at ``samples_per_cycle`` dense samples a cycle.  One system for
    all points of a dataset (the per-point route takes 4-300 s per point); nothing of the fast
    solver (no shooting, no Newton, no fixed step).  Checked against ``simulate_bruteforce``
    in ``tests/test_diagnose.py``.  ``cubic_beam_lb_in3``: a cause outside the catalogue, the
    beam spring hardening as ``K x + k3 x^3``: a static ``control.nlsys`` from the beam's
    displacement to the force ``-k3 x^3`` on the beam's body
    (:class:`~shakerctl.solvers.body_force.BodyForce`), closed around the machine with
    ``control.interconnect``.
    """
    from shakerctl.solvers import bruteforce as bf
    from shakerctl.solvers.body_force import BodyForce
    from shakerctl.solvers.build import build_model
    from shakerctl.solvers.measurement_states import AccelChain, measured_by
    from shakerctl.solvers.steady import linear_guess
    from shakerctl.solvers.timedomain import Drive, SpeedRamp, extended_system
    from shakerctl.solvers.timedomain import simulate as integrate

    model = build_model(plants, damping, effect)  # type: ignore[arg-type]
    omega = np.asarray(cpm_to_rad_s(freq), dtype=float)
    n, b = model.n_states, len(freq)
    x0 = linear_guess(model, omega, meas)["state0"]  # type: ignore[arg-type]
    if seconds is None:
        secs = []
        for i, p in enumerate(plants):
            c = None if damping is None else float(damping[i])
            if c is not None and not model.damper.linear:
                v = linear_guess(model.take(np.array([i])), omega[i:i + 1], meas)["v_rel_amp"]
                c = float(model.damper.equivalent_viscous(v[0], c))
            secs.append(bf.settle_seconds(p, c))
        seconds = max(4.0, float(np.max(secs)))
    period = 2.0 * np.pi / omega
    t_end = float(np.max(np.ceil(seconds / period + cycles) * period))
    measured = measured_by(effect, meas)  # type: ignore[arg-type]
    chain = AccelChain.of(measured)
    osc = max(float(np.max(omega)), chain.fastest_rad_s)
    if model.clearance is not None:
        osc = max(osc, float(np.max(np.sqrt(model.kc * model.inv_mr_link))))
    cranks = tuple(SpeedRamp.constant(float(w)) for w in omega)
    force = BodyForce.on(model, plants, None, effect) if cubic_beam_lb_in3 else None  # type: ignore[arg-type]
    # the readings are states: outputs that need no evaluation of the equations
    system = extended_system(model, None, measured, cranks, force_on=force,
                             outputs=("x_beam", "a_beam_filtered"))
    if force is not None:
        system = _with_cubic_beam(system, force, b, cubic_beam_lb_in3)
    y0 = np.concatenate([x0, chain.initial(x0[model.beam_x], x0[model.beam_v])]).ravel()
    # every point's last ``cycles`` cycles at ``samples_per_cycle`` samples each
    grid = [t_end - cycles * period[i] + np.arange(cycles * samples_per_cycle + 1) * (
        period[i] / samples_per_cycle) for i in range(b)]
    t_eval, where = np.unique(np.minimum(np.concatenate(grid), t_end), return_inverse=True)
    res = integrate(system, Drive(cranks), y0, t_eval, (0.0, t_end), method="RK45", rtol=rtol,
                    atol=1e-9, max_step_s=min(float(np.min(period)) / 40.0, 0.6 / osc))
    states = res.states.reshape(n + chain.n_states, b, -1)
    stroke = np.zeros(b)
    accel = np.zeros(b)
    for i in range(b):
        ix = where[i * len(grid[i]):(i + 1) * len(grid[i])]
        y = states[:, i, ix]
        xs = [y[model.beam_x, c * samples_per_cycle:(c + 1) * samples_per_cycle + 1]
              for c in range(cycles)]
        fs = [y[n, c * samples_per_cycle:(c + 1) * samples_per_cycle + 1] for c in range(cycles)]
        stroke[i] = np.median([np.ptp(x) for x in xs])
        accel[i] = np.median([np.max(np.abs(a)) for a in fs])
    return stroke, accel


def _with_cubic_beam(machine: object, force: object, b: int, k3: float) -> object:
    """``machine`` (inputs ``f_<beam>``) with a hardening beam spring closed around it: a
    static ``control.nlsys`` from each point's ``x_beam`` to its force ``-k3 x_beam^3``,
    connected by signal name with ``control.interconnect``."""
    import control

    def label(s: str) -> list[str]:
        return [s] if b == 1 else [f"{s}[{i}]" for i in range(b)]

    spring = control.nlsys(None, lambda t, x, u, params: -k3 * np.asarray(u) ** 3,
                           inputs=label("x_beam"), outputs=label(force.label),  # type: ignore[attr-defined]
                           name="cubic-beam")
    return control.interconnect(
        [machine, spring], inputs=[],
        outputs=list(machine.output_labels),  # type: ignore[attr-defined]
        name="shaker-cubic-beam")


def measure(stroke: np.ndarray, accel: np.ndarray, sc: Scenario,
            rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The measurement model: reading error, quantisation, blanks (NaN)."""
    qs, qa = sc.measurement.stroke_resolution_in, sc.measurement.accel_resolution_in_s2
    s = np.round((stroke + rng.normal(0.0, STROKE_NOISE_IN, stroke.shape)) / qs) * qs
    a = np.round(accel * (1.0 + rng.normal(0.0, ACCEL_NOISE_REL, accel.shape)) / qa) * qa
    s = np.where(rng.random(s.shape) < BLANK_P, np.nan, np.maximum(s, 0.0))
    a = np.where(rng.random(a.shape) < BLANK_P, np.nan, np.maximum(a, 0.0))
    return s, a


def to_csv(machine: str, points: list[tuple[float, float, float, float]], s: np.ndarray,
           a: np.ndarray, source: str = "generated") -> str:
    def cell(x: float, fmt: str) -> str:
        return "" if not np.isfinite(x) else format(x, fmt)

    lines = [",".join(COLUMNS) + ",source"]
    for (f, k, w, v), si, ai in zip(points, s, a, strict=True):
        valve = "" if not np.isfinite(v) else f"{v:g}"
        lines.append(f"{machine},{f:g},{k:g},{w:g},{valve},{cell(si, '.5f')},{cell(ai, '.1f')},"
                     f"{source}")
    return "\n".join(lines) + "\n"


def generate(machine: str, effect: str, seed: int, **kw: float) -> Dataset:
    """One dataset: hidden ``effect`` ("none" for none) with parameters drawn from ``seed``."""
    rng = np.random.default_rng([seed, sum(map(ord, machine + effect))])
    sc = test_scenario()
    params = draw_params(effect, rng)
    pts = grid_points(machine)
    s_true, a_true = simulate(machine, effect, params, sc, pts, **kw)
    s, a = measure(s_true, a_true, sc, rng)
    return Dataset(machine, effect, params, seed, to_csv(machine, pts, s, a), sc, s_true, a_true)


# --- committed truth tables -------------------------------------------------------------------
# Brute-force integration takes seconds per point; the noise-free readings of every hidden-effect
# case are therefore computed once by ``python -m tests.diagnose_generator`` (this module) and
# committed under ``tests/data/diagnose/``; the measurement model (noise, quantisation, blanks)
# is applied at test time from the seed.  ``test_generator_reproduces_committed_truth``
# re-integrates a sample of points and checks the files.

TRUTH_DIR = Path(__file__).resolve().parent / "data" / "diagnose"


def truth_path(machine: str, effect: str, seed: int, directory: Path = TRUTH_DIR) -> Path:
    return Path(directory) / f"{machine}_{effect}_{seed}.json"


def write_truth(machine: str, effect: str, seed: int, directory: Path = TRUTH_DIR,
                **kw: float) -> Path:
    import json

    rng = np.random.default_rng([seed, sum(map(ord, machine + effect))])
    sc = test_scenario()
    params = draw_params(effect, rng)
    pts = grid_points(machine)
    s, a = simulate(machine, effect, params, sc, pts, **kw)
    p = truth_path(machine, effect, seed, directory)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps({"machine": machine, "effect": effect, "seed": seed,
                             "params": params, "beam_damping_ratio": BEAM_DAMPING_RATIO,
                             "points": pts, "stroke_pp_in": s.tolist(),
                             "accel_0p_in_s2": a.tolist(), "simulator": "simulate_bruteforce",
                             "options": kw}, indent=1))
    return p


def from_truth(machine: str, effect: str, seed: int, directory: Path = TRUTH_DIR) -> Dataset:
    """The dataset of a committed truth table, with the measurement model applied (seeded)."""
    import json

    t = json.loads(truth_path(machine, effect, seed, directory).read_text())
    rng = np.random.default_rng([seed, sum(map(ord, machine + effect))])
    draw_params(effect, rng)  # advance the stream exactly as generate() does
    sc = test_scenario()
    pts = [tuple(p) for p in t["points"]]
    s_true = np.array(t["stroke_pp_in"], dtype=float)
    a_true = np.array(t["accel_0p_in_s2"], dtype=float)
    s, a = measure(s_true, a_true, sc, rng)
    return Dataset(machine, effect, dict(t["params"]), seed, to_csv(machine, pts, s, a),  # type: ignore[arg-type]
                   sc, s_true, a_true)


# --- hidden causes at fixed parameters ---------------------------------------------------------
# The drawn cases sample the ranges of interest (where many values leave no trace beyond the
# noise).  These hide a cause at values the data can show: a pair of effects on different
# elements, one effect of shared hardware on both machines (with the shared chain's gain applied
# when the file is read, :func:`two_machine_file`), and a cause outside the catalogue.

FIXED: dict[tuple[str, str], dict[str, float]] = {
    ("constant", "crank_throw+support_stiffness"): {"throw_scale": 1.04,
                                                    "support_stiffness_lb_in": 20.0},
    ("constant", "support_stiffness"): {"support_stiffness_lb_in": 15.0},
    ("variable", "support_stiffness"): {"support_stiffness_lb_in": 15.0},
    ("constant", OUTSIDE): {"cubic_beam_lb_in3": 1500.0},
    # the test setup's effects, each where the data can show it
    ("constant", "hitch"): {"hitch_stiffness_lb_in": 300.0, "hitch_mass_lb_s2_in": 0.05},
    ("constant", "block_mass"): {"block_mass_scale": 0.75},
    ("constant", "bracket"): {"bracket_hz": 15.0},
}


def fixed_truth_path(machine: str, effect: str, directory: Path = TRUTH_DIR) -> Path:
    return Path(directory) / f"{machine}_{effect}_fixed.json"


def write_fixed_truth(machine: str, effect: str, directory: Path = TRUTH_DIR,
                      **kw: float) -> Path:
    import json

    params = FIXED[(machine, effect)]
    pts = grid_points(machine)
    s, a = simulate(machine, effect, params, test_scenario(), pts, **kw)
    p = fixed_truth_path(machine, effect, directory)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps({"machine": machine, "effect": effect, "params": params,
                             "beam_damping_ratio": BEAM_DAMPING_RATIO, "points": pts,
                             "stroke_pp_in": s.tolist(), "accel_0p_in_s2": a.tolist(),
                             "simulator": "bruteforce_batch", "options": kw}, indent=1))
    return p


def from_fixed_truth(machine: str, effect: str, seed: int, accel_gain: float = 1.0,
                     directory: Path = TRUTH_DIR) -> Dataset:
    """The dataset of a fixed-parameter truth table: every acceleration through a chain of
    gain ``accel_gain``, then the measurement model (seeded)."""
    import json

    t = json.loads(fixed_truth_path(machine, effect, directory).read_text())
    rng = np.random.default_rng([seed, sum(map(ord, machine + effect))])
    pts = [tuple(p) for p in t["points"]]
    s_true = np.array(t["stroke_pp_in"], dtype=float)
    a_true = np.array(t["accel_0p_in_s2"], dtype=float) * accel_gain
    s, a = measure(s_true, a_true, test_scenario(), rng)
    return Dataset(machine, effect, dict(t["params"]), seed, to_csv(machine, pts, s, a),  # type: ignore[arg-type]
                   test_scenario(), s_true, a_true)


def two_machine_file(effect: str, seed: int, accel_gain: float) -> str:
    """Both machines' fixed-parameter datasets of ``effect`` (the same hardware, the same
    value) recorded through one chain of gain ``accel_gain``, in one file."""
    head, *rows = from_fixed_truth("constant", effect, seed, accel_gain).csv_text.splitlines()
    _, *rows_v = from_fixed_truth("variable", effect, seed, accel_gain).csv_text.splitlines()
    return "\n".join([head, *rows, *rows_v]) + "\n"


@dataclass(frozen=True)
class Example:
    """A worked example of ``scenarios/examples/``: a measured file of a scenario's machine, made
    by this generator with a hidden cause."""

    scenario: Path
    data: Path
    machine: str
    effect: str
    params: dict[str, float]
    seed: int
    #: how close the diagnosis recovers the parameters (relative): 30 % for a support
    #: spring, 1 % for the throw's scale (its standard error is 0.15 %)
    param_rel_tol: float = 0.3

    def readings(self) -> tuple[np.ndarray, np.ndarray]:
        """The noise-free readings at every point of the machine's test grid in its scenario
        (its own beam damping): brute-force integration."""
        sc = load_scenario(self.scenario)
        return simulate(self.machine, self.effect, self.params, sc,
                        network_points(sc, self.machine))

    def csv(self, stroke_true: np.ndarray, accel_true: np.ndarray) -> str:
        """The measured file from the noise-free readings (:meth:`readings`): the measurement
        model (seeded), every row's ``source`` naming the hidden cause."""
        sc = load_scenario(self.scenario)
        rng = np.random.default_rng([self.seed, sum(map(ord, self.machine + self.effect))])
        s, a = measure(np.asarray(stroke_true, float), np.asarray(accel_true, float), sc, rng)
        hidden = " ".join(f"{k} = {v:g}" for k, v in self.params.items())
        return to_csv(self.machine, network_points(sc, self.machine), s, a,
                      f"generated by tests/diagnose_generator.py: hidden {self.effect} "
                      f"({hidden})")


_EXAMPLES_DIR = default_scenario_path().parent / "examples"
#: the worked examples: the hitch mount (a support spring under its beam), the cylinder at
#: the housing (another topology, another spring) and a constant-stroke trunk shaker of other
#: masses and another crank throw (its crank worn to 94 % of the nominal throw)
EXAMPLES = (
    Example(_EXAMPLES_DIR / "hitch_mount.toml", _EXAMPLES_DIR / "hitch_measured.csv", "hitch",
            "support_stiffness", {"support_stiffness_lb_in": 40.0}, 0),
    Example(_EXAMPLES_DIR / "cylinder_at_housing.toml", _EXAMPLES_DIR / "cylinder_measured.csv",
            "cylinder_at_housing", "support_stiffness", {"support_stiffness_lb_in": 25.0}, 0),
    Example(_EXAMPLES_DIR / "trunk_shaker.toml", _EXAMPLES_DIR / "trunk_measured.csv", "trunk",
            "crank_throw", {"throw_scale": 0.94}, 0, 0.01),
)


def cases(seeds: tuple[int, ...]) -> list[tuple[str, str, int]]:
    out = []
    for machine, effects in EFFECTS_BY_MACHINE.items():
        for eff in ("none", *effects):
            out += [(machine, eff, s) for s in seeds]
    return out


def main() -> None:
    import argparse
    import time

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=TRUTH_DIR)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--only", nargs="*", default=None, help="machine:effect filters")
    ap.add_argument("--seconds", type=float, default=None)
    ap.add_argument("--rtol", type=float, default=None)
    ap.add_argument("--force", action="store_true")
    ap.add_argument("--fixed", action="store_true", help="the fixed-parameter cases only")
    ap.add_argument("--example", action="store_true",
                    help="write the measured files of the worked examples (EXAMPLES)")
    args = ap.parse_args()
    if args.example:
        for ex in EXAMPLES:
            ex.data.write_text(ex.csv(*ex.readings()), encoding="utf-8")
            print(f"wrote {ex.data}")
        return
    kw = {} if args.seconds is None else {"seconds": args.seconds}
    if args.rtol is not None:
        kw["rtol"] = args.rtol
    if args.fixed:
        for machine, eff in FIXED:
            if args.only and f"{machine}:{eff}" not in args.only:
                continue
            if fixed_truth_path(machine, eff, args.out).exists() and not args.force:
                continue
            t0 = time.perf_counter()
            write_fixed_truth(machine, eff, args.out, **kw)
            print(f"{machine} {eff} fixed: {time.perf_counter() - t0:.1f} s", flush=True)
        return
    for machine, eff, seed in cases(tuple(args.seeds)):
        if args.only and f"{machine}:{eff}" not in args.only:
            continue
        if truth_path(machine, eff, seed, args.out).exists() and not args.force:
            continue
        t0 = time.perf_counter()
        first = truth_path(machine, eff, args.seeds[0], args.out)
        if eff == "none" and first.exists():
            # no hidden parameters: the noise-free readings do not depend on the seed
            import json

            doc = json.loads(first.read_text())
            doc["seed"] = seed
            truth_path(machine, eff, seed, args.out).write_text(json.dumps(doc, indent=1))
            continue
        write_truth(machine, eff, seed, args.out, **kw)
        print(f"{machine} {eff} {seed}: {time.perf_counter() - t0:.1f} s", flush=True)


if __name__ == "__main__":
    main()
