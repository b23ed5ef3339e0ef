"""Regenerate the README's Bode families: ``reports/figures/bode_damping.svg`` and
``reports/figures/bode_valve.svg`` (variable machine, K = 68 lb/in, no added weight).

Run: ``/work/venv/bin/python scripts/make_figures.py [OUT_DIR]``
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from shakerctl.analyses.sweep import run_sweep
from shakerctl.model.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
FREQ = np.linspace(100.0, 800.0, 701)
DAMPING = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0)
VALVE = (0.0, 20.0, 40.0, 50.0, 55.0, 60.0, 65.0, 70.0)


def main(out: Path) -> list[Path]:
    sc = load_scenario()
    by_c = run_sweep(sc.variable, FREQ, [68.0], [0.0], damping_lb_s_in=DAMPING)
    by_v = run_sweep(sc.variable, FREQ, [68.0], [0.0], valve_deg=VALVE)
    return [
        by_c.save_plot(out / "bode_damping.svg",
                       title="Variable-stroke machine, K = 68 lb/in, no added weight: "
                             "one curve per damping coefficient"),
        by_v.save_plot(out / "bode_valve.svg",
                       title="Variable-stroke machine, K = 68 lb/in, no added weight: "
                             "one curve per valve angle (scenario valve law)"),
    ]


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "reports" / "figures"
    for p in main(target):
        print(f"wrote {p}")
