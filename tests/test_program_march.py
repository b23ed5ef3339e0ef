"""The compiled march under a valve program and a speed program against python-control.

:mod:`shakerctl.solvers.program_march` integrates the schedules, the run-up and the loop's
settling for models linear within each contact mode; python-control's LSODA through
:func:`shakerctl.solvers.timedomain.extended_system` integrates every model and is the
reference here (stored per content, :mod:`tests.references`: tight tolerances take seconds).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shakerctl.analyses.schedule.envelope import damping_and_slope
from shakerctl.analyses.schedule.extended import coefficient_table
from shakerctl.analyses.schedule.realisation import lpv_realisation
from shakerctl.effects import Clearance, CoulombFriction, FluidCompliance, OrificeQuadratic
from shakerctl.model.scenario import MeasurementModel, load_scenario
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.solvers import program_march
from shakerctl.solvers.build import build_model
from shakerctl.solvers.dynamics import rhs
from shakerctl.solvers.integrators import simulate_model
from shakerctl.solvers.steady import linear_guess
from shakerctl.solvers.timedomain import (
    Drive,
    SpeedRamp,
    extended_system,
    lpv_system,
    revolution_pp,
    simulate,
)
from tests.references import stored

SC = load_scenario()
VAR = SC.variable
PLANT = VAR.plant(68.0, 0.0)
SAMPLES = 128


def _batch(effect: object, theta0: list[float], omega: float) -> tuple[object, object, np.ndarray]:
    c0 = damping_and_slope(np.asarray(theta0), VAR.valve)[0]
    model = build_model([PLANT] * len(theta0), c0, effect)
    real = lpv_realisation(PLANT.network, PLANT.assembly())
    table = coefficient_table(model, real, VAR.valve, np.array([omega]), 9001)
    guess = linear_guess(model, np.full(len(theta0), omega), MeasurementModel())
    return model, table, np.asarray(guess["state0"], float).ravel()


def _lsoda_reference(name: str, effect: object, crank: SpeedRamp, drive: Drive,
                     t_eval: np.ndarray, pre_roll_s: float, from_rest: bool) -> np.ndarray:
    """The beams of both members at ``t_eval`` by LSODA at rtol 1e-10 (stored), from the
    linear steady state at the first angles or from rest."""
    model, table, x0 = _batch(effect, [float(r[0]) for r in drive.valve_deg],
                              max(crank.from_rad_s, 1e-3))
    if from_rest:
        x0 = np.zeros_like(x0)

    def compute() -> dict[str, object]:
        res = simulate(extended_system(model, table), drive, x0, t_eval, method="LSODA",
                       rtol=1e-10, atol=1e-12, pre_roll_s=pre_roll_s)
        return {"x_beam_in": res.outputs.tolist()}

    inputs = {"function": "program-march-reference", "plant": PLANT, "effect": effect,
              "crank": crank, "knots": drive.t_knots_s.tolist(),
              "valve_deg": np.asarray(drive.valve_deg).tolist(), "t_eval": t_eval.tolist(),
              "pre_roll_s": pre_roll_s, "from_rest": from_rest}
    return np.asarray(stored(name, inputs, compute)["x_beam_in"])


@pytest.mark.slow
def test_march_equals_lsoda_through_impacts_under_a_valve_program() -> None:
    """A clearance in the crank link that closes every revolution (gap 0.01 in, 1e5 lb/in),
    two valve programs (a ramp 20 -> 45 deg and a hold) over 1.5 s at 408 cpm after a
    pre-roll: the march's beam within 2e-7 in of LSODA at rtol 1e-10, its gauge readings
    within 1e-6 relative.  Measured: 1.0e-8 in and 1.4e-8 (LSODA at rtol 1e-7, the
    tolerance the schedules used, is off by 1.5e-7 relative)."""
    om = float(cpm_to_rad_s(408.0))
    period = 2.0 * math.pi / om
    n_rev = int(1.5 / period)
    t_eval = np.linspace(0.0, n_rev * period, n_rev * SAMPLES + 1)
    knots = np.linspace(0.0, 1.5, 7)
    drive = Drive(SpeedRamp.constant(om), knots,
                  np.stack([np.linspace(20.0, 45.0, 7), np.full(7, 30.0)]))
    eff = Clearance(0.01, 1e5)
    crank = SpeedRamp.constant(om)
    ref = _lsoda_reference("program-march-valve", eff, crank, drive, t_eval, 0.5, False)
    model, table, x0 = _batch(eff, [20.0, 30.0], om)
    assert program_march.supported(model, table, drive.crank)
    res = simulate_model(model, table, drive, x0, t_eval, pre_roll_s=0.5)
    got = res.outputs
    assert np.max(np.abs(got - ref)) <= 2e-7
    for i in range(2):
        pp, pp_ref = revolution_pp(got[i], SAMPLES), revolution_pp(ref[i], SAMPLES)
        np.testing.assert_allclose(pp, pp_ref, rtol=1e-6)
    # the contacts are real: the link closes on both sides
    d = res.states[model.layout.link * 2] - PLANT.network.crank_throw_in * np.sin(om * t_eval)
    assert d.max() > 0.005 and d.min() < -0.005


@pytest.mark.slow
def test_march_equals_lsoda_on_a_speed_ramp() -> None:
    """A run-up 200 -> 450 cpm in 1.2 s, then held 0.3 s, with the impacting link and a
    closing valve, from rest: the speed program's phase and ``u'' = -R w^2 sin + R w' cos``
    are the simulator's.  Measured: beam within 6.4e-8 in of LSODA at rtol 1e-10 (largest
    displacement 0.37 in)."""
    crank = SpeedRamp(float(cpm_to_rad_s(200.0)), float(cpm_to_rad_s(450.0)), 1.2, 0.3)
    t_eval = np.linspace(0.0, 1.5, 1501)
    knots = np.array([0.0, 0.5, 1.5])
    drive = Drive(crank, knots, np.array([[40.0, 25.0, 10.0], [40.0, 40.0, 40.0]]))
    eff = Clearance(0.01, 1e5)
    ref = _lsoda_reference("program-march-ramp", eff, crank, drive, t_eval, 0.0, True)
    model, table, _ = _batch(eff, [40.0, 40.0], crank.from_rad_s)
    x0 = np.zeros(model.n_states * 2)
    got = simulate_model(model, table, drive, x0, t_eval).outputs
    assert np.max(np.abs(got - ref)) <= 2e-7


def test_march_of_the_linear_network_equals_its_lpv_realisation() -> None:
    """No effect: the march and the network's LPV realisation (python-control, RK45 at rtol
    1e-10) agree to 1e-8 in over 0.6 s of a valve ramp 10 -> 60 deg at 535 cpm, from
    the periodic steady state at 10 deg (each realisation's own states)."""
    from shakerctl.analyses.schedule.simulate import equations, steady_start

    om = float(cpm_to_rad_s(535.0))
    model, table, x0 = _batch(None, [10.0], om)
    real = lpv_realisation(PLANT.network, PLANT.assembly())
    t_eval = np.linspace(0.0, 0.6, 601)
    drive = Drive(SpeedRamp.constant(om), np.array([0.0, 0.6]), np.array([[10.0, 60.0]]))
    lpv_table = type(table).of(np.linspace(0.0, VAR.valve.max_deg, 9001),
                               real.parameter(table.values[0]))
    z0 = steady_start(real, float(damping_and_slope(10.0, VAR.valve)[0]), om)
    ref = simulate(lpv_system(equations(real), lpv_table), drive, z0, t_eval, method="RK45",
                   rtol=1e-10, atol=1e-12).outputs[0]
    got = simulate_model(model, table, drive, x0, t_eval).outputs[0]
    assert np.max(np.abs(got - ref)) <= 1e-8
    assert np.max(np.abs(got)) > 0.1


@pytest.mark.parametrize("effect", [FluidCompliance(800.0), CoulombFriction(40.0),
                                    OrificeQuadratic()])
def test_laws_not_affine_in_the_coefficient_take_python_control(effect: object) -> None:
    """The oil spring's relaxation ``k_h / C``, seal friction and the turbulent orifice are
    not linear within a contact mode or not affine in the valve coefficient: no march."""
    om = float(cpm_to_rad_s(408.0))
    model, table, _ = _batch(effect, [30.0], om)
    assert not program_march.supported(model, table, SpeedRamp.constant(om))


@settings(max_examples=25, deadline=None)
@given(c=st.floats(0.05, 60.0), mode=st.sampled_from([-1, 0, 1]),
       seed=st.integers(0, 2**31 - 1))
def test_affine_tables_are_the_equations(c: float, mode: int, seed: int) -> None:
    """The mode tables ``(A0 + c A1) x + (G0 + c G1) [u, u', u'', 1]`` are :func:`rhs` at
    any state, crank values and coefficient, to rounding."""
    model, _, _ = _batch(Clearance(0.02, 5e4), [30.0], 40.0)
    tabs = program_march.affine_tables(model)
    assert tabs is not None
    a0, a1, g0, g1 = (t[0, mode + 1] for t in tabs)
    rng = np.random.default_rng(seed)
    x = rng.normal(size=model.n_states)
    cu = np.append(rng.normal(size=3), 1.0)
    want = rhs(model.with_coefficient(c), np.zeros(1), x[:, None], np.ones(1),
               np.full(1, mode, np.int8), (cu[:1], cu[1:2], cu[2:3]))[0][:, 0]
    got = (a0 + c * a1) @ x + (g0 + c * g1) @ cu
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))


