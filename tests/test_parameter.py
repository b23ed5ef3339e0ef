"""The one parameter type of the effects, the valve law's calibration and the diagnosis."""

from __future__ import annotations

import numpy as np
import pytest

from shakerctl.effects import EFFECTS
from shakerctl.model.parameter import Parameter, correlations

GAP = Parameter("gap_in", 0.0316, 0.002, 0.25, (0.01, 0.10), nodes=5, per_point=True)


def test_declaration_and_estimate_are_one_type():
    fitted = GAP.within_interest().with_estimate(0.041, 0.003, {"contact_stiffness_lb_in": 0.4})
    assert isinstance(fitted, Parameter)
    assert (fitted.min, fitted.max) == GAP.interest
    assert (fitted.value, fitted.stderr, fitted.per_point, fitted.nodes) == (0.041, 0.003, True, 5)
    assert fitted.correl == {"contact_stiffness_lb_in": 0.4}
    assert GAP.stderr is None and GAP.correl == {}
    assert fitted.summary() == {"name": "gap_in", "value": 0.041, "stderr": 0.003,
                                "min": 0.01, "max": 0.10}
    # hashable (a fit's table cache keys on the parameters), correlations aside
    assert hash(fitted) == hash(GAP.within_interest().with_estimate(0.041, 0.003))


def test_bounds_clip_and_at_bound():
    assert GAP.clip(1.0) == 0.25
    assert GAP.clip(0.0) == 0.002
    assert GAP.clip(0.05) == 0.05
    assert not GAP.at_bound
    assert GAP.with_estimate(0.25, None).at_bound
    assert GAP.with_estimate(0.002 + 1e-6, None).at_bound


def test_unit_coordinate_round_trip():
    lin = Parameter("throw_scale", 1.0, 0.8, 1.2, (0.95, 1.05), log=False)
    for p in (GAP, lin):
        phi = np.linspace(0.0, 1.0, 7)
        np.testing.assert_allclose(p.to_phi(p.to_phys(phi)), phi, atol=1e-12)
        assert float(p.to_phys(0.0)) == pytest.approx(p.min)
        assert float(p.to_phys(1.0)) == pytest.approx(p.max)
        h = 1e-6
        slope = float(p.to_phys(0.3 + h) - p.to_phys(0.3 - h)) / (2 * h)
        assert p.dphys_dphi(0.3) == pytest.approx(slope, rel=1e-6)


def test_labels_and_correlations():
    a = Parameter("a", 1.0, 0.0, 2.0, (0.0, 2.0), correl={"b": 0.5})
    b = Parameter("b", 1.0, 0.0, 2.0, (0.0, 2.0), correl={"a": 0.5})
    per_angle = Parameter("c", 1.0, 0.0, 2.0, (0.0, 2.0), group=30.0, correl={"a": 0.1})
    assert per_angle.label == "c[30 deg]" and a.label == "a"
    assert correlations((a, b, per_angle)) == {"a|b": 0.5}


def test_every_effect_declares_its_fields():
    for cls in EFFECTS.values():
        assert [p.name for p in cls.parameters] == list(cls.default().params())
        for p in cls.parameters:
            assert cls.parameter(p.name) is p
    with pytest.raises(KeyError):
        EFFECTS["clearance"].parameter("friction_lb")
