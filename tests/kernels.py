"""Compile every numba kernel into numba's cache: ``python -m tests.kernels PART MARKER``.

Started by ``tests/conftest.py`` before the test processes, one process per part (:data:`PARTS`:
the shooting kernels with every signature the steady states use, about 20 s to compile on a
fresh clone, beside the others, about 7 s); each writes ``MARKER`` when done (also when
compiling fails: the test processes then compile what they need themselves).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path


def warm_shooting() -> None:
    """The shooting kernels, each signature the solvers use: a steady state with a clearance
    of each machine and one with seal friction."""
    import numpy as np

    from shakerctl.effects import Clearance, CoulombFriction
    from shakerctl.model.scenario import load_scenario
    from shakerctl.solvers import march_jit
    from shakerctl.solvers.steady import steady_states

    march_jit.warm()
    sc = load_scenario()
    steady_states(sc.constant.plant(52.0, 0.0), np.array([408.0]), None,
                  Clearance(0.02, 5e4), sc.measurement)
    steady_states(sc.variable.plant(68.0, 0.0), np.array([408.0, 500.0]), 2.0,
                  Clearance(0.02, 5e4), sc.measurement)
    steady_states(sc.variable.plant(68.0, 0.0), np.array([408.0]), 2.0,
                  CoulombFriction(40.0), sc.measurement)


def warm_others() -> None:
    """The right-hand side's linear part, the march under a valve program and the
    diagnosis's surrogate spline."""
    from shakerctl.analyses.diagnose import surrogate
    from shakerctl.solvers import dynamics, program_march

    dynamics.warm()
    program_march.warm()
    surrogate.warm()


#: the parts compiled side by side, one process each
PARTS: dict[str, Callable[[], None]] = {"shooting": warm_shooting, "others": warm_others}


def main(part: str, marker: str) -> None:
    try:
        PARTS[part]()
    finally:
        Path(marker).write_text("compiled\n", encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
