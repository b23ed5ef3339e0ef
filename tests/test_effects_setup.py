"""The test setup's effects: the housing on the hitch, the added blocks' effective mass, the
accelerometer's mount.

Their laws (elements of the network), their exact limits, and the diagnosis of a dataset that
hides one of them.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from shakerctl.effects import BlockMass, Bracket, Hitch, SupportStiffness
from shakerctl.effects.bracket import BRACKET_DAMPING_RATIO
from shakerctl.model.machine import Configuration
from shakerctl.model.network import GROUND, Dashpot, Spring, StructuralDamping, validate
from shakerctl.model.params import added_mass_lb_s2_in
from shakerctl.model.scenario import load_scenario
from shakerctl.solvers.steady import steady_states
from tests.closed_forms import lumped

SC = load_scenario()
MEAS = SC.measurement
CON = SC.constant.with_beam_damping_ratio(0.03)
VAR = SC.variable.with_beam_damping_ratio(0.03)
FREQ = np.array([325.0, 408.0, 535.0])


def _run(plant, damping, effect):  # type: ignore[no-untyped-def]
    return steady_states(plant, FREQ, damping, effect, MEAS)


def _housing(plant: Configuration, mass_lb_s2_in: float,
             keep_beam_damping: bool = False) -> Configuration:
    """``plant`` with the housing's mass set; ``keep_beam_damping``: the beam's damping
    coefficient kept (a dashpot of the structural damping's value at the original masses)
    instead of the ratio of critical (whose coefficient grows with the machine's mass)."""
    if not keep_beam_damping:
        bodies = tuple(dataclasses.replace(b, mass_lb_s2_in=mass_lb_s2_in)
                       if b.name == "housing" else b for b in plant.network.bodies)
        return plant.with_network(dataclasses.replace(plant.network, bodies=bodies))
    c_beam = lumped(plant).c_beam
    bodies = tuple(dataclasses.replace(b, mass_lb_s2_in=mass_lb_s2_in) if b.name == "housing"
                   else b for b in plant.network.bodies)
    elements = tuple(Dashpot(e.name, e.a, e.b, c_beam) if isinstance(e, StructuralDamping)
                     else e for e in plant.network.elements)
    return plant.with_network(dataclasses.replace(plant.network, bodies=bodies,
                                                  elements=elements))


def test_hitch_adds_a_spring_to_ground_and_mass_to_the_housing() -> None:
    net = CON.plant(52.0).network
    ext = validate(Hitch(400.0, 0.05).extend(net))
    spring = ext.elements[-1]
    assert spring == Spring("hitch", "housing", GROUND, 400.0)
    masses = {b.name: b.mass_lb_s2_in for b in ext.bodies}
    assert masses == pytest.approx({"housing": 0.268 + 0.05, "boom": 0.445})
    assert Hitch(0.0, 0.0).extend(net) == net


@pytest.mark.parametrize("machine", ["constant", "variable"])
def test_hitch_limits(machine: str) -> None:
    """``k_h = m_h = 0`` is the baseline exactly; a nearly rigid hitch holds the housing still:
    the constant machine's boom then moves by the whole throw (stroke ``2 R``), and the
    variable machine's is the model with the housing's mass made huge."""
    mach = CON if machine == "constant" else VAR
    plant = mach.plant(68.0, 35.0)
    c = None if machine == "constant" else 4.0
    base = _run(plant, c, None)
    off = _run(plant, c, Hitch(0.0, 0.0))
    np.testing.assert_allclose(off.stroke_pp_in, base.stroke_pp_in, rtol=1e-12)
    np.testing.assert_allclose(off.accel_0p_in_s2, base.accel_0p_in_s2, rtol=1e-12)
    rigid = _run(plant, c, Hitch(1e10, 0.0))
    if machine == "constant":
        np.testing.assert_allclose(rigid.stroke_pp_in, 2.0 * plant.crank_throw_in, rtol=1e-6)
    heavy = _run(_housing(plant, 1e8, keep_beam_damping=True), c, None)
    np.testing.assert_allclose(rigid.stroke_pp_in, heavy.stroke_pp_in, rtol=1e-5)
    # a soft hitch moves the response, and more so the stiffer it is
    soft, stiff = _run(plant, c, Hitch(50.0, 0.0)), _run(plant, c, Hitch(2000.0, 0.0))
    d_soft = np.abs(soft.stroke_pp_in - base.stroke_pp_in)
    d_stiff = np.abs(stiff.stroke_pp_in - base.stroke_pp_in)
    assert np.all(d_soft > 0) and np.all(d_stiff > d_soft)


def test_hitch_mass_alone_is_a_heavier_housing() -> None:
    plant = VAR.plant(68.0, 0.0)
    with_mass = _run(plant, 3.0, Hitch(0.0, 0.1))
    heavier = _run(_housing(plant, 0.268 + 0.1), 3.0, None)
    np.testing.assert_allclose(with_mass.stroke_pp_in, heavier.stroke_pp_in, rtol=1e-12)
    np.testing.assert_allclose(with_mass.accel_0p_in_s2, heavier.accel_0p_in_s2, rtol=1e-12)


@pytest.mark.parametrize("machine", ["constant", "variable"])
def test_block_mass_scales_the_blocks_only(machine: str) -> None:
    """``s W / g`` at the clamp: the model with the blocks' weight ``s W``; ``s = 1`` and a
    configuration without blocks are the baseline exactly."""
    mach = CON if machine == "constant" else VAR
    c = None if machine == "constant" else 4.0
    with_blocks, without = mach.plant(52.0, 35.0), mach.plant(52.0, 0.0)
    scaled = _run(with_blocks, c, BlockMass(0.7))
    # the same configuration with 0.7 x 35 lb of blocks (the structural damping follows the
    # mass, 2 zeta sqrt(K m), as in any network)
    ref = _run(mach.plant(52.0, 0.7 * 35.0), c, None)
    np.testing.assert_allclose(scaled.stroke_pp_in, ref.stroke_pp_in, rtol=1e-12)
    np.testing.assert_allclose(scaled.accel_0p_in_s2, ref.accel_0p_in_s2, rtol=1e-12)
    for plant, eff in ((with_blocks, BlockMass(1.0)), (without, BlockMass(0.5))):
        a, b = _run(plant, c, eff), _run(plant, c, None)
        np.testing.assert_allclose(a.stroke_pp_in, b.stroke_pp_in, rtol=1e-12)
    net = BlockMass(0.5).extend_configuration(with_blocks.network, 35.0)
    beam = next(b for b in net.bodies if b.name == net.beam)
    assert beam.mass_lb_s2_in == pytest.approx(
        with_blocks.network.bodies[-1].mass_lb_s2_in - 0.5 * added_mass_lb_s2_in(35.0))


def test_setup_effects_combine_with_others() -> None:
    """The new effects fill slots of their own: with the support spring they make a pair."""
    plant = CON.plant(52.0, 35.0)
    both = _run(plant, None, (Hitch(300.0, 0.02), SupportStiffness(10.0)))
    assert np.all(np.isfinite(both.stroke_pp_in))
    only = _run(plant, None, (Hitch(300.0, 0.02), SupportStiffness(0.0)))
    np.testing.assert_allclose(only.stroke_pp_in, _run(plant, None, Hitch(300.0, 0.02))
                               .stroke_pp_in, rtol=1e-12)


def test_bracket_is_a_second_order_mount_before_the_low_pass() -> None:
    """A linear model's reading is one harmonic: the mount's transmissibility times the
    low-pass times the beam's acceleration; the stroke is the beam's.  An infinite
    ``bracket_hz`` is the baseline exactly."""
    plant = CON.plant(52.0, 0.0)
    base = _run(plant, None, None)
    off = _run(plant, None, Bracket(math.inf))
    np.testing.assert_array_equal(off.accel_0p_in_s2, base.accel_0p_in_s2)
    br = _run(plant, None, Bracket(15.0))
    np.testing.assert_allclose(br.stroke_pp_in, base.stroke_pp_in, rtol=1e-12)
    f = FREQ / 60.0
    s = 2j * math.pi * f
    wb, z = 2 * math.pi * 15.0, BRACKET_DAMPING_RATIO
    t = np.abs((wb**2 + 2 * z * wb * s) / (s**2 + 2 * z * wb * s + wb**2))
    np.testing.assert_allclose(br.accel_0p_in_s2, base.accel_0p_in_s2 * t, rtol=1e-5)
    # below the resonance the reading grows with the frequency, unlike a gain
    ratio = br.accel_0p_in_s2 / base.accel_0p_in_s2
    assert np.all(np.diff(ratio) > 0) and ratio[0] > 1.0


@pytest.mark.slow
def test_generator_reads_the_bracket_as_the_solver_does() -> None:
    """The test-data generator's brute force integrates the mount as two more states: its
    readings agree with the exact steady state."""
    from tests import references

    plant = CON.plant(52.0, 0.0)
    freq = FREQ[[0, 2]]
    # the generator's brute force of these inputs, stored per content (tests/references.py)
    s, a = references.bruteforce_batch("generator-bracket", [plant, plant], freq, None,
                                       Bracket(15.0), MEAS)
    ref = steady_states([plant, plant], freq, None, Bracket(15.0), MEAS)
    np.testing.assert_allclose(s, ref.stroke_pp_in, rtol=2e-3)
    np.testing.assert_allclose(a, ref.accel_0p_in_s2, rtol=2e-3)


@pytest.mark.slow
def test_bruteforce_reads_the_bracket_as_the_solver_does() -> None:
    """The project's time-domain brute force (:func:`simulate_bruteforce`) integrates the
    mount as two more states: its reading agrees with the exact steady state, which the
    mount changes far beyond the tolerance."""
    from shakerctl.solvers.steady import simulate_bruteforce

    plant = CON.plant(52.0, 0.0)
    f = float(FREQ[2])
    r = simulate_bruteforce(plant, f, None, Bracket(15.0), MEAS)
    ref = steady_states(plant, np.array([f]), None, Bracket(15.0), MEAS)
    base = steady_states(plant, np.array([f]), None, None, MEAS)
    assert r.stroke_pp_in == pytest.approx(float(ref.stroke_pp_in[0]), rel=2e-3)
    assert r.accel_0p_in_s2 == pytest.approx(float(ref.accel_0p_in_s2[0]), rel=2e-3)
    assert float(ref.accel_0p_in_s2[0]) > 1.2 * float(base.accel_0p_in_s2[0])
