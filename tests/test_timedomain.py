"""The time-domain simulator (:mod:`shakerctl.solvers.timedomain`): the crank program, and a
batch integrated as one system agrees with its members integrated one at a time."""

from __future__ import annotations

import numpy as np
import pytest

from shakerctl.analyses.schedule.realisation import configuration, lpv_realisation
from shakerctl.analyses.schedule.simulate import simulate_linear, simulate_linear_batch
from shakerctl.model.scenario import load_scenario
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.solvers.body_force import BodyForce
from shakerctl.solvers.build import build_model
from shakerctl.solvers.timedomain import Drive, SpeedRamp, extended_system, simulate

SC = load_scenario()
VALVE = SC.variable.valve


def test_crank_program_scalar_and_array_forms_agree() -> None:
    crank = SpeedRamp(10.0, 40.0, 2.0, 1.0)
    for t in (0.3, 1.999, 2.0, 2.7):
        phi, w, acc = crank.at(t)
        assert phi == pytest.approx(float(crank.phase(t)), rel=1e-14)
        assert w == pytest.approx(float(crank.speed(t)), rel=1e-14)
        assert acc == crank.accel(t)
    assert crank.at(-0.5) == (-5.0, 10.0, 0.0)  # up to t = 0 at the first speed
    assert crank.at(0.0) == (0.0, 10.0, 0.0)
    assert SpeedRamp.constant(3.0).at(2.0) == (6.0, 3.0, 0.0)


def test_batch_of_schedules_is_its_members() -> None:
    real = lpv_realisation(*configuration(SC.variable, 68.0, 0.0))
    om = float(cpm_to_rad_s(408.0))
    t = np.linspace(0.0, 1.5, 31)
    programs = [np.linspace(10.0, VALVE.closed_deg, 31), np.full(31, 40.0)]
    batch = simulate_linear_batch(real, VALVE, om, t, programs)
    for prog, sim in zip(programs, batch, strict=True):
        one = simulate_linear(real, VALVE, om, t, prog)
        np.testing.assert_allclose(sim.pp_in, one.pp_in, rtol=1e-6)


def test_extended_batch_at_own_speeds_is_its_members() -> None:
    """A batch of points at their own crank speeds, with the measurement low-pass (the
    brute-force route), equals each point integrated alone."""
    plant = SC.variable.plant(68.0, 0.0)
    speeds = [float(cpm_to_rad_s(f)) for f in (408.0, 535.0)]
    cranks = tuple(SpeedRamp.constant(w) for w in speeds)
    t = np.linspace(0.0, 0.05, 101)
    batch = extended_system(build_model([plant, plant], np.array([2.0, 4.0]), None), None,
                            SC.measurement, cranks)
    assert batch.ninputs == 0 and batch.noutputs == 10
    res = simulate(batch, Drive(cranks), np.zeros(batch.nstates), t, method="LSODA",
                   rtol=1e-8, atol=1e-10)
    for i, (w, c) in enumerate(zip(speeds, (2.0, 4.0), strict=True)):
        one = extended_system(build_model([plant], np.array([c]), None), None, SC.measurement)
        r1 = simulate(one, Drive(SpeedRamp.constant(w)), np.zeros(one.nstates), t,
                      method="LSODA", rtol=1e-8, atol=1e-10)
        for k in range(5):  # x_beam, a_beam, a_beam_filtered, u, v_rel
            want = r1.outputs[k]
            np.testing.assert_allclose(res.outputs[2 * k + i], want,
                                       atol=1e-5 * max(float(np.abs(want).max()), 1e-12))


def test_a_force_on_the_beam_closed_by_interconnect_is_a_stiffer_beam() -> None:
    """A force input on the beam's body (:class:`BodyForce`), closed around the machine by
    ``control.interconnect`` as a spring ``-dk x_beam``, is the machine with its beam spring
    stiffer by ``dk``."""
    import control

    dk, spring = 20.0, 68.0
    speeds = [float(cpm_to_rad_s(f)) for f in (408.0, 535.0)]
    cranks = tuple(SpeedRamp.constant(w) for w in speeds)
    plants = [SC.variable.plant(spring, 0.0), SC.variable.plant(spring, 10.0)]
    damping = np.array([2.0, 4.0])
    model = build_model(plants, damping, None)
    force = BodyForce.on(model, plants)
    machine = extended_system(model, None, SC.measurement, cranks, force_on=force)
    assert machine.input_labels == ["f_rod[0]", "f_rod[1]"]
    beam = control.nlsys(None, lambda t, x, u, params: -dk * np.asarray(u),
                         inputs=["x_beam[0]", "x_beam[1]"], outputs=machine.input_labels)
    closed = control.interconnect([machine, beam], inputs=[],
                                  outputs=list(machine.output_labels))
    stiffer = extended_system(build_model([SC.variable.plant(spring + dk, 0.0),
                                           SC.variable.plant(spring + dk, 10.0)], damping, None),
                              None, SC.measurement, cranks)
    t = np.linspace(0.0, 0.05, 101)
    got, want = (simulate(s, Drive(cranks), np.zeros(s.nstates), t, method="LSODA", rtol=1e-8,
                          atol=1e-10).outputs for s in (closed, stiffer))
    for row in range(want.shape[0]):
        np.testing.assert_allclose(got[row], want[row],
                                   atol=1e-5 * max(float(np.abs(want[row]).max()), 1e-12))
