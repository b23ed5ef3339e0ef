"""The joint diagnosis of a file's machines with one accelerometer chain."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from shakerctl.analyses.diagnose import diagnose
from shakerctl.analyses.diagnose.joint import minimise_log
from shakerctl.analyses.measured import parse_measured
from tests import diagnose_generator as gen


def test_minimise_log_finds_a_log_parabola() -> None:
    f = lambda g: (np.log(g) - np.log(1.7)) ** 2  # noqa: E731
    x, v, grid, at_one = minimise_log(f, 0.5, 5.0, also=1.0)
    assert x == pytest.approx(1.7, rel=1e-3) and v < 1e-6
    assert len(grid) == 13 and grid[0][0] == pytest.approx(0.5)
    assert at_one == pytest.approx(np.log(1.7) ** 2, rel=1e-12)


def _two_machine_file(gain: float, seed: int = 0) -> tuple[str, object]:
    """The committed baseline datasets of both machines, every acceleration scaled by
    ``gain`` (one chain's gain error), in one file."""
    texts = []
    for machine in ("constant", "variable"):
        ds = gen.from_truth(machine, "none", seed)
        # the true readings through a gain, then the same reading model
        scaled = dataclasses.replace(ds, accel_true=ds.accel_true * gain)
        rng = np.random.default_rng([seed, 7])
        pts = [tuple(p) for p in _points(machine, seed)]
        s, a = gen.measure(scaled.stroke_true, scaled.accel_true, ds.scenario, rng)
        texts.append(gen.to_csv(machine, pts, s, a))  # type: ignore[arg-type]
    head, *rows0 = texts[0].splitlines()
    _, *rows1 = texts[1].splitlines()
    return "\n".join([head, *rows0, *rows1]) + "\n", ds.scenario


def _points(machine: str, seed: int) -> list[list[float]]:
    import json

    return json.loads(gen.truth_path(machine, "none", seed).read_text())["points"]


@pytest.mark.slow
def test_a_shared_gain_is_found_on_both_machines() -> None:
    """Both machines' baseline readings through one chain of gain 1.6: the joint diagnosis
    names the gain on both, with one value, near 1.6."""
    text, sc = _two_machine_file(1.6)
    diag = diagnose(parse_measured(text, "joint.csv"), sc)  # type: ignore[arg-type]
    gains = set()
    for m in ("constant", "variable"):
        md = diag[m]
        jt = md.checks["joint"]
        assert jt["kept"], jt
        assert jt["accel_gain"] == pytest.approx(1.6, rel=0.06)
        assert md.best_effect == "sensor_gain", md.best_effect
        gains.add(md.chosen.params["accel_gain"])
    assert len(gains) == 1


@pytest.mark.slow
def test_no_gain_error_keeps_no_gain() -> None:
    """Readings without a gain error: the shared gain does not earn its place."""
    text, sc = _two_machine_file(1.0)
    diag = diagnose(parse_measured(text, "joint1.csv"), sc)  # type: ignore[arg-type]
    for m in ("constant", "variable"):
        jt = diag[m].checks["joint"]
        assert not jt["kept"], jt
        assert "sensor_gain" not in diag[m].best_effect


def test_the_shared_hardware_is_declared_by_role(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``[diagnose] shared`` names the roles the file's machines share: the thesis's scenario
    declares the measurement chain, the beam and its blocks, the hitch and the crank; an
    empty list shares nothing (no joint gain); an unknown role is refused naming the key."""
    from shakerctl.errors import InputError
    from shakerctl.model.scenario import default_scenario_path, load_scenario

    assert load_scenario().shared == ("measurement", "beam", "added_weight_body",
                                      "drive_body", "crank_link")
    src = default_scenario_path().read_text(encoding="utf-8")
    head, _, _ = src.partition("[diagnose]")
    p = tmp_path / "s.toml"
    p.write_text(head + '[diagnose]\nshared = []\n', encoding="utf-8")
    assert load_scenario(p).shared == ()
    bad = tmp_path / "b.toml"
    bad.write_text(head + '[diagnose]\nshared = ["accelerometer"]\n', encoding="utf-8")
    with pytest.raises(InputError, match="unknown role 'accelerometer'") as e:
        load_scenario(bad)
    assert e.value.key == "diagnose.shared" and e.value.line is not None
