"""Periodic steady state of the (possibly nonlinear) shaker model, as the thesis measured it.

Public API (D: the diagnosis codes against these):

* :func:`steady_state` -- one point -> :class:`SteadyState` (readings + one period of signals);
* :func:`steady_states` -- many points at once (vectorised; what a fit calls) ->
  :class:`SteadyReadings` (arrays of readings);
* :func:`simulate_bruteforce` -- plain time integration of :func:`nlsys` with python-control's
  ``input_output_response`` until the transient has died, readings from the last cycles
  (median over cycles); independent of the fast solver, for checks and test-data generation;
* :func:`nlsys` -- the full model as a ``control.NonlinearIOSystem`` (``updfcn(t, x, u,
  params)``; no inputs: the crank is a prescribed motion, its speed program the parameter
  ``params["crank"]``).

Arguments shared by all of them:

plant
    :class:`shakerctl.model.machine.Configuration` (``machine.plant(spring, added_weight)``):
    its network, with the beam's structural damping where the machine has one, its beam
    spring and its added weight.
freq_cpm
    crank speed, cycles per minute.
damping_lb_s_in
    the per-angle damper coefficient of the variable machine, ``None`` for the constant one.
    Under ``orifice_quadratic`` it is ``c2`` in lb-s^2/in^2 (force ``c2 v|v|``); under every
    other effect (and the baseline) the viscous ``C`` in lb-s/in (force ``C v``; with
    ``coulomb_friction`` plus the dry friction, with ``fluid_compliance`` in series with the
    hydraulic spring).  See :attr:`shakerctl.effects.base.Effect.damping_meaning`.
effect
    ``None`` (baseline), one :class:`~shakerctl.effects.base.Effect`, or a tuple of effects
    filling different slots (kinematics / link / damper).
measurement
    :class:`shakerctl.model.scenario.MeasurementModel`.

Readings (the measurement model): ``stroke_pp_in`` is the peak-to-peak beam (clamp)
displacement over the steady-state period; ``accel_0p_in_s2`` the largest ``|a|`` of the beam
acceleration after the 2nd-order low-pass at ``measurement.accel_lowpass_hz`` (damping ratio
``accel_lowpass_damping_ratio``); ``accel_0p_raw_in_s2`` the same without the filter.  When the
steady state is not periodic (clearance can be chaotic) the readings are medians over cycles.
Readings are NOT quantised or noised here (that is the data generator's job).

Solver choice (details in the modules): linear models -> exact harmonic superposition
(:mod:`.harmonic`, ~0.1 ms per point); nonlinear -> Newton shooting on the period map with a
batched fixed-step RK4 that locates the contact switches (:mod:`.shooting`), falling back to
many cycles and medians for points with no stable periodic orbit (period doubling, chaos of the
impacting link; an unstable orbit is left along its unstable Floquet direction first). A lone
point or small cold batch pays the Python overhead of every sequential RK4 step, so there the
friction and orifice models use multiple shooting (the period in up to 32 segments, started
from the describing-function guess at their phases by :func:`_segment_guess` and integrated as
one batch; points it does not converge are re-solved by plain shooting), and the contact models
with a linear damper step by precomputed RK4 matrices within each contact mode (one matrix
product per step, located switches as before) -- see :mod:`.shooting` for why (and why not
multiple shooting with contact). Whole periods of the contact models with a linear damper
(shooting and the march of chaotic points) run in compiled code (:mod:`.march_jit`). Measured
in ``tests/benchmarks/test_bench_steady.py`` (figures in ``docs/findings.md``): a lone
nonlinear point is 421-9,250x the python-control brute force (9,250x a chaotic clearance
point), 1,288-123,914x per point in a batched grid call; agreement with the brute force
within 0.05 % on these points and within ``TOL_CHAOTIC`` (1.5 %) on chaotic clearance points in
``tests/test_steady_state.py`` (the cycle-to-cycle scatter is 1-3 %), unchanged by these
measures (multiple shooting converges to the same discrete orbit to ``NEWTON_TOL``; the matrix
steps and the compiled kernel are the same RK4 steps up to rounding). Results depend only on
the inputs: no state survives a call, and every point is solved with its own RK4 step count
(:func:`.shooting.n_steps_each`) in a batch of the points that share it, every column iterating
on its own, so a point's readings do not depend on the other points of the call, their order or
the call history. The test-data generator starts its brute force from :func:`linear_guess`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.effects.base import Effect
from shakerctl.model.machine import Configuration
from shakerctl.model.scenario import MeasurementModel
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.solvers import harmonic as _hb
from shakerctl.solvers import multishoot as _ms
from shakerctl.solvers import shooting as _sh
from shakerctl.solvers.build import build_model
from shakerctl.solvers.dynamics import Model, fastest_rates
from shakerctl.solvers.measurement_states import measured_by

if TYPE_CHECKING:
    import control

EffectArg = Effect | Sequence[Effect] | None
FArray = NDArray[np.float64]
#: a Floquet multiplier of modulus below ``1 + STABLE_TOL`` counts as inside the unit circle
#: (the shooting's own test); a linear model's multipliers lie strictly inside when its poles
#: are in the left half-plane
STABLE_TOL = 1e-4


@dataclass(frozen=True)
class SteadyState:
    """Steady state at one point: the readings and one period of the signals.

    ``t`` is one period (``n`` samples, end point excluded, starting at crank phase 0, i.e.
    ``u = R sin(w t)``); ``x_beam`` (in), ``a_beam`` (raw, in/s^2) and ``a_beam_filtered``
    (through the measurement low-pass) are sampled at ``t`` (for a non-periodic steady state:
    the cycle whose readings are closest to the medians).  ``v_rel_amp_in_s`` is half the
    peak-to-peak piston velocity relative to the cylinder (``nan`` for the constant machine):
    the ``V`` of :meth:`OrificeQuadratic.c2_for`.  ``method`` is ``"frequency-domain"``,
    ``"shooting"``, ``"cycles-median"`` or ``"bruteforce"``; ``n_cycles`` the number of cycles
    the readings are medians over (1 when periodic).
    """

    freq_cpm: float
    stroke_pp_in: float
    accel_0p_in_s2: float
    accel_0p_raw_in_s2: float
    t: FArray
    x_beam: FArray
    a_beam: FArray
    a_beam_filtered: FArray
    v_rel_amp_in_s: float = float("nan")
    periodic: bool = True
    method: str = "frequency-domain"
    n_cycles: int = 1
    extra: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        return {"freq_cpm": self.freq_cpm, "stroke_pp_in": self.stroke_pp_in,
                "accel_0p_in_s2": self.accel_0p_in_s2,
                "accel_0p_raw_in_s2": self.accel_0p_raw_in_s2,
                "v_rel_amp_in_s": self.v_rel_amp_in_s, "periodic": self.periodic,
                "method": self.method, "n_cycles": self.n_cycles}


@dataclass(frozen=True)
class SteadyReadings:
    """Readings at many points (arrays of shape ``(n_points,)``), see :class:`SteadyState`."""

    freq_cpm: FArray
    stroke_pp_in: FArray
    accel_0p_in_s2: FArray
    accel_0p_raw_in_s2: FArray
    v_rel_amp_in_s: FArray
    periodic: NDArray[np.bool_]
    method: tuple[str, ...]
    #: largest modulus of the period-1 orbit's Floquet multipliers per point (NaN where no
    #: orbit converged): from the shooting's monodromy, for a linear model ``exp(T max Re p)``
    #: over its poles ``p`` (``T`` the period)
    floquet_max_abs: FArray = field(default_factory=lambda: np.empty(0))

    @property
    def stable(self) -> tuple[bool | None, ...]:
        """Per point: the period-1 orbit is asymptotically stable (every Floquet multiplier
        inside the unit circle, to the shooting's 1e-4); None where no orbit converged."""
        return tuple(None if not np.isfinite(m) else bool(m < 1.0 + STABLE_TOL)
                     for m in self.floquet_max_abs.tolist())

    def summary(self) -> dict[str, Any]:
        return {"freq_cpm": self.freq_cpm.tolist(), "stroke_pp_in": self.stroke_pp_in.tolist(),
                "accel_0p_in_s2": self.accel_0p_in_s2.tolist(),
                "accel_0p_raw_in_s2": self.accel_0p_raw_in_s2.tolist(),
                "periodic": self.periodic.tolist(), "method": list(self.method),
                "stable": list(self.stable)}


def steady_state(plant: Configuration, freq_cpm: float, damping_lb_s_in: float | None,
                 effect: EffectArg, measurement: MeasurementModel) -> SteadyState:
    """Periodic steady state at one point (fast solver; see the module docstring).

    Linear models (baseline, ``rod_kinematics``, ``fluid_compliance``): exact superposition of
    the harmonics of the crank motion through the closed-form FRF and the low-pass
    (:mod:`shakerctl.solvers.harmonic`).  Nonlinear models: shooting (Newton on the period
    map, batched RK4, :mod:`shakerctl.solvers.shooting`), falling back to many cycles and
    medians when no stable periodic orbit is found.
    """
    damp = None if damping_lb_s_in is None else [damping_lb_s_in]
    res = _solve([plant], np.array([float(freq_cpm)]), damp, effect, measurement, signals=True)
    return res[1][0]


def steady_states(plants: Configuration | Sequence[Configuration], freq_cpm: ArrayLike,
                  damping_lb_s_in: ArrayLike | None, effect: EffectArg,
                  measurement: MeasurementModel,
                  effect_params: Mapping[str, ArrayLike] | None = None) -> SteadyReadings:
    """Readings at many points at once (vectorised over points; use this inside fits).

    ``plants`` is one plant for all points or one per point (same machine); ``freq_cpm`` and
    ``damping_lb_s_in`` broadcast to the number of points (``damping`` ``None`` for the
    constant machine).  ``effect_params`` optionally gives per-point values of the effect's
    global parameters (arrays broadcasting to the points), overriding the instance's: e.g.
    ``steady_states(plants, f, None, Clearance(), meas, effect_params={"gap_in": g,
    "contact_stiffness_lb_in": k})`` evaluates a whole table of parameter sets in ONE batch.
    Per point: ``gap_in``, ``contact_stiffness_lb_in``, ``friction_lb``,
    ``hydraulic_stiffness_lb_in`` (``rod_length_in`` must be one value per call).  Each point
    is solved with its own RK4 step count, in a batch of the points that share it.
    """
    freq = np.atleast_1d(np.asarray(freq_cpm, dtype=float))
    plist: list[Configuration] = (list(plants) if isinstance(plants, list | tuple)
                                  else [plants] * len(freq))  # type: ignore[list-item]
    if len(plist) == 1 and len(freq) > 1:
        plist = plist * len(freq)
    if len(freq) == 1 and len(plist) > 1:
        freq = np.full(len(plist), freq[0])
    if len(plist) != len(freq):
        raise ValueError(f"{len(plist)} plants for {len(freq)} frequencies")
    return _solve(plist, freq, damping_lb_s_in, effect, measurement, signals=False,
                  effect_params=effect_params)[0]


def linear_guess(model: Model, omega: FArray, measurement: MeasurementModel) -> dict[str, FArray]:
    """Linear steady state with the valve's law replaced by its describing-function
    equivalent (and a contact link rigid)."""
    lin = _hb.linear_periodic(model, omega, measurement, n=128, upsample=2)
    if model.has_valve and not model.maxwell and not model.damper.linear:
        c_eq = np.maximum(model.law.equivalent_viscous(
            0.5 * model.r * omega, model.coeff), 1e-3)
        for _ in range(8):
            lin = _hb.linear_periodic(model, omega, measurement, n=128, upsample=2, c_eq=c_eq)
            new = np.maximum(model.law.equivalent_viscous(lin["v_rel_amp"], model.coeff),
                             1e-3)
            c_eq = np.sqrt(c_eq * new)
    return lin


def _segment_guess(model: Model, omega: FArray, lin: dict[str, FArray], nseg: int) -> FArray:
    """The guess ``lin`` (:func:`linear_guess`) at the phases ``k / nseg``: ``(n_states, B, nseg)``
    (a contact link at rest in its rigid position, as in ``lin["state0"]``)."""
    phases = 2.0 * math.pi * np.arange(nseg) / nseg
    return _hb.states_at(model, lin["spectra"], phases)  # type: ignore[arg-type]


def _solve(plants: list[Configuration], freq: FArray, damping: ArrayLike | None, effect: EffectArg,
           measurement: MeasurementModel, signals: bool,
           effect_params: Mapping[str, ArrayLike] | None = None
           ) -> tuple[SteadyReadings, list[SteadyState]]:
    damp = None if damping is None else np.broadcast_to(np.asarray(damping, dtype=float),
                                                        freq.shape)
    measurement = measured_by(effect, measurement)
    model = build_model(plants, damp, effect, effect_params)
    omega = np.asarray(cpm_to_rad_s(freq), dtype=float)
    b = len(freq)
    if model.is_linear():
        mats = (model.rigid if model.rigid is not None else model).linear_matrices()
        lin = _hb.linear_periodic(model, omega, measurement, matrices=mats, state0=False)
        vr = lin["v_rel_amp"]
        # the multipliers are a reading of the batch (a lone point's state has none)
        floquet = np.full(b, np.nan) if signals else _linear_floquet(mats[0], omega)
        out = SteadyReadings(freq, lin["stroke"], lin["accel"], lin["accel_raw"], vr,
                             np.ones(b, bool), ("frequency-domain",) * b, floquet)
        states: list[SteadyState] = []
        if signals:
            m = lin["x_beam"].shape[1]
            for i in range(b):
                t = np.arange(m) * (2.0 * np.pi / omega[i]) / m
                states.append(SteadyState(float(freq[i]), float(lin["stroke"][i]),
                                          float(lin["accel"][i]), float(lin["accel_raw"][i]),
                                          t, lin["x_beam"][i], lin["a_beam"][i],
                                          lin["a_filt"][i], float(vr[i])))
        return out, states
    guess = linear_guess(model, omega, measurement)
    osc, dec = fastest_rates(model, omega, guess["v_rel_amp"])
    steps = _sh.n_steps_each(omega, osc, dec)
    # every point is solved with its own step count, in a batch of the points that share it:
    # a point's readings do not depend on the other points of the call
    groups = [(int(n), np.flatnonzero(steps == n)) for n in np.unique(steps)]
    stroke = np.full(b, np.nan)
    accel = np.full(b, np.nan)
    raw = np.full(b, np.nan)
    vamp = np.full(b, np.nan)
    good = np.zeros(b, bool)
    floquet = np.full(b, np.nan)
    methods = ["shooting"] * b
    states = []
    sig: dict[int, tuple[FArray, FArray, FArray, int, int, int]] = {}
    for n, ix in groups:
        part = _solve_nonlinear(model.take(ix), omega[ix], _take_guess(guess, ix), n,
                                measurement)
        stroke[ix], accel[ix], raw[ix], vamp[ix] = (part["stroke"], part["accel"],
                                                    part["accel_raw"], part["v_rel_amp"])
        good[ix] = part["periodic"]
        floquet[ix] = part["floquet_max_abs"]
        for j, i in enumerate(map(int, ix)):
            methods[i] = "shooting" if part["periodic"][j] else "cycles-median"
            if signals:
                sig[i] = (part["x_beam"][j], part["a_beam"][j], part["a_filt"][j],
                          int(part["n_cycles"][j]), n, int(part["iterations"]))
    if not model.has_valve:
        vamp[:] = np.nan
    out = SteadyReadings(freq, stroke, accel, raw, vamp, good.copy(), tuple(methods), floquet)
    if signals:
        for i in range(b):
            sx, sa, sf, ncyc, n_steps, iters = sig[i]
            t = np.arange(n_steps) * (2.0 * np.pi / omega[i]) / n_steps
            states.append(SteadyState(float(freq[i]), float(stroke[i]), float(accel[i]),
                                      float(raw[i]), t, sx, sa, sf, float(vamp[i]),
                                      bool(good[i]), methods[i], ncyc,
                                      {"n_steps": n_steps, "newton_iterations": iters}))
    return out, states


def _floquet(mono: FArray, converged: NDArray[np.bool_]) -> FArray:
    """The largest Floquet multiplier modulus of each converged orbit (NaN elsewhere)."""
    out = np.full(converged.shape, np.nan)
    ok = np.flatnonzero(converged & np.all(np.isfinite(mono), axis=(1, 2)))
    if ok.size:
        out[ok] = np.abs(np.linalg.eigvals(mono[ok])).max(axis=1)
    return out


def _linear_floquet(a: FArray, omega: FArray) -> FArray:
    """``exp(T max Re p)`` over the poles ``p`` of a linear model (its
    :meth:`~shakerctl.solvers.dynamics.Model.linear_matrices` ``a``, ``(n, n, B)``), per point
    (``T = 2 pi / w``): the largest modulus of the Floquet multipliers ``exp(p T)`` of its
    periodic response."""
    poles = np.linalg.eigvals(np.moveaxis(a, -1, 0))
    with np.errstate(over="ignore"):
        return np.asarray(np.exp(poles.real.max(axis=1) * 2.0 * np.pi / omega))


def _take_guess(guess: dict[str, FArray], ix: NDArray[np.intp]) -> dict[str, FArray]:
    """The describing-function guess (:func:`linear_guess`) of the points ``ix``."""
    return {k: (v[:, ix] if k == "state0" else v.take(ix) if k == "spectra" else v[ix])
            for k, v in guess.items()}


def _solve_nonlinear(model: Model, omega: FArray, guess: dict[str, FArray], n_steps: int,
                     measurement: MeasurementModel) -> dict[str, Any]:
    """Periodic steady states of a batch sharing ``n_steps``: shooting from the guess, and
    the many-cycles march (medians) for the points with no stable periodic orbit."""
    b = omega.size
    x0 = guess["state0"].copy()
    nseg = 1 if model.maxwell else _ms.segments_for(b, n_steps, model.clearance is not None)
    if nseg > 1:
        orb = _ms.shoot_cold(model, omega, x0, _segment_guess(model, omega, guess, nseg),
                             n_steps)
    else:
        orb = _sh.shoot(model, omega, x0, n_steps)
    good = orb.stable
    out: dict[str, Any] = {k: np.full(b, np.nan) for k in ("stroke", "accel", "accel_raw",
                                                            "v_rel_amp")}
    out.update(periodic=good.copy(), n_cycles=np.ones(b, int), iterations=orb.iterations,
               floquet_max_abs=_floquet(orb.mono, orb.converged),
               x_beam=[np.empty(0)] * b, a_beam=[np.empty(0)] * b, a_filt=[np.empty(0)] * b)
    if np.any(good):
        gi = np.flatnonzero(good)
        rd = _hb.readings(orb.x_beam[gi], orb.a_beam[gi], omega[gi], measurement)
        out["stroke"][gi], out["accel"][gi] = rd["stroke"], rd["accel"]
        out["accel_raw"][gi] = rd["accel_raw"]
        with np.errstate(invalid="ignore"):
            out["v_rel_amp"][gi] = 0.5 * (orb.v_rel[gi].max(axis=1)
                                          - orb.v_rel[gi].min(axis=1))
        for j, i in enumerate(map(int, gi)):
            out["x_beam"][i], out["a_beam"][i] = orb.x_beam[i], orb.a_beam[i]
            out["a_filt"][i] = rd["a_filt"][j]
    bad = np.flatnonzero(~good)
    if bad.size:
        start = orb.x0[:, bad]
        # an unstable periodic orbit (period doubling, chaos): leave it along its unstable
        # Floquet direction, else the march lingers near it and reads the wrong cycle
        start = start + np.where(orb.converged[bad], _sh.UNSTABLE_KICK, 0.0) * \
            orb.unstable_dir[:, bad]
        start = np.where(np.isfinite(start), start, guess["state0"][:, bad])
        _, rx, ra, rv = _sh.march(model.take(bad), omega[bad], start, n_steps,
                                  _sh.FALLBACK_CYCLES)
        med = _cycle_medians(rx, ra, rv, omega[bad], n_steps, measurement, _sh.FALLBACK_SKIP)
        for key in ("stroke", "accel", "accel_raw", "v_rel_amp"):
            out[key][bad] = med[key]
        out["n_cycles"][bad] = med["n_cycles"]
        for j, i in enumerate(map(int, bad)):
            out["x_beam"][i], out["a_beam"][i] = med["x_beam"][j], med["a_beam"][j]
            out["a_filt"][i] = med["a_filt"][j]
    return out


def _cycle_medians(rx: FArray, ra: FArray, rv: FArray, omega: FArray, n_steps: int,
                   measurement: MeasurementModel, skip: int = _sh.FALLBACK_SKIP
                   ) -> dict[str, Any]:
    """Per-cycle readings of a long record (filtered over the whole record), medians."""
    b, total = rx.shape
    cycles = total // n_steps
    af = _filtered_record(ra, omega / cycles, measurement)
    xs = rx.reshape(b, cycles, n_steps)[:, skip:]
    a_s = ra.reshape(b, cycles, n_steps)[:, skip:]
    fs = af.reshape(b, cycles, n_steps)[:, skip:]
    vs = rv.reshape(b, cycles, n_steps)[:, skip:]
    st = xs.max(axis=2) - xs.min(axis=2)
    ac = np.abs(fs).max(axis=2)
    rw = np.abs(a_s).max(axis=2)
    va = 0.5 * (vs.max(axis=2) - vs.min(axis=2))
    m_st, m_ac = np.median(st, axis=1), np.median(ac, axis=1)
    dist = np.abs(st / m_st[:, None] - 1.0) + np.abs(ac / m_ac[:, None] - 1.0)
    rep = np.argmin(dist, axis=1)
    ib = np.arange(b)
    return {"stroke": m_st, "accel": m_ac, "accel_raw": np.median(rw, axis=1),
            "v_rel_amp": np.median(va, axis=1), "n_cycles": cycles - skip,
            "x_beam": xs[ib, rep], "a_beam": a_s[ib, rep], "a_filt": fs[ib, rep]}


def _filtered_record(a_beam: FArray, omega: FArray, measurement: MeasurementModel) -> FArray:
    """The acceleration record ``a_beam`` (``(B, M)``, one period ``2 pi / omega`` of the
    record) through the reading chain, per harmonic: the ``a_filt`` of
    :func:`.harmonic.readings` at ``upsample=1``, without its stroke and peaks."""
    m = a_beam.shape[-1]
    kk = np.arange(m // 2 + 1)
    fs = kk[None, :] * np.asarray(omega, float)[:, None] / (2.0 * math.pi)
    return _hb.upsampled(np.fft.rfft(a_beam, axis=-1) * _hb.reading_frf(fs, measurement), m, m)


def simulate_bruteforce(plant: Configuration, freq_cpm: float, damping_lb_s_in: float | None,
                        effect: EffectArg, measurement: MeasurementModel,
                        seconds: float | None = None, cycles: int = 6,
                        samples_per_cycle: int = 2000, rtol: float = 1e-6,
                        method: str = "LSODA", start: str = "linear") -> SteadyState:
    """Brute-force steady state: :func:`shakerctl.solvers.timedomain.simulate` of
    :func:`nlsys` (``control.input_output_response``).

    Integrates from ``start`` -- ``"linear"``: the baseline linear steady state at phase 0
    (rigid link, damper at its describing-function equivalent), or ``"rest"`` -- for
    ``seconds`` (default: long enough for the slowest mode of the linear model to decay by
    ~1e-3, at least 4 s; from rest twice that) with ``solve_ivp(method, rtol)``, then reads
    the last ``cycles`` crank periods cycle by cycle (``samples_per_cycle`` dense-output
    samples each) and reports the medians (``periodic`` when the cycles agree within 1e-3).
    The low-pass is integrated as two extra states.  Slow (seconds per point): for checks and
    test-data generation.
    """
    from shakerctl.solvers import bruteforce as _bf  # python-control, for the checks only

    model = build_model([plant], None if damping_lb_s_in is None
                        else np.array([float(damping_lb_s_in)]), effect)
    damp = damping_lb_s_in if model.has_valve else None
    omega = np.asarray(cpm_to_rad_s([freq_cpm]), dtype=float)
    if start == "linear":
        x0 = linear_guess(model, omega, measurement)["state0"][:, 0]
    elif start == "rest":
        x0 = np.zeros(model.n_states)
    else:
        raise ValueError(f"start must be 'linear' or 'rest', got {start!r}")
    if seconds is None:
        c_eq = damp
        if damp is not None and not model.damper.linear:
            c_eq = float(linear_guess(model, omega, measurement)["v_rel_amp"][0])
            c_eq = float(np.ravel(model.law.equivalent_viscous(c_eq, damp))[0])
        seconds = max(4.0, _bf.settle_seconds(plant, c_eq) * (2.0 if start == "rest" else 1.0))
    res = _bf.bruteforce(plant, float(freq_cpm), damp, effect, measurement, x0, seconds,
                         cycles, samples_per_cycle, rtol, method)
    y, spc = res["y"], res["spc"]
    per = [y[:, c * spc:(c + 1) * spc + 1] for c in range(cycles)]
    st = np.array([np.ptp(p[0]) for p in per])
    ac = np.array([np.max(np.abs(p[2])) for p in per])
    rw = np.array([np.max(np.abs(p[1])) for p in per])
    va = np.array([0.5 * np.ptp(p[4]) for p in per])
    m_st, m_ac = float(np.median(st)), float(np.median(ac))
    periodic = bool(np.ptp(st) <= 1e-3 * m_st and np.ptp(ac) <= 1e-3 * m_ac)
    last = per[-1]
    t = res["t"][(cycles - 1) * spc:cycles * spc] - res["t"][(cycles - 1) * spc]
    return SteadyState(float(freq_cpm), m_st, m_ac, float(np.median(rw)), t,
                       last[0, :spc], last[1, :spc], last[2, :spc],
                       float(np.median(va)) if model.has_valve else float("nan"),
                       periodic, "bruteforce", cycles,
                       {"seconds": float(res["t"][-1]), "cycle_strokes": st.tolist(),
                        "cycle_accels": ac.tolist()})


def nlsys(plant: Configuration, damping_lb_s_in: float | None, effect: EffectArg,
          measurement: MeasurementModel, freq_cpm: float = float("nan")
          ) -> control.NonlinearIOSystem:
    """The full (nonlinear) model as a python-control system, ``updfcn(t, x, u, params)``.

    Built by :func:`shakerctl.solvers.timedomain.extended_system`.  No inputs; parameter
    ``params["crank"]`` (a :class:`~shakerctl.solvers.timedomain.SpeedRamp`, default the
    constant ``freq_cpm``) sets the crank's speed and ``u(t)`` follows the effect's kinematics
    (phase 0 at ``t = 0``).  Outputs ``["x_beam",
    "a_beam", "a_beam_filtered", "u", "v_rel"]``.  States (named on the system): the mechanical
    states of :mod:`shakerctl.solvers.dynamics` (positions ``x_<beam>``, with clearance the
    link's stretch ``e_<crank>``, the velocities ``v_<body>``, with ``fluid_compliance`` the oil
    spring's deflection ``s_<valve>``) and the two low-pass states ``a_filt, a_filt_dot``.
    """
    from shakerctl.solvers import bruteforce as _bf

    return _bf.make_nlsys(plant, damping_lb_s_in, effect, measurement, freq_cpm)
