"""The network description and its assembly: the thesis's closed forms are tests of it.

Kramer (1967) Eq. 6 (constant machine) and Eq. 14-15 (variable machine, equal to the mobility
result Eq. 10) are the frequency responses of the two thesis networks; the assembly must give
them, its state space must give the same response, and the limits of the valve (open: no
stroke; closed: the rigid boom) must hold.  Random networks are checked against a direct
complex solve of the bodies' equations with the crank's constraint force as an unknown.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shakerctl.model.assembly import G_IN_S2, assemble, body_polynomials, state_space
from shakerctl.model.network import (
    GROUND,
    Body,
    CrankLink,
    Dashpot,
    Network,
    NetworkError,
    Spring,
    StructuralDamping,
    ValveDashpot,
    validate,
)
from tests.closed_forms import frf_constant, frf_variable, lumped

M1, M2C, M2V, M3 = 0.268, 0.445, 0.228, 0.272
CONSTANT = Network((Body("housing", M1), Body("boom", M2C, True)),
                   (CrankLink("crank", "housing", "boom"), Spring("beam", "boom", GROUND),
                    StructuralDamping("beam damping", "boom", GROUND, 0.02)), "boom", 2.0)
VARIABLE = Network((Body("housing", M1), Body("slide", M2V), Body("rod", M3, True)),
                   (CrankLink("crank", "housing", "slide"),
                    ValveDashpot("cylinder", "slide", "rod"), Spring("beam", "rod", GROUND),
                    StructuralDamping("beam damping", "rod", GROUND, 0.02)), "rod", 2.0)
OMEGA = np.linspace(5.0, 90.0, 37)


def _cb(k: float, mass: float) -> float:
    return 2.0 * 0.02 * np.sqrt(k * mass)


@pytest.mark.parametrize(("k", "w"), [(38.0, 0.0), (52.0, 35.0), (68.0, 35.0)])
def test_constant_network_is_eq6(k: float, w: float) -> None:
    m2 = M2C + w / G_IN_S2
    h = body_polynomials(assemble(validate(CONSTANT), k, w), "boom")(OMEGA)
    ref = frf_constant(OMEGA, M1, m2, k, _cb(k, M1 + m2))
    np.testing.assert_allclose(h, ref, rtol=1e-12)


@pytest.mark.parametrize("w", [0.0, 35.0])
def test_variable_network_is_eq14_15(w: float) -> None:
    m3 = M3 + w / G_IN_S2
    c = np.geomspace(0.05, 500.0, 23)[:, None]
    h = body_polynomials(assemble(validate(VARIABLE), 68.0, w), "rod")(OMEGA, c)
    ref = frf_variable(OMEGA, M1, M2V, m3, 68.0, c, _cb(68.0, M1 + M2V + m3))
    np.testing.assert_allclose(h, ref, rtol=1e-11)


def test_valve_limits() -> None:
    """Open valve (C -> 0): the boom slides freely, no stroke; closed (C -> inf): the rigid
    boom, the constant machine's equation with M2 + M3 on the crank."""
    p = body_polynomials(assemble(VARIABLE, 68.0), "rod")
    assert np.max(np.abs(p(OMEGA, 1e-9))) < 1e-9
    rigid = frf_constant(OMEGA, M1, M2V + M3, 68.0, _cb(68.0, M1 + M2V + M3))
    np.testing.assert_allclose(p(OMEGA, 1e9), rigid, rtol=1e-6)


