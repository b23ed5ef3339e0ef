"""The effects catalogue: parameters, force laws, and exact reduction to the baseline."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shakerctl.effects import (
    EFFECTS,
    Clearance,
    CoulombFriction,
    FluidCompliance,
    OrificeQuadratic,
    RodKinematics,
    effects_for,
)
from shakerctl.effects.clearance import contact_damping, link_force
from shakerctl.effects.rod_kinematics import rod_crank
from shakerctl.model import linear
from shakerctl.model.scenario import load_scenario
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.solvers.steady import steady_state, steady_states

SC = load_scenario()
MEAS = SC.measurement
CON = SC.constant.with_beam_damping_ratio(0.03)
VAR = SC.variable.with_beam_damping_ratio(0.03)
FREQ = np.array([325.0, 408.0, 457.0, 498.0, 535.0])


def baseline(plant, freq, damping):
    w = cpm_to_rad_s(freq)
    h = linear.plant_frf(plant, w, damping)
    stroke = linear.stroke_pp_in(h, plant.crank_throw_in)
    raw = linear.accel_0p_in_s2(h, w, plant.crank_throw_in)
    f = np.asarray(freq) / 60.0
    wf = 2 * math.pi * MEAS.accel_lowpass_hz
    s = 2j * math.pi * f
    lp = np.abs(wf**2 / (s**2 + 2 * MEAS.accel_lowpass_damping_ratio * wf * s + wf**2))
    return stroke, raw * lp, raw


def test_registry_names_machines_params():
    assert set(EFFECTS) == {"clearance", "rod_kinematics", "coulomb_friction",
                            "orifice_quadratic", "fluid_compliance", "support_stiffness",
                            "crank_throw", "hitch", "block_mass", "bracket"}
    # a damper law needs the valve dashpot; the others act on elements every machine has
    assert {c.name for c in effects_for(CON.plant(38.0).network)} == {
        "clearance", "rod_kinematics", "support_stiffness", "crank_throw", "hitch",
        "block_mass", "bracket"}
    assert len(effects_for(VAR.plant(68.0).network)) == 10
    names = {"clearance": ["gap_in", "contact_stiffness_lb_in"],
             "rod_kinematics": ["rod_length_in"], "coulomb_friction": ["friction_lb"],
             "orifice_quadratic": [], "fluid_compliance": ["hydraulic_stiffness_lb_in"],
             "support_stiffness": ["support_stiffness_lb_in"], "crank_throw": ["throw_scale"],
             "hitch": ["hitch_stiffness_lb_in", "hitch_mass_lb_s2_in"],
             "block_mass": ["block_mass_scale"], "bracket": ["bracket_hz"]}
    for name, cls in EFFECTS.items():
        eff = cls.default()
        assert list(eff.params()) == names[name]
        assert cls.from_params(eff.params()) == eff
        assert [p.name for p in cls.parameters] == names[name]
        for p in cls.parameters:
            lo, hi = p.interest
            assert p.min < lo < p.value < hi < p.max
            assert p.stderr is None and p.group is None
        assert cls.damping_meaning


def test_clearance_dead_zone_law():
    d = np.array([-0.1, -0.03, -0.02, 0.0, 0.02, 0.03, 0.1])
    f = link_force(d, 0.0, 0.05, 1e4, 0.0)
    np.testing.assert_allclose(f, [-750.0, -50.0, 0.0, 0.0, 0.0, 50.0, 750.0])
    # damping acts only in contact
    f = link_force(d, 2.0, 0.05, 1e4, 3.0)
    np.testing.assert_allclose(f, [-744.0, -44.0, 0.0, 0.0, 0.0, 56.0, 756.0])
    m1, m2 = 0.268, 0.445
    assert contact_damping(4e4, m1 * m2 / (m1 + m2)) == pytest.approx(
        2 * 0.05 * math.sqrt(4e4 * m1 * m2 / (m1 + m2)))


def test_rod_kinematics_formula_and_limit():
    ph = np.linspace(0, 2 * math.pi, 721)
    r, length = 2.0, 6.0
    u, du, d2u = rod_crank(ph, r, length)
    np.testing.assert_allclose(u, r * np.sin(ph) + np.sqrt(length**2 - r**2 * np.cos(ph)**2)
                               - length)
    dph = ph[1] - ph[0]
    np.testing.assert_allclose(np.gradient(u, dph)[2:-2], du[2:-2], atol=2e-4)
    np.testing.assert_allclose(np.gradient(du, dph)[2:-2], d2u[2:-2], atol=2e-4)
    assert np.ptp(u) == pytest.approx(2 * r, rel=1e-6)
    u_inf, _, _ = rod_crank(ph, r, math.inf)
    np.testing.assert_allclose(u_inf, r * np.sin(ph))
    u_long, _, _ = rod_crank(ph, r, 1e6)
    np.testing.assert_allclose(u_long, r * np.sin(ph), atol=1e-5)
    with pytest.raises(ValueError):
        rod_crank(ph, r, 1.5)


def test_damper_laws():
    v = np.array([-50.0, -1.0, 0.0, 1.0, 50.0])
    cf = CoulombFriction(60.0)
    np.testing.assert_allclose(cf.damper_force(v, 2.0), 2.0 * v + 60.0 * np.tanh(v / 0.05))
    oq = OrificeQuadratic()
    np.testing.assert_allclose(oq.damper_force(v, 0.1), 0.1 * v * np.abs(v))
    c2 = oq.c2_for(5.0, 40.0)
    assert oq.equivalent_viscous(40.0, c2) == pytest.approx(5.0)
    fc = FluidCompliance(2000.0)
    z = fc.impedance(50.0, 4.0)
    assert z == pytest.approx(4.0 * 2000.0 / (2000.0 + 200j))
    assert FluidCompliance(math.inf).impedance(50.0, 4.0) == pytest.approx(4.0)


@pytest.mark.parametrize("effect", [None, Clearance(0.0, math.inf), RodKinematics(math.inf),
                                    CoulombFriction(0.0), FluidCompliance(math.inf)])
@pytest.mark.parametrize("machine", ["constant", "variable"])
def test_switched_off_is_exactly_the_baseline(effect, machine):
    mach = CON if machine == "constant" else VAR
    if effect is not None and not effect.applies_to(mach.plant(68.0).network):
        pytest.skip("effect does not apply")
    plant = mach.plant(68.0, 35.0)
    damping = None if machine == "constant" else 4.0
    r = steady_states(plant, FREQ, damping, effect, MEAS)
    stroke, accel, raw = baseline(plant, FREQ, damping)
    np.testing.assert_allclose(r.stroke_pp_in, stroke, rtol=1e-5)
    np.testing.assert_allclose(r.accel_0p_in_s2, accel, rtol=1e-5)
    np.testing.assert_allclose(r.accel_0p_raw_in_s2, raw, rtol=1e-5)
    assert set(r.method) == {"frequency-domain"}


@pytest.mark.parametrize("effect,rtol", [
    (Clearance(0.0, 1e7), 3e-3),          # gap closed, contact nearly rigid (shooting path)
    (RodKinematics(2e4), 1e-4),           # very long rod
    (CoulombFriction(1e-6), 1e-4),        # negligible friction (shooting path, RK4 error)
    (FluidCompliance(1e8), 1e-4),         # nearly rigid oil
])
@pytest.mark.parametrize("machine", ["constant", "variable"])
def test_effect_limit_approaches_the_baseline(effect, rtol, machine):
    mach = CON if machine == "constant" else VAR
    if not effect.applies_to(mach.plant(68.0).network):
        pytest.skip("effect does not apply")
    plant = mach.plant(52.0 if machine == "constant" else 68.0, 0.0)
    damping = None if machine == "constant" else 3.0
    freq = FREQ[[0, 2, 4]]
    r = steady_states(plant, freq, damping, effect, MEAS)
    stroke, accel, _ = baseline(plant, freq, damping)
    np.testing.assert_allclose(r.stroke_pp_in, stroke, rtol=rtol)
    np.testing.assert_allclose(r.accel_0p_in_s2, accel, rtol=rtol)


def test_orifice_describing_function_limit():
    """``c2 v|v|`` behaves like its describing-function viscous equivalent ``8 c2 V/(3 pi)``:
    for a damper that barely moves (closed valve) the stroke is the rigid boom's."""
    plant = VAR.plant(68.0, 0.0)
    freq = FREQ[[0, 4]]
    lin = steady_states(plant, freq, 4.0, None, MEAS)
    c2 = OrificeQuadratic.c2_for(4.0, lin.v_rel_amp_in_s)
    quad = steady_states(plant, freq, c2, OrificeQuadratic(), MEAS)
    np.testing.assert_allclose(quad.stroke_pp_in, lin.stroke_pp_in, rtol=0.05)
    stiff = steady_states(plant, freq, 1e3, OrificeQuadratic(), MEAS)
    rigid = steady_states(plant, freq, 1e7, None, MEAS)
    np.testing.assert_allclose(stiff.stroke_pp_in, rigid.stroke_pp_in, rtol=2e-3)


