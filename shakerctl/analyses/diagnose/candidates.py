"""The catalogue of candidate causes: parameters, ranges, and how each one is evaluated.

Every candidate is a physical extension of the shared model (``shakerctl.model``) and the
effects of ``shakerctl.effects``; the names and global parameter names are fixed (stable JSON keys).
A candidate has

* ``params``: its *global* parameters (shared by every test point), bounded to the ranges of
  interest; they are fitted in a unit coordinate ``phi in [0, 1]`` (log-spaced where the range
  spans a decade);
* ``local``: the per-valve-angle parameter of the variable machine (the damping coefficient
  ``C`` of the valve, or ``c2`` for the turbulent orifice), shared by every frequency and added
  weight at that angle; the constant machine has none;
* ``evaluate``: stroke p-p (in) and filtered acceleration 0-p (in/s^2) at a batch of points.

Every candidate is evaluated by :func:`shakerctl.solvers.steady.steady_states`: the linear ones
(baseline, ``rod_kinematics``, ``fluid_compliance``) exactly, by its harmonic superposition
(:mod:`shakerctl.solvers.harmonic`); the others through its fast nonlinear periodic steady
state (:mod:`.nonlinear`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.diagnose import nonlinear
from shakerctl.analyses.diagnose.context import Context, Evaluator
from shakerctl.effects import EFFECTS, FluidCompliance
from shakerctl.effects.base import Effect
from shakerctl.model.parameter import ACCEL_GAIN, Parameter

Arr = NDArray[np.float64]


#: numerical tolerance of a score: how far it moves when the rounding of the machine changes
#: (measured: the data scaled by 1 +- 1e-9 with the rows reversed, OpenBLAS's SSE3 kernels, one
#: BLAS thread and one worker instead of two; ``tests/test_reproducible.py``, the figures in
#: ``docs/reproducibility.md``).  Linear and periodic models reproduce their scores to 1e-5; an
#: impacting link is chaotic at most fitted gaps, its readings are medians over cycles, and its
#: fitted score moved by up to 0.74 with the rounding and 1.1 with twice the cycles of the
#: medians; the exact chi-square changes steeply with the contact stiffness, so the tolerance
#: leaves room for fits steeper than those datasets'
SCORE_TOL_LINEAR = 1e-3
SCORE_TOL_IMPACT = 5.0


@dataclass(frozen=True)
class Candidate:
    """One model: the baseline or the baseline extended by one effect."""

    name: str
    machine: str
    params: tuple[Parameter, ...]
    local: Parameter | None
    evaluate: Evaluator
    physics: str
    signature: str  # which measured quantities can show the effect (for the report)
    #: -2 ln(prior odds) against this candidate, added to its score (0: an effect of the machine)
    prior_penalty: float = 0.0
    #: solved by the fast nonlinear steady state (else exactly, by harmonic superposition)
    nonlinear: bool = False
    #: a combination "<base>+sensor_gain": the base candidate, whose tables it reuses (the gain
    #: scales the accelerations only, so it needs no steady state of its own)
    base: Candidate | None = None
    #: numerical tolerance of the candidate's score (see :data:`SCORE_TOL_IMPACT`)
    score_tol: float = SCORE_TOL_LINEAR

    @property
    def n_global(self) -> int:
        return len(self.params)

    @property
    def effect(self) -> str | None:
        """The physical effect in the model's dynamics (None: the baseline's dynamics)."""
        if self.base is not None:
            return self.base.effect
        return self.name if self.name in EFFECTS else None


def _fitted(name: str, lo: float, hi: float, nodes: int) -> Parameter:
    """A parameter of the diagnosis's own, fitted on a log scale over ``[lo, hi]`` (its range
    of interest), starting at the geometric mean."""
    return Parameter(name, float(np.sqrt(lo * hi)), lo, hi, (lo, hi), nodes=nodes)


DAMPING = _fitted("damping_lb_s_in", 0.2, 300.0, 18)
DAMPING_NL = _fitted("damping_lb_s_in", 0.4, 150.0, 9)
C2 = _fitted("c2_lb_s2_in2", 0.004, 8.0, 12)


def _range(effect: str, name: str) -> Parameter:
    """A global parameter of an effect, fitted over its range of interest (the effect's
    declaration: scale and start-table nodes)."""
    return EFFECTS[effect].parameter(name).within_interest()


GAP = _range("clearance", "gap_in")
CONTACT = _range("clearance", "contact_stiffness_lb_in")
ROD = _range("rod_kinematics", "rod_length_in")
SUPPORT = _range("support_stiffness", "support_stiffness_lb_in")
THROW = _range("crank_throw", "throw_scale")
FRICTION = _range("coulomb_friction", "friction_lb")
HYDRAULIC = _range("fluid_compliance", "hydraulic_stiffness_lb_in")
HITCH_K = _range("hitch", "hitch_stiffness_lb_in")
HITCH_M = _range("hitch", "hitch_mass_lb_s2_in")
BLOCKS = _range("block_mass", "block_mass_scale")
BRACKET = _range("bracket", "bracket_hz")


# --- linear evaluators (exact) ---------------------------------------------------------------

def _linear(ctx: Context, f: Arr, k: Arr, w: Arr, local: Arr | None,
            effect: Effect | tuple[Effect, ...] | None = None,
            **effect_params: Arr) -> tuple[Arr, Arr]:
    """Exact steady state of a linear model at a batch of points (the shared solver's)."""
    from shakerctl.solvers.steady import steady_states

    r = steady_states(ctx.plants(k, w), f, local, effect, ctx.measurement,
                      effect_params=effect_params or None)
    return np.asarray(r.stroke_pp_in), np.asarray(r.accel_0p_in_s2)


def _baseline(ctx: Context, f: Arr, k: Arr, w: Arr, local: Arr | None,
              th: Arr) -> tuple[Arr, Arr]:
    return _linear(ctx, f, k, w, local)


@dataclass(frozen=True)
class _Tabled:
    """The model with ``effects`` (one, or two on different elements), its parameters in the
    columns of ``th``: the table in one batch where every parameter may vary per point, else
    one solver call per parameter set, split over the executor's workers
    (:func:`.nonlinear.evaluate_parallel`).  A value (picklable: a candidate's tables go to
    worker processes)."""

    effects: str | tuple[str, ...]

    def __call__(self, ctx: Context, f: Arr, k: Arr, w: Arr, local: Arr | None,
                 th: Arr) -> tuple[Arr, Arr]:
        return nonlinear.evaluate_parallel(self.effects, ctx, f, k, w, local, th)


_rod = _Tabled("rod_kinematics")


def _fluid(ctx: Context, f: Arr, k: Arr, w: Arr, local: Arr | None,
           th: Arr) -> tuple[Arr, Arr]:
    return _linear(ctx, f, k, w, local, FluidCompliance(float(np.median(th[:, 0]))),
                   hydraulic_stiffness_lb_in=th[:, 0])


def pair(a: Candidate, b: Candidate) -> Candidate:
    """Two effects on different elements of the machine, ``a+b`` (names in alphabetical
    order): both effects' global parameters, the per-angle parameter of the one whose law
    sets its meaning (the turbulent orifice's ``c2``, else a nonlinear one's range, else the
    first's).  Evaluated one parameter set per solver call."""
    a, b = sorted((a, b), key=lambda c: c.name)
    if EFFECTS[a.name].slot == EFFECTS[b.name].slot:
        raise ValueError(f"{a.name} and {b.name} act on the same element")
    locals_: list[Parameter | None] = [c.local for c in (a, b) if c.local is C2] or [
        c.local for c in (a, b) if c.nonlinear] or [a.local]
    return Candidate(f"{a.name}+{b.name}", a.machine, a.params + b.params, locals_[0],
                     _Tabled((a.name, b.name)),
                     f"{a.physics}; and {b.physics}", f"{a.signature}; {b.signature}",
                     a.prior_penalty + b.prior_penalty, a.nonlinear or b.nonlinear,
                     score_tol=max(a.score_tol, b.score_tol))


@dataclass(frozen=True)
class _Gain:
    """``base`` with every acceleration scaled by the last global parameter (the gain)."""

    base: Evaluator

    def __call__(self, ctx: Context, f: Arr, k: Arr, w: Arr, local: Arr | None,
                 th: Arr) -> tuple[Arr, Arr]:
        s, a = self.base(ctx, f, k, w, local, th[:, :-1])
        return s, a * th[:, -1]


_GAIN = _Gain(_baseline)
SENSOR = ACCEL_GAIN
#: an instrument error is taken as e (2.7) times less likely a priori than an effect of the
#: machine: it is named only on evidence (a score difference of 2 is "not worth more than a
#: bare mention", Kass & Raftery (1995)), so an exact tie goes to the physical cause
SENSOR_PRIOR_PENALTY = 2.0
SENSOR_PHYSICS = ("accelerometer / recording gain error: every acceleration reading scaled by "
                  "accel_gain (an extra candidate the real data call for, not an effect)")


def gain_parameter(gain_max: float | None = None) -> Parameter:
    """The acceleration gain fitted up to ``gain_max``, the machine's model-free bound
    (:func:`.checks.gain_bounds`; None: the gain's whole range): a named gain never exceeds
    what the readings allow.  The start table keeps the whole range's node density."""
    if gain_max is None or gain_max >= SENSOR.max:
        return SENSOR
    lo = SENSOR.min
    nodes = max(3, int(np.ceil(SENSOR.nodes * np.log(gain_max / lo) / np.log(SENSOR.max / lo)
                               - 1e-9)))
    return dataclasses.replace(SENSOR, value=float(np.sqrt(lo * gain_max)), max=gain_max,
                               interest=(lo, gain_max), nodes=nodes)


def with_gain(base: Candidate, gain: Parameter = SENSOR) -> Candidate:
    """The combination of ``base`` and an acceleration gain error (``base+sensor_gain``),
    the gain fitted over ``gain``'s bounds."""
    return dataclasses.replace(
        base, name=f"{base.name}+sensor_gain", params=base.params + (gain,),
        evaluate=_Gain(base.evaluate),
        physics=f"{base.name} and an acceleration gain error (accel_gain)",
        signature=f"{base.signature}; plus the same acceleration factor at every point",
        prior_penalty=base.prior_penalty + SENSOR_PRIOR_PENALTY, base=base)


#: the combinations evaluated on a machine without and with a valve (the effects the thesis's
#: data point to: clearance for the constant machine's accelerations, fluid compliance for the
#: variable machine's closed-valve strokes), each with a gain error of the acceleration chain
COMBINED = {False: ("clearance",), True: ("clearance", "fluid_compliance")}


_CLEARANCE = ("gap (dead zone) in the crank link with a contact spring and contact damping "
              "(damping ratio 0.05)")


def catalogue(machine: str, has_valve: bool, gain_max: float | None = None,
              skip: Collection[str] = ()) -> tuple[Candidate, ...]:
    """Baseline first, then every effect that applies to the machine (a damper law needs the
    valve), the sensor-gain alternative, and the combinations of :data:`COMBINED` with a gain
    error.

    Parameters
    ----------
    machine
        the machine's name.
    has_valve
        whether the machine has a valve dashpot (the damper laws and per-angle damping).
    gain_max
        the machine's model-free bound of an acceleration gain (:func:`.checks.gain_bounds`):
        the gain candidates fit up to it, and are left out where it is below the gain's range
        (None: no bound, the whole range).
    skip
        candidates left out (:func:`.scope.skipped`): an effect, with its combinations; the
        ``sensor_gain``, with every combination with the gain.
    """
    gain = gain_parameter(gain_max)
    single = tuple(c for c in _single(machine, has_valve, gain) if c.name not in skip)
    if "sensor_gain" in skip:
        return single
    by_name = {c.name: c for c in single}
    return single + tuple(with_gain(by_name[n], gain) for n in COMBINED[has_valve]
                          if n in by_name)


_BASELINE = {False: "linear two-mass model, Kramer (1967) Eq. 6, with structural beam damping",
             True: "linear three-mass model, Kramer (1967) Eq. 14-15, one viscous damping "
                   "coefficient per valve angle, structural beam damping"}
_CLEARANCE_SIGNATURE = {
    False: "impacts: acceleration peaks (through the 500 Hz recording), little stroke",
    True: "impacts: acceleration peaks, strokes at closed valve"}


def _single(machine: str, has_valve: bool, gain: Parameter = SENSOR
            ) -> tuple[Candidate, ...]:
    local, local_nl = (DAMPING, DAMPING_NL) if has_valve else (None, None)
    out = [
        Candidate("baseline", machine, (), local, _baseline, _BASELINE[has_valve], "-"),
        Candidate("clearance", machine, (GAP, CONTACT), local_nl, _Tabled("clearance"),
                  _CLEARANCE, _CLEARANCE_SIGNATURE[has_valve], nonlinear=True,
                  score_tol=SCORE_TOL_IMPACT),
        Candidate("rod_kinematics", machine, (ROD,), local, _rod,
                  "finite connecting rod: u = R sin wt + sqrt(L^2 - R^2 cos^2 wt) - L",
                  "2nd and higher harmonics: acceleration peaks only; no p-p stroke change"),
    ]
    out += [
        Candidate("support_stiffness", machine, (SUPPORT,), local,
                  _Tabled("support_stiffness"),
                  "extra stiffness to ground at the beam (boom suspension, clamp restraint), "
                  "parallel to the beam spring",
                  "strokes and accelerations near the beam's resonance (the mode moves up)"),
        Candidate("crank_throw", machine, (THROW,), local, _Tabled("crank_throw"),
                  "the crank's throw off its printed value: every stroke and acceleration "
                  "scaled by the same factor",
                  "strokes and accelerations alike, the same factor at every point"),
        Candidate("hitch", machine, (HITCH_K, HITCH_M), local, _Tabled("hitch"),
                  "the housing held to the tractor by the hitch (a spring to ground) with the "
                  "hitch's moving mass",
                  "strokes and accelerations at every point (the housing's motion is "
                  "restrained: more of the throw reaches the beam)"),
        Candidate("block_mass", machine, (BLOCKS,), local, _Tabled("block_mass"),
                  "the added blocks count at the clamp as a fraction of their mass (they sit "
                  "beside the clamp on the flexible beam)",
                  "the configurations with blocks only (their beam mode moves)"),
    ]
    if has_valve:  # the laws of the valve dashpot
        out += [
            Candidate("coulomb_friction", machine, (FRICTION,), DAMPING_NL,
                      _Tabled("coulomb_friction"),
                      "dry seal friction on the piston in addition to the valve's viscous damping",
                      "stroke vs frequency and weight at one angle (partly absorbed by C)",
                      nonlinear=True),
            Candidate("orifice_quadratic", machine, (), C2, _Tabled("orifice_quadratic"),
                      "turbulent valve flow: damper force c2 v|v| (c2 per valve angle)",
                      "apparent damping that changes with frequency and weight at one angle",
                      nonlinear=True),
            Candidate("fluid_compliance", machine, (HYDRAULIC,), DAMPING, _fluid,
                      "hydraulic spring in series with the valve's damping (Maxwell element)",
                      "strokes at closed valve (a resonance of the boom on the oil spring)"),
        ]
    out.append(Candidate("bracket", machine, (BRACKET,), local, _Tabled("bracket"),
                         "the accelerometer on a mount that resonates (bracket_hz, damping ratio "
                         "0.05): the readings are the mount's motion",
                         "accelerations only, a factor that grows with the frequency",
                         SENSOR_PRIOR_PENALTY))
    out.append(Candidate("sensor_gain", machine, (gain,), local, _GAIN, SENSOR_PHYSICS,
                         "accelerations only, the same factor at every point",
                         SENSOR_PRIOR_PENALTY))
    return tuple(out)