def test_state_space_is_the_frequency_response() -> None:
    """python-control's response of the derived state space at ``s = j w`` equals the
    polynomial response, for every body (no derivative of the crank input enters)."""
    asm = assemble(VARIABLE, 68.0, 35.0)
    sys_ = state_space(asm, 3.0)
    assert sys_.ninputs == 1 and sys_.output_labels == [
        "x_beam", "x_housing", "x_slide", "x_rod", "x_cylinder"]
    # minimal: the floating boom's free drift is not a state (Kramer's z, x3, y)
    assert sys_.state_labels == ["z_housing", "y_rod", "p_rod"]
    resp = sys_(1j * OMEGA)  # (outputs, inputs, frequencies)
    for i, body in enumerate(asm.bodies):
        np.testing.assert_allclose(resp[i + 1, 0], body_polynomials(asm, body)(OMEGA, 3.0),
                                   rtol=1e-10)
    np.testing.assert_allclose(resp[0, 0], resp[3, 0], rtol=1e-14)  # the beam is the rod
    # the crank: slide - housing = u; the cylinder's stretch: rod - slide
    np.testing.assert_allclose(resp[2, 0] - resp[1, 0], 1.0, atol=1e-12)
    np.testing.assert_allclose(resp[4, 0], resp[3, 0] - resp[2, 0], rtol=1e-12)


def test_time_domain_steady_state_equals_frequency_response() -> None:
    """``forced_response`` of the state space to ``u = R sin(w t)`` run to steady state:
    the beam's peak-to-peak stroke is ``2 R |H|``."""
    asm = assemble(CONSTANT, 52.0, 0.0)
    sys_ = state_space(asm)
    w = 408.0 * 2 * np.pi / 60
    t = np.linspace(0.0, 60.0, 60001)
    out = control.forced_response(sys_, t, 2.0 * np.sin(w * t))
    x = out.outputs[0][t > 55.0]  # x_beam
    h = body_polynomials(asm, "boom")(w)
    assert np.ptp(x) == pytest.approx(2 * 2.0 * abs(h), rel=2e-3)


@pytest.mark.parametrize(("change", "key"), [
    (lambda n: Network(n.bodies, n.elements[:1] + (Spring("beam", "rod", "truck"),),
                       n.beam, 2.0), "elements[1].b"),
    (lambda n: Network(n.bodies, n.elements + (Dashpot("d", "rod", "rod", 1.0),), n.beam,
                       2.0), "elements[4].b"),
    (lambda n: Network(n.bodies + (Body("loose", 0.1),), n.elements, n.beam, 2.0),
     "bodies[3]"),
    (lambda n: Network(n.bodies, n.elements[1:], n.beam, 2.0), "elements"),
    (lambda n: Network((Body("housing", 0.0),) + n.bodies[1:], n.elements, n.beam, 2.0),
     "bodies[0].mass_lb_s2_in"),
    (lambda n: Network(n.bodies, n.elements, "boom", 2.0), "beam"),
])
def test_invalid_networks_name_their_key(change, key: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(NetworkError) as exc:
        validate(change(VARIABLE), "variable")
    assert exc.value.key == f"variable.{key}"


def _direct(net: Network, k: float, omega: float, valve: float) -> np.ndarray:
    """Every body's complex amplitude per unit crank displacement: the bodies' equations and
    the crank constraint solved together (the constraint force as an unknown)."""
    names = [b.name for b in net.bodies]
    n = len(names)
    z = np.zeros((n + 1, n + 1), complex)
    rhs = np.zeros(n + 1, complex)
    s = 1j * omega
    for i, b in enumerate(net.bodies):
        z[i, i] += b.mass_lb_s2_in * s**2
    for el in net.elements:
        if isinstance(el, CrankLink):
            ia, ib = names.index(el.a), names.index(el.b)
            z[ia, n] += 1.0
            z[ib, n] -= 1.0
            z[n, ib], z[n, ia], rhs[n] = 1.0, -1.0, 1.0
            continue
        val = {Spring: lambda e: k if e.stiffness_lb_in is None else e.stiffness_lb_in,
               Dashpot: lambda e: s * e.damping_lb_s_in,
               ValveDashpot: lambda e: s * valve}[type(el)](el)
        ends = [names.index(x) if x != GROUND else None for x in (el.a, el.b)]
        for i, j, sg in ((ends[0], ends[0], 1), (ends[1], ends[1], 1), (ends[0], ends[1], -1),
                         (ends[1], ends[0], -1)):
            if i is not None and j is not None:
                z[i, j] += sg * val
    return np.linalg.solve(z, rhs)[:n]


@settings(max_examples=40, deadline=None, derandomize=True)
@given(masses=st.lists(st.floats(0.05, 2.0), min_size=2, max_size=4),
       stiff=st.lists(st.floats(5.0, 500.0), min_size=4, max_size=4),
       damp=st.floats(0.01, 50.0), valve=st.floats(0.01, 100.0), omega=st.floats(3.0, 100.0))
def test_random_chains_match_a_direct_solve(masses: list[float], stiff: list[float],
                                            damp: float, valve: float, omega: float) -> None:
    """A chain of bodies (crank between the first two, the valve between the last two, springs
    and a dashpot to ground): the assembled response equals the direct solve."""
    names = [f"b{i}" for i in range(len(masses))]
    bodies = tuple(Body(n, m) for n, m in zip(names, masses, strict=True))
    els = [CrankLink("crank", names[0], names[1]), ValveDashpot("valve", names[-2], names[-1]),
           Spring("beam", names[-1], GROUND), Dashpot("d", names[0], GROUND, damp)]
    els += [Spring(f"k{i}", names[i], names[i + 1], stiff[i]) for i in range(1, len(names) - 1)]
    els += [Spring("mount", names[0], GROUND, stiff[-1])]
    net = validate(Network(bodies, tuple(els), names[-1], 2.0))
    asm = assemble(net, 60.0)
    ref = _direct(net, 60.0, omega, valve)
    got = np.array([body_polynomials(asm, b)(omega, valve) for b in names])
    np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-12)