def test_effect_on_wrong_machine_is_rejected():
    with pytest.raises(ValueError, match="acts on a valve dashpot and this machine has none"):
        steady_state(CON.plant(38.0), 325.0, None, CoulombFriction(50.0), MEAS)
    with pytest.raises(ValueError, match="both act on the damper element"):
        steady_state(VAR.plant(68.0), 325.0, 2.0,
                     (CoulombFriction(50.0), FluidCompliance(1e3)), MEAS)


def test_combined_effects():
    """Two effects in different slots combine; an effect at its limit leaves the other's."""
    plant = VAR.plant(68.0, 0.0)
    freq = FREQ[[0, 3]]
    clr = Clearance(0.02, 5e4)
    alone = steady_states(plant, freq, 3.0, clr, MEAS)
    with_inf_rod = steady_states(plant, freq, 3.0, (clr, RodKinematics(math.inf)), MEAS)
    np.testing.assert_allclose(with_inf_rod.stroke_pp_in, alone.stroke_pp_in, rtol=1e-9)
    both = steady_states(plant, freq, 3.0, (clr, RodKinematics(6.0)), MEAS)
    assert np.all(both.accel_0p_in_s2 > alone.accel_0p_in_s2)
    fr = steady_states(plant, freq, 3.0, (clr, CoulombFriction(60.0)), MEAS)
    assert np.all(np.isfinite(fr.stroke_pp_in))
