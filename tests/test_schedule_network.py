"""The valve schedule on any machine of a scenario with a valve dashpot, from its network.

The network's realisation (:mod:`shakerctl.analyses.schedule.realisation`) against the
thesis's closed forms (Kramer (1967), Eq. 10 and 14-15, ``tests.closed_forms``), the
network's own frequency response, python-control's ``forced_response`` and ``solve_ivp`` of
the second-order equations; the Maxwell realisation against ``Z = C k_h / (k_h + jwC)``; and
the schedule on the example scenarios (a housing on a hitch, the cylinder at the housing).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

from shakerctl.analyses.schedule import schedule
from shakerctl.analyses.schedule.envelope import LpvEnvelope, steady_map
from shakerctl.analyses.schedule.maxwell import maxwell_realisation, planning_model
from shakerctl.analyses.schedule.realisation import (
    Realisation,
    configuration,
    lpv_realisation,
    valved_machine,
)
from shakerctl.analyses.schedule.simulate import angle_path, simulate_linear
from shakerctl.cli.app import app
from shakerctl.effects import FluidCompliance
from shakerctl.errors import InputError
from shakerctl.model.assembly import Assembly, body_polynomials
from shakerctl.model.scenario import load_scenario
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.model.valve import damping_lb_s_in
from tests.closed_forms import frf_variable, lumped

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "scenarios" / "examples"
SC = load_scenario()
HITCH = load_scenario(EXAMPLES / "hitch_mount.toml")
CYL = load_scenario(EXAMPLES / "cylinder_at_housing.toml")
#: (scenario, machine): the thesis's variable machine and the examples' networks
MACHINES = [(SC, "variable"), (HITCH, "hitch"), (CYL, "cylinder_at_housing")]
IDS = [m for _, m in MACHINES]
C_GRID = np.array([0.82, 1.5, 3.0, 8.0, 28.0, 300.0])  # lb-s/in, open to closed valve
runner = CliRunner()


def _real(sc, name: str, weight: float = 0.0) -> tuple[Realisation, Assembly, str]:  # noqa: ANN001
    net, asm = configuration(sc.machine(name), 68.0, weight)
    return lpv_realisation(net, asm), asm, net.beam


def _steady_beam(real: Realisation, omega: float, c: np.ndarray) -> np.ndarray:
    env = LpvEnvelope(real, omega)
    return env.beam(env.steady(c)) / real.crank_throw_in


def _z_frf(asm: Assembly, beam: str, omega: float, z: np.ndarray) -> np.ndarray:
    """The beam's response with the valve's coefficient a complex impedance ``z`` (``C`` and
    ``F1`` are affine in it): ``(K + jw C(z) - w^2 M) q = F0 + jw F1(z) - w^2 F2``."""
    s = 1j * omega
    out = []
    for zz in np.atleast_1d(z):
        a = asm.k + s * (asm.c + zz * asm.c_valve) + s * s * asm.m
        f = asm.f0 + s * (asm.f1 + zz * asm.f1_valve) + s * s * asm.f2
        q = np.linalg.solve(a, f)
        i = asm.index(beam)
        out.append(asm.t[i] @ q + asm.e[i])
    return np.asarray(out)


# --- the realisation ---------------------------------------------------------------------------

@pytest.mark.parametrize("weight", [0.0, 35.0])
def test_realisation_frf_is_the_closed_form(weight: float) -> None:
    real, _, _ = _real(SC, "variable", weight)
    p = SC.variable.plant(68.0, weight)
    for cpm in (200.0, 325.0, 408.0, 457.0, 535.0, 900.0):
        om = float(cpm_to_rad_s(cpm))
        lp = lumped(p)
        want = frf_variable(om, lp.m1, lp.m2, lp.m3, p.k, C_GRID, lp.c_beam)
        np.testing.assert_allclose(_steady_beam(real, om, C_GRID), want, rtol=1e-10)


@pytest.mark.parametrize("sc,name", MACHINES, ids=IDS)
def test_envelope_steady_state_is_the_network_frf(sc, name: str) -> None:  # noqa: ANN001
    real, asm, beam = _real(sc, name, 35.0)
    resp = body_polynomials(asm, beam)
    for cpm in (325.0, 408.0, 535.0):
        om = float(cpm_to_rad_s(cpm))
        np.testing.assert_allclose(_steady_beam(real, om, C_GRID), resp(om, C_GRID),
                                   rtol=1e-9)
        valve = sc.machine(name).valve
        g, pp = steady_map(resp, asm.crank_throw_in, valve, om, n=41)
        env = LpvEnvelope(real, om)
        np.testing.assert_allclose(pp, env.steady_pp_in(damping_lb_s_in(g, valve)), rtol=1e-9)


@pytest.mark.parametrize("sc,name,states", [(SC, "variable", 3), (HITCH, "hitch", 4),
                                            (CYL, "cylinder_at_housing", 3)], ids=IDS)
def test_free_drift_is_dropped(sc, name: str, states: int) -> None:  # noqa: ANN001
    """A body with no spring to ground (the housing, or housing and slide) drifts freely: its
    position state is dropped, no pole at s = 0 is left, and every pole is damped."""
    real, asm, _ = _real(sc, name)
    assert real.n_states == states
    assert real.n_positions == states - asm.n
    for c in C_GRID:
        ev = np.linalg.eigvals(real.matrices(np.asarray(c))[0])
        assert np.all(ev.real < -1e-6)


# --- the time-domain simulation ------------------------------------------------------------

def _second_order_ss(asm: Assembly, c: float) -> control.StateSpace:
    """``[q, q']`` of ``M q'' + C q' + K q = F0 u + F1 u' + F2 u''``, inputs ``u, u', u''``."""
    cc, f1 = asm.damping(c)
    minv = np.linalg.inv(asm.m)
    n = asm.n
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ asm.k, -minv @ cc]])
    b = np.vstack([np.zeros((n, 3)), minv @ np.column_stack([asm.f0, f1, asm.f2])])
    return control.ss(a, b, np.eye(2 * n), np.zeros((2 * n, 3)))


@pytest.mark.parametrize("sc,name", MACHINES, ids=IDS)
def test_constant_valve_simulation_is_forced_response(sc, name: str) -> None:  # noqa: ANN001
    real, asm, beam = _real(sc, name)
    valve = sc.machine(name).valve
    om = float(cpm_to_rad_s(408.0))
    t = np.arange(0, 9) * (np.pi / om)
    theta = np.full(t.size, 55.0)
    sim = simulate_linear(real, valve, om, t, theta)
    c = float(damping_lb_s_in(55.0, valve))
    r = real.crank_throw_in
    x0 = np.imag(LpvEnvelope(real, om).steady(np.asarray(c)))
    q0, qd0 = real.coordinates(x0, np.asarray(0.0), np.asarray(r * om))
    # the inputs are held linear between samples: a grid 16 times finer than the simulation's
    tt = np.linspace(0.0, sim.t_s[-1], 16 * (sim.t_s.size - 1) + 1)
    u = np.vstack([r * np.sin(om * tt), r * om * np.cos(om * tt), -r * om**2 * np.sin(om * tt)])
    resp = control.forced_response(_second_order_ss(asm, c), tt, u, X0=np.r_[q0, qd0])
    i = asm.index(beam)
    want = (asm.t[i] @ np.asarray(resp.states)[:asm.n] + asm.e[i] * u[0])[::16]
    np.testing.assert_allclose(sim.x_beam_in, want, atol=2e-5 * np.abs(want).max())
    # started in the periodic steady state: every revolution's stroke is the steady one
    np.testing.assert_allclose(sim.pp_in, LpvEnvelope(real, om).steady_pp_in(c), rtol=2e-3)


@pytest.mark.slow
@pytest.mark.parametrize("sc,name", MACHINES, ids=IDS)
def test_slowly_moving_valve_simulation_is_the_second_order_equations(sc, name: str  # noqa: ANN001
                                                                      ) -> None:
    real, asm, beam = _real(sc, name, 35.0)
    valve = sc.machine(name).valve
    om = float(cpm_to_rad_s(325.0))
    t = np.arange(0, 41) * (np.pi / om)  # 20 revolutions, 45 -> 65 deg
    theta = np.linspace(45.0, 65.0, t.size)
    sim = simulate_linear(real, valve, om, t, theta)
    path = angle_path(t, theta)
    minv = np.linalg.inv(asm.m)
    n, r = asm.n, real.crank_throw_in

    def rhs(tt: float, z: np.ndarray) -> np.ndarray:
        c, f1 = asm.damping(float(damping_lb_s_in(path(tt)[0], valve)))
        u, du, ddu = r * np.sin(om * tt), r * om * np.cos(om * tt), -r * om**2 * np.sin(om * tt)
        return np.r_[z[n:], minv @ (asm.f0 * u + f1 * du + asm.f2 * ddu - c @ z[n:]
                                    - asm.k @ z[:n])]

    x0 = np.imag(LpvEnvelope(real, om).steady(damping_lb_s_in(theta[0], valve)))
    q0, qd0 = real.coordinates(x0, np.asarray(0.0), np.asarray(r * om))
    sol = solve_ivp(rhs, (0, sim.t_s[-1]), np.r_[q0, qd0], t_eval=sim.t_s, rtol=1e-10,
                    atol=1e-12)
    i = asm.index(beam)
    want = asm.t[i] @ sol.y[:n] + asm.e[i] * r * np.sin(om * sol.t)
    np.testing.assert_allclose(sim.x_beam_in, want, atol=2e-4)


# --- the fluid compliance (Maxwell element) ----------------------------------------------------

@pytest.mark.parametrize("k_h", [800.0, 1800.0, 4000.0])
@pytest.mark.parametrize("weight", [0.0, 35.0])
def test_maxwell_realisation_is_the_closed_form_with_the_impedance(k_h: float,
                                                                   weight: float) -> None:
    net, asm = configuration(SC.variable, 68.0, weight)
    real = maxwell_realisation(net, asm, k_h)
    assert real.n_states == 4 and real.inverse
    p = SC.variable.plant(68.0, weight)
    s = 1j * np.asarray([30.0, 42.7, 56.0])[:, None]  # rad/s
    z = C_GRID * k_h / (k_h + s * C_GRID)
    mt = lumped(p).m1 + lumped(p).m2
    lp = lumped(p)
    want = lp.m1 * z * s**2 / ((mt * s + z) * (lp.m3 * s**2 + (z + lp.c_beam) * s + p.k)
                              - z**2 * s)
    for row, om in enumerate(np.imag(s[:, 0])):
        np.testing.assert_allclose(_steady_beam(real, float(om), C_GRID), want[row],
                                   rtol=1e-10)
        np.testing.assert_allclose(
            z[row], FluidCompliance(k_h).impedance(float(om), C_GRID), rtol=1e-14)


@pytest.mark.parametrize("sc,name", MACHINES[1:], ids=IDS[1:])
def test_maxwell_realisation_of_any_network(sc, name: str) -> None:  # noqa: ANN001
    """The network's response with the valve's impedance; the planning model is it."""
    net, asm = configuration(sc.machine(name), 68.0, 0.0)
    k_h = 1200.0
    real = maxwell_realisation(net, asm, k_h)
    om = float(cpm_to_rad_s(457.0))
    z = FluidCompliance(k_h).impedance(om, C_GRID)
    np.testing.assert_allclose(_steady_beam(real, om, C_GRID), _z_frf(asm, net.beam, om, z),
                               rtol=1e-9)
    env = planning_model(net, asm, om, FluidCompliance(k_h))
    assert env.revolution_stroke and env.real.n_states == real.n_states
    # the Maxwell realisation integrates too (a slowly closing valve)
    t = np.arange(0, 13) * (np.pi / om)
    sim = simulate_linear(real, sc.machine(name).valve, om, t, np.full(t.size, 50.0))
    c = damping_lb_s_in(50.0, sc.machine(name).valve)
    np.testing.assert_allclose(sim.pp_in, env.steady_pp_in(c), rtol=2e-3)


# --- choosing the machine; the schedule on the examples ---------------------------------------

def test_valved_machine_choice(tmp_path: Path) -> None:
    assert valved_machine(SC) == "variable"
    assert valved_machine(HITCH) == "hitch"
    with pytest.raises(InputError, match="'constant' has no valve dashpot"):
        valved_machine(SC, "constant")
    with pytest.raises(InputError, match="no machine 'nope'"):
        valved_machine(SC, "nope")
    # two networks with a valve: the choice is the user's
    both = tmp_path / "both.toml"
    cyl = (EXAMPLES / "cylinder_at_housing.toml").read_text()
    # the machine's tables only (its [data] and [measurement] are the hitch file's own)
    tables = cyl[cyl.index("[machines."):min(cyl.index("[data]"), cyl.index("[measurement]"))]
    both.write_text((EXAMPLES / "hitch_mount.toml").read_text() + "\n" + tables)
    sc2 = load_scenario(both)
    with pytest.raises(InputError, match="several machines with a valve.*hitch.*cylinder"):
        valved_machine(sc2)
    assert valved_machine(sc2, "cylinder_at_housing") == "cylinder_at_housing"
    r = runner.invoke(app, ["schedule", "--scenario", str(both), "--ramp", "0.3:1.4:8"])
    assert r.exit_code == 2 and "--machine" in r.output and "Traceback" not in r.output


def _inside(sc, name: str, freq: float, seconds: float):  # noqa: ANN001, ANN202
    net, asm = configuration(sc.machine(name), 68.0, 0.0)
    _, pp = steady_map(body_polynomials(asm, net.beam), asm.crank_throw_in,
                       sc.machine(name).valve, float(cpm_to_rad_s(freq)))
    lo, hi = float(pp[0]), float(pp[-1])
    return schedule((lo + 0.1 * (hi - lo), lo + 0.9 * (hi - lo), seconds), freq_cpm=freq,
                    hold_s=1.0, scenario=sc)


@pytest.mark.parametrize("sc,name", MACHINES[1:], ids=IDS[1:])
@pytest.mark.parametrize("seconds", [1.0, 4.0])
def test_schedule_on_example_beats_naive(sc, name: str, seconds: float) -> None:  # noqa: ANN001
    res = _inside(sc, name, 408.0, seconds)
    assert res.machine == name and res.status == "optimal"
    assert res.rms_error_rel <= 0.03
    assert res.rms_error_in <= res.naive_stats.rms_error_in
    h = float(res.t_knots_s[1] - res.t_knots_s[0])
    assert np.all(np.abs(np.diff(res.valve_deg)) <= res.rate_limit_deg_s * h * (1 + 1e-9))
    e = (res.cycle_predicted_pp_in - res.cycle_simulated_pp_in)[2:]
    assert np.sqrt(np.mean(e**2)) <= 0.01 * res.end_pp_in


@pytest.mark.slow
@pytest.mark.parametrize("example,machine", [("hitch_mount", "hitch"),
                                             ("cylinder_at_housing", "cylinder_at_housing")])
def test_cli_schedule_on_example(example: str, machine: str) -> None:
    import json

    r = runner.invoke(app, ["schedule", "--scenario", str(EXAMPLES / f"{example}.toml"),
                            "--ramp", "0.3:1.4:8", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["machine"] == machine
    assert s["rms_error_in"] <= s["naive"]["rms_error_in"] * (1 + 1e-9)


def test_cli_machine_without_valve_exit_2() -> None:
    r = runner.invoke(app, ["schedule", "--ramp", "0.3:1.4:8", "--machine", "constant"])
    assert r.exit_code == 2
    assert "'constant'" in r.output and "valve dashpot" in r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1


def _extended_and_realisation(mach: Any, knots: int) -> tuple[np.ndarray, np.ndarray]:
    """The strokes per revolution of one valve program (45 to 62 deg over ``knots`` knots of
    half a revolution at 408 cpm, K = 68 lb/in, no added weight) in the extended equations of
    motion without an effect and in the network's realisation."""
    from shakerctl.analyses.schedule.extended import simulate_extended

    real = lpv_realisation(*configuration(mach, 68.0, 0.0))
    om = float(cpm_to_rad_s(408.0))
    t = np.arange(0, knots) * (np.pi / om)
    theta = np.linspace(45.0, 62.0, t.size)
    lin = simulate_linear(real, mach.valve, om, t, theta)
    ext = simulate_extended(mach.plant(68.0, 0.0), mach.valve, om, t, theta, None)
    return ext.pp_in, lin.pp_in


def test_extended_model_on_a_network_machine() -> None:
    """The extended equations of motion take any network: on the hitch machine without an
    effect they play a valve program as the network's realisation does from the first
    revolution (the pre-roll starts from the linear steady state at the first angle, so the
    hitch's slow mode -- 9.8 s to decay by 1e-3, longer than the 6 s pre-roll -- is not left
    ringing: from rest the first revolutions differed by 0.03 in)."""
    ext, lin = _extended_and_realisation(HITCH.machine("hitch"), 200)
    np.testing.assert_allclose(ext, lin, atol=1e-5)
    assert schedule((0.3, 1.0, 4.0), scenario=HITCH, model="extended",
                    effect=None).summary()["model"] == "extended"


def test_extended_baseline_through_the_network_matches() -> None:
    """The extended baseline (the thesis's equations of motion) plays the plan as the
    network's realisation does, with a changed beam damping too."""
    ext, lin = _extended_and_realisation(SC.variable.with_beam_damping_ratio(0.03), 25)
    np.testing.assert_allclose(ext, lin, atol=3e-3)


def test_stroke_falling_with_the_valve_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    from shakerctl.analyses.schedule import core

    monkeypatch.setattr(core, "steady_map", lambda *a, **k: (np.linspace(0.0, 69.0, 5),
                                                              np.linspace(2.0, 1.0, 5)))
    with pytest.raises(InputError, match="falls as the valve closes on machine 'hitch'"):
        schedule((0.3, 1.0, 4.0), scenario=HITCH)