def test_thesis_plants_derive_their_response_from_the_network() -> None:
    """Every configuration of the thesis's two machines: the response derived from
    the machines' networks is Kramer (1967) Eq. 3/8 and the steady state of Eq. 14-15."""

    from shakerctl.model.linear import plant_frf
    from shakerctl.model.scenario import load_scenario

    sc = load_scenario()
    for zeta in (0.0, 0.03):
        con = sc.constant.with_beam_damping_ratio(zeta)
        var = sc.variable.with_beam_damping_ratio(zeta)
        for k in sc.constant_grid.spring_lb_in:
            for w in sc.constant_grid.added_weight_lb:
                p = con.plant(k, w)
                np.testing.assert_allclose(plant_frf(p, OMEGA), frf_constant(
                    OMEGA, lumped(p).m1, lumped(p).m2, p.k, lumped(p).c_beam), rtol=1e-12)
        for w in sc.variable_grid.added_weight_lb:
            p = var.plant(68.0, w)
            c = np.geomspace(0.1, 300.0, 9)[:, None]
            q = lumped(p)
            np.testing.assert_allclose(plant_frf(p, OMEGA, c), frf_variable(
                OMEGA, q.m1, q.m2, q.m3, p.k, c, q.c_beam), rtol=1e-11)


def test_an_effect_without_its_element_is_not_applicable() -> None:
    """Effects act on hardware by role: a damper law needs a valve dashpot, which the constant
    machine lacks (and says so); every machine has the rest (a crank link between two bodies,
    the beam body, the measurement)."""
    from shakerctl.effects import EFFECTS, not_applicable

    assert not_applicable(VARIABLE) == {}
    dampers = {n for n, c in EFFECTS.items() if c.role() == "valve_dashpot"}
    assert dampers == {"coulomb_friction", "fluid_compliance", "orifice_quadratic"}
    assert not_applicable(CONSTANT) == {n: "the machine has no valve dashpot" for n in dampers}
    assert EFFECTS["hitch"].acts_on() == "the body the crank drives from"
    assert {c.role() for c in EFFECTS.values()} == {
        "crank_link", "valve_dashpot", "beam", "added_weight_body", "drive_body",
        "measurement"}
