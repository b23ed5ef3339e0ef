"""Compile every numba kernel into numba's cache: ``python -m tests.kernels MARKER``.

Started by ``tests/conftest.py`` before the test processes; writes ``MARKER`` when done (also
when compiling fails: the test processes then compile what they need themselves).
"""

from __future__ import annotations

import sys
from pathlib import Path


def warm_kernels() -> None:
    """Every compiled kernel, each signature the solvers use: a steady state with a clearance
    of each machine and one with seal friction, the surrogate's basis and the march under a
    valve program."""
    import numpy as np

    from shakerctl.analyses.diagnose import surrogate
    from shakerctl.effects import Clearance, CoulombFriction
    from shakerctl.model.scenario import load_scenario
    from shakerctl.solvers import dynamics, march_jit, program_march
    from shakerctl.solvers.steady import steady_states

    march_jit.warm()
    dynamics.warm()
    program_march.warm()
    surrogate.warm()
    sc = load_scenario()
    steady_states(sc.constant.plant(52.0, 0.0), np.array([408.0]), None,
                  Clearance(0.02, 5e4), sc.measurement)
    steady_states(sc.variable.plant(68.0, 0.0), np.array([408.0, 500.0]), 2.0,
                  Clearance(0.02, 5e4), sc.measurement)
    steady_states(sc.variable.plant(68.0, 0.0), np.array([408.0]), 2.0,
                  CoulombFriction(40.0), sc.measurement)


def main(marker: str) -> None:
    try:
        warm_kernels()
    finally:
        Path(marker).write_text("compiled\n", encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1])
