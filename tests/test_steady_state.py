"""Fast steady-state solver vs brute-force python-control integration, every effect.

The fast solver (frequency-domain superposition for the linear models, batched RK4 shooting
for the nonlinear ones) must agree with ``simulate_bruteforce`` (``input_output_response`` of
``nlsys`` until the transient has died) to 0.5 % in stroke and in filtered zero-to-peak
acceleration, at points spanning the parameters' ranges of interest.  Where the impacting link is
chaotic both report medians over cycles; those agree to the statistical scatter (1.5 %).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from shakerctl.effects import (
    Clearance,
    CoulombFriction,
    FluidCompliance,
    OrificeQuadratic,
    RodKinematics,
)
from shakerctl.model import linear
from shakerctl.model.scenario import load_scenario
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.solvers import multishoot, shooting
from shakerctl.solvers.steady import (
    SteadyState,
    nlsys,
    simulate_bruteforce,
    steady_state,
    steady_states,
)
from tests import references

SC = load_scenario()
MEAS = SC.measurement
ZETA = 0.05  # "a few percent" of structural damping (shorter brute-force transients)
CON = SC.constant.with_beam_damping_ratio(ZETA)
VAR = SC.variable.with_beam_damping_ratio(ZETA)
TOL = 5e-3
TOL_CHAOTIC = 1.5e-2


def test_baseline_equals_linear_frf():
    for mach, damping in ((CON, None), (VAR, 2.5)):
        plant = mach.plant(52.0 if damping is None else 68.0, 35.0)
        freq = np.array([325.0, 457.0, 600.0])
        w = cpm_to_rad_s(freq)
        h = linear.plant_frf(plant, w, damping)
        r = steady_states(plant, freq, damping, None, MEAS)
        np.testing.assert_allclose(r.stroke_pp_in, linear.stroke_pp_in(h, 2.0), rtol=1e-5)
        np.testing.assert_allclose(r.accel_0p_raw_in_s2, linear.accel_0p_in_s2(h, w, 2.0),
                                   rtol=1e-5)
        one = steady_state(plant, 457.0, damping, None, MEAS)
        assert isinstance(one, SteadyState)
        assert one.stroke_pp_in == pytest.approx(r.stroke_pp_in[1], rel=1e-9)
        assert np.ptp(one.x_beam) == pytest.approx(one.stroke_pp_in, rel=1e-4)
        assert len(one.t) == len(one.a_beam_filtered)


def test_nonlinear_model_without_effect_equals_linear_model():
    """The shooting path on the nonlinear equations of an effect-free model (forced there
    by a negligible friction) reproduces plant_frf: one model, two solvers."""
    plant = VAR.plant(68.0, 0.0)
    freq = np.array([325.0, 498.0])
    w = cpm_to_rad_s(freq)
    h = linear.plant_frf(plant, w, 3.0)
    r = steady_states(plant, freq, 3.0, CoulombFriction(1e-9), MEAS)
    assert set(r.method) == {"shooting"}
    # equal up to the RK4 discretisation error of the shooting solver (~1e-5 at 128 steps)
    np.testing.assert_allclose(r.stroke_pp_in, linear.stroke_pp_in(h, 2.0), rtol=1e-4)
    # (the raw peak is read on the RK4 nodes: up to (pi/N)^2/2 low)
    np.testing.assert_allclose(r.accel_0p_raw_in_s2, linear.accel_0p_in_s2(h, w, 2.0),
                               rtol=5e-4)
    base = steady_states(plant, freq, 3.0, None, MEAS)
    np.testing.assert_allclose(r.accel_0p_in_s2, base.accel_0p_in_s2, rtol=1e-4)


@pytest.mark.slow
def test_bruteforce_from_rest_equals_linear_frf():
    """The brute force alone (from rest, nothing of the fast solver) reproduces plant_frf."""
    plant = VAR.plant(68.0, 35.0)
    w = float(cpm_to_rad_s(408.0))
    h = linear.plant_frf(plant, w, 2.0)
    brute = simulate_bruteforce(plant, 408.0, 2.0, None, MEAS, start="rest", cycles=3)
    assert brute.stroke_pp_in == pytest.approx(float(linear.stroke_pp_in(h, 2.0)), rel=1e-3)
    assert brute.accel_0p_raw_in_s2 == pytest.approx(float(linear.accel_0p_in_s2(h, w, 2.0)),
                                                     rel=1e-3)


def test_nlsys_is_a_python_control_system():
    sys_ = nlsys(VAR.plant(68.0), 3.0, FluidCompliance(2000.0), MEAS, freq_cpm=408.0)
    assert sys_.ninputs == 0
    assert sys_.output_labels == ["x_beam", "a_beam", "a_beam_filtered", "u", "v_rel"]
    assert sys_.state_labels == ["x_rod", "v_housing", "v_rod", "s_cylinder", "a_filt",
                                 "a_filt_dot"]
    dx = sys_._rhs(0.0, np.zeros(sys_.nstates), np.zeros(0))
    assert dx.shape == (6,) and np.all(np.isfinite(dx))


def test_batched_equals_single_in_any_order():
    """A point's readings do not depend on the points solved with it, their order or the
    calls before (each point has its own step count; no state survives a call)."""
    plant = VAR.plant(68.0, 35.0)
    freq = np.array([325.0, 457.0, 535.0])
    damping = np.array([1.0, 4.0, 12.0])
    eff = CoulombFriction(80.0)
    batch = steady_states(plant, freq, damping, eff, MEAS)
    again = steady_states(plant, freq, damping, eff, MEAS)
    rev = steady_states(plant, freq[::-1], damping[::-1], eff, MEAS)
    np.testing.assert_array_equal(again.stroke_pp_in, batch.stroke_pp_in)
    np.testing.assert_allclose(rev.stroke_pp_in[::-1], batch.stroke_pp_in, rtol=1e-9)
    np.testing.assert_allclose(rev.accel_0p_in_s2[::-1], batch.accel_0p_in_s2, rtol=1e-9)
    for i in range(3):
        one = steady_state(plant, freq[i], damping[i], eff, MEAS)
        # the same orbit to the Newton tolerance (a lone point uses multiple shooting)
        assert one.stroke_pp_in == pytest.approx(batch.stroke_pp_in[i], rel=1e-6)
        assert one.accel_0p_in_s2 == pytest.approx(batch.accel_0p_in_s2[i], rel=1e-6)


def test_chaotic_point_independent_of_its_batch():
    """A chaotic clearance point (read as medians over cycles) gives bitwise the same readings
    alone, in a batch, and after other calls."""
    plant = CON.plant(38.0, 35.0)
    eff = Clearance(0.10, 1e4)
    one = steady_state(plant, 325.0, None, eff, MEAS)
    assert one.method == "cycles-median"
    steady_states(plant, np.array([408.0, 535.0]), None, Clearance(0.05, 5e4), MEAS)
    batch = steady_states([plant, CON.plant(52.0, 0.0), plant], np.array([325.0, 457.0, 600.0]),
                          None, eff, MEAS, effect_params={"contact_stiffness_lb_in":
                                                          [1e4, 1e5, 1e4]})
    assert batch.stroke_pp_in[0] == one.stroke_pp_in
    assert batch.accel_0p_in_s2[0] == one.accel_0p_in_s2


def test_solver_caches_change_no_result():
    """The solver's caches keyed by value (the crank's spectrum and phase basis, a
    configuration's assembly and its network extended by the effects) only save time: the
    same points give bitwise the same readings with the caches empty, and after calls that
    filled them with other configurations; the arrays they hand out are read-only."""
    from shakerctl.solvers import build, harmonic

    caches = (harmonic._crank_spectrum, harmonic._phase_basis, build._configuration_cached,
              build._extended_cached)
    freq = np.array([325.0, 535.0])

    def readings() -> list[np.ndarray]:
        out = []
        for r in (steady_states(CON.plant(38.0, 35.0), freq, None, Clearance(0.10, 1e4), MEAS),
                  steady_states(VAR.plant(68.0, 35.0), freq, np.array([1.0, 12.0]),
                                CoulombFriction(80.0), MEAS),
                  steady_states(VAR.plant(52.0, 0.0), freq, np.array([4.0, 30.0]), None,
                                MEAS)):
            out += [np.asarray(r.stroke_pp_in), np.asarray(r.accel_0p_in_s2)]
        return out

    for c in caches:
        c.cache_clear()
    cold = readings()
    assert all(c.cache_info().currsize for c in caches)
    steady_states(CON.plant(52.0, 10.0), np.array([408.0, 600.0]), None, Clearance(0.05, 5e4),
                  MEAS)
    steady_states(VAR.plant(38.0, 0.0), np.array([457.0]), np.array([2.0]), None, MEAS)
    warm = readings()
    assert all(c.cache_info().hits for c in caches)
    for a, b in zip(cold, warm, strict=True):
        np.testing.assert_array_equal(a, b)
    w, e = harmonic._phase_basis(5, (0.0, 1.0))
    assert not (w.flags.writeable or e.flags.writeable)


def test_multiple_shooting_and_affine_steps_equal_plain_shooting(monkeypatch):
    """The lone-point accelerations (segments, affine contact steps) reach the orbit that
    plain single shooting with four rhs calls per step reaches, to the Newton tolerance."""
    plant = VAR.plant(68.0, 35.0)
    fric = (plant, 498.0, 8.0, CoulombFriction(100.0), MEAS)
    contact = (VAR.plant(68.0, 0.0), 408.0, 3.0, Clearance(0.01, 1e5), MEAS)
    fast = [steady_state(*fric), steady_state(*contact)]
    assert fast[0].method == fast[1].method == "shooting"
    monkeypatch.setattr(multishoot, "MAX_SEGMENTS", 1)
    monkeypatch.setattr(shooting, "is_affine", lambda model: False)
    plain = [steady_state(*fric), steady_state(*contact)]
    for f, p in zip(fast, plain, strict=True):
        assert f.stroke_pp_in == pytest.approx(p.stroke_pp_in, rel=1e-6)
        assert f.accel_0p_in_s2 == pytest.approx(p.accel_0p_in_s2, rel=1e-6)
        assert f.accel_0p_raw_in_s2 == pytest.approx(p.accel_0p_raw_in_s2, rel=1e-6)


def test_non_periodic_fallback_reads_medians(monkeypatch):
    """With Newton disabled every point goes through the many-cycles fallback, whose medians
    of a periodic response equal the periodic readings."""
    plant = CON.plant(52.0, 0.0)
    eff = Clearance(0.02, 5e4)
    ref = steady_state(plant, 408.0, None, eff, MEAS)
    monkeypatch.setattr(shooting, "MAX_NEWTON", 0)
    fb = steady_state(plant, 408.0, None, eff, MEAS)
    assert fb.method == "cycles-median" and not fb.periodic and fb.n_cycles > 10
    assert fb.stroke_pp_in == pytest.approx(ref.stroke_pp_in, rel=2e-3)
    assert fb.accel_0p_in_s2 == pytest.approx(ref.accel_0p_in_s2, rel=5e-3)


CASES = [
    # (id, machine, spring, weight, freq, damping, effect)
    ("clearance-var-small", "variable", 68.0, 0.0, 408.0, 3.0, Clearance(0.01, 1e5)),
    ("clearance-var-large", "variable", 68.0, 35.0, 535.0, 1.2, Clearance(0.10, 1e4)),
    ("clearance-con-small", "constant", 52.0, 0.0, 457.0, None, Clearance(0.01, 1e5)),
    ("clearance-con-large", "constant", 38.0, 35.0, 325.0, None, Clearance(0.10, 1e4)),
    ("rod-var", "variable", 68.0, 0.0, 498.0, 2.0, RodKinematics(4.0)),
    ("rod-con", "constant", 68.0, 35.0, 600.0, None, RodKinematics(12.0)),
    ("coulomb-40", "variable", 68.0, 0.0, 325.0, 1.0, CoulombFriction(40.0)),
    ("coulomb-100", "variable", 68.0, 35.0, 498.0, 8.0, CoulombFriction(100.0)),
    ("orifice-open", "variable", 68.0, 0.0, 408.0, 0.03, OrificeQuadratic()),
    ("orifice-closed", "variable", 68.0, 35.0, 535.0, 0.6, OrificeQuadratic()),
    ("compliance-800", "variable", 68.0, 0.0, 457.0, 4.0, FluidCompliance(800.0)),
    ("compliance-4000", "variable", 68.0, 35.0, 325.0, 20.0, FluidCompliance(4000.0)),
]


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_fast_solver_matches_bruteforce(case, figures):
    _, machine, spring, weight, freq, damping, effect = case
    plant = (CON if machine == "constant" else VAR).plant(spring, weight)
    fast = steady_state(plant, freq, damping, effect, MEAS)
    chaotic = fast.method == "cycles-median"
    # the brute force of these inputs, stored per content (tests/references.py)
    brute = references.bruteforce_steady_state(f"steady-{case[0]}", plant, freq, damping,
                                               effect, MEAS, cycles=24 if chaotic else 4)
    tol = TOL_CHAOTIC if chaotic else TOL
    figures(f"[{case[0]}] {fast.method}: stroke {fast.stroke_pp_in:.4f} vs {brute.stroke_pp_in:.4f}"
          f" ({fast.stroke_pp_in / brute.stroke_pp_in - 1:+.1e}), accel {fast.accel_0p_in_s2:.1f}"
          f" vs {brute.accel_0p_in_s2:.1f} ({fast.accel_0p_in_s2 / brute.accel_0p_in_s2 - 1:+.1e})")
    assert fast.stroke_pp_in == pytest.approx(brute.stroke_pp_in, rel=tol)
    assert fast.accel_0p_in_s2 == pytest.approx(brute.accel_0p_in_s2, rel=tol)
    if not chaotic:
        assert brute.periodic
    if machine == "variable":
        assert fast.v_rel_amp_in_s == pytest.approx(brute.v_rel_amp_in_s, rel=0.02)
    else:
        assert math.isnan(fast.v_rel_amp_in_s)


@pytest.mark.parametrize("effect,name,values", [
    (CoulombFriction(), "friction_lb", [40.0, 70.0, 100.0]),
    (FluidCompliance(), "hydraulic_stiffness_lb_in", [800.0, 2000.0, 4000.0]),
    (Clearance(0.05, 3e4), "gap_in", [0.01, 0.04, 0.1]),
])
def test_per_point_effect_params_equal_separate_calls(effect, name, values):
    plant = VAR.plant(68.0, 0.0)
    freq = np.array([325.0, 457.0, 535.0])
    r = steady_states(plant, freq, 3.0, effect, MEAS, effect_params={name: values})
    for i, v in enumerate(values):
        one = steady_states(plant, freq[i:i + 1], 3.0, dataclasses.replace(effect, **{name: v}),
                            MEAS)
        tol = 5e-3 if one.method[0] == "cycles-median" else 1e-3
        assert r.stroke_pp_in[i] == pytest.approx(one.stroke_pp_in[0], rel=tol)
        assert r.accel_0p_in_s2[i] == pytest.approx(one.accel_0p_in_s2[0], rel=tol)
    with pytest.raises(ValueError, match="per-point"):
        steady_states(plant, freq, 3.0, None, MEAS, effect_params={name: values})


@pytest.mark.parametrize("mach", ["constant", "variable"])
def test_compiled_march_is_the_numpy_integration(mach: str) -> None:
    """The compiled march (:mod:`shakerctl.solvers.march_jit`) takes the same steps as the
    vectorised numpy integration, switches included: equal to rounding over 3 impacting
    cycles (a chaotic point's rounding differences grow, so short)."""
    from shakerctl.solvers import march_jit
    from shakerctl.solvers.build import build_model
    from tests.impacting import impacting_batch

    plants, damp, model, omega, x0 = impacting_batch(CON if mach == "constant" else VAR, MEAS,
                                                     12)  # > the affine limit
    assert march_jit.supported(model)
    ref = shooting.integrate(model, omega, x0, 256, cycles=3, record=omega.size,
                             compiled=False)
    got = march_jit.integrate(model, omega, x0, 256, 3, record=omega.size)
    names = ("x_end", "x_beam", "a_beam", "v_rel")
    for name, r, g in zip(names, ref, got, strict=True):
        if name == "v_rel" and mach == "constant":
            assert np.all(np.isnan(g))
            continue
        assert np.max(np.abs(g - r)) <= 1e-9 * np.max(np.abs(r)), name
    # a small batch recording its first columns (the shooting's call; numpy takes the exact
    # affine steps of :mod:`shakerctl.solvers.affine` there)
    few = np.arange(5)
    ref = shooting.integrate(model.take(few), omega[few], x0[:, few], 256, cycles=2, record=2,
                             compiled=False)
    got = shooting.integrate(model.take(few), omega[few], x0[:, few], 256, cycles=2, record=2)
    for name, r, g in zip(names, ref, got, strict=True):
        assert g.shape == r.shape, name
        if name == "v_rel" and mach == "constant":
            continue
        assert np.max(np.abs(g - r)) <= 1e-9 * np.max(np.abs(r)), name
    assert not march_jit.supported(build_model(plants, damp, None))


@pytest.mark.parametrize("mach", ["constant", "variable"])
def test_compiled_monodromy_is_the_derivative_of_the_period_map(mach: str) -> None:
    """The Jacobian of the period map from the compiled kernel (the steps' Jacobians: powers of
    a mode's step matrix over a run of uncut steps, the switch time's derivative at a cut)
    against central differences of whole compiled periods, on impacting orbits (two settling
    periods from the linear guess, so every column switches contact modes)."""
    from shakerctl.solvers import march_jit
    from tests.impacting import impacting_batch

    _, _, model, omega, x0 = impacting_batch(CON if mach == "constant" else VAR, MEAS, 1)
    n = 256
    x, _, _, _ = march_jit.integrate(model, omega, x0, n, 2)
    scale = shooting.state_scale(model, omega)
    xe, _, _, _, jac = march_jit.period_jacobian(model, omega, x, n, 1e-6 * scale)
    ref, _, _, _ = march_jit.integrate(model, omega, x, n, 1)
    np.testing.assert_array_equal(xe, ref)  # the same steps as the plain period
    eps = 1e-7 * scale
    fd = np.empty_like(jac)
    for j in range(model.n_states):
        up, dn = x.copy(), x.copy()
        up[j] += eps[j]
        dn[j] -= eps[j]
        fd[:, :, j] = ((march_jit.integrate(model, omega, up, n, 1)[0]
                        - march_jit.integrate(model, omega, dn, n, 1)[0]) / (2 * eps[j])).T
    # in the state's units: column j scaled by its step, row i by its size
    rel = np.abs(jac - fd) * (scale.T[:, None, :] / scale.T[:, :, None])
    size = np.abs(fd) * (scale.T[:, None, :] / scale.T[:, :, None])
    assert np.max(rel) <= 1e-6 * float(np.max(size))  # measured: 2-3e-7 of it