@pytest.mark.parametrize("maxwell", [False, True], ids=["viscous", "oil-spring"])
def test_lpv_integrator_equals_the_python_control_realisation(maxwell: bool) -> None:
    """The realisation the linear schedules, run-ups and loops verify on, marched
    (:func:`lpv_integrator`) and as a python-control system (RK45 at rtol 1e-10), under a
    coast-down 500 -> 300 cpm with the valve opening, two members: the same beams to 1e-8 in.
    With the oil spring the parameter is the inverse coefficient ``1 / C``.  Measured:
    6.8e-10 in (viscous), 6.9e-11 in (oil spring)."""
    from shakerctl.analyses.schedule.maxwell import maxwell_realisation
    from shakerctl.analyses.schedule.simulate import equations, steady_start, valve_table
    from shakerctl.solvers.integrators import lpv_integrator

    net, asm = PLANT.network, PLANT.assembly()
    real = maxwell_realisation(net, asm, 800.0) if maxwell else lpv_realisation(net, asm)
    crank = SpeedRamp(float(cpm_to_rad_s(500.0)), float(cpm_to_rad_s(300.0)), 0.8, 0.2)
    t_eval = np.linspace(0.0, 1.0, 801)
    drive = Drive(crank, np.array([0.0, 0.4, 1.0]),
                  np.array([[15.0, 40.0, 60.0], [50.0, 50.0, 20.0]]))
    table = valve_table(real, VAR.valve)
    x0 = np.stack([steady_start(real, float(damping_and_slope(a, VAR.valve)[0]),
                                crank.from_rad_s) for a in (15.0, 50.0)], axis=1).reshape(-1)
    got = lpv_integrator(equations(real), table, 2)(drive, x0, t_eval).outputs
    ref = simulate(lpv_system(equations(real), table, 2), drive, x0, t_eval, method="RK45",
                   rtol=1e-10, atol=1e-12).outputs
    assert np.max(np.abs(got - ref)) <= 1e-8
    assert np.min(np.ptp(ref, axis=1)) > 0.1
