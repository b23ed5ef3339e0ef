"""The run-up program in the extended model: the fitted nonlinear equations in the time domain.

The equations of motion of :mod:`shakerctl.solvers.dynamics` (built by
:func:`shakerctl.solvers.build.build_model`, with the effect and beam damping of the scenario's
fitted model, :meth:`Scenario.fitted`, or of the diagnosis, :func:`.fitted.chosen_model`)
are driven by the crank of a speed ramp (:class:`.simulate.SpeedRamp`): at phase
``phi(t)`` and speed ``w(t)`` the crank's ``u = u(phi)``, ``u' = w du/dphi`` and
``u'' = w^2 d2u/dphi2 + w' du/dphi`` (exact; the crank's kinematics are the model's own).  The
valve coefficient follows the program at every evaluation; under ``orifice_quadratic`` the
viscous ``C`` is converted with the describing-function inverse at the valve's steady relative
velocity at that angle and speed (a table over speeds, interpolated).  From a standing start
the machine is at rest; else it is settled at the first speed and angle before ``t = 0``.  The
programmed and the held valve are integrated together as one system by the time-domain
simulator (:func:`shakerctl.solvers.integrators.simulate_model`: the compiled march of a model
linear within each contact mode, else LSODA).

References
----------
Affeldt, H. A., Brown, G. K. & Gerrish, J. B. (1989). J. agric. Engng Res. 44 (start-up and
shut-down displacements of a trunk shaker on cherry trees).
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.schedule.extended import extended_run
from shakerctl.analyses.schedule.simulate import SpeedRamp, gauge, revolution_times
from shakerctl.model.machine import Configuration
from shakerctl.model.params import ValveParams
from shakerctl.solvers.integrators import simulate_model
from shakerctl.solvers.timedomain import Drive

FArray = NDArray[np.float64]
N_SPEEDS = 25  #: speeds of the quadratic damper's coefficient table


def simulate_extended_sweep(plant: Configuration, valve: ValveParams, crank: SpeedRamp,
                            t_knots: FArray, theta: FArray, effect: Any,
                            rtol: float = 1e-7) -> tuple[FArray, float]:
    """The gauge's stroke per revolution (and the integration time, s) of the program
    ``theta`` at the knots ``t_knots`` in the extended model (module docstring)."""
    pp, seconds = simulate_extended_sweep_batch(plant, valve, crank, t_knots, [theta], effect,
                                                rtol)
    return pp[0], seconds


def simulate_extended_sweep_batch(plant: Configuration, valve: ValveParams, crank: SpeedRamp,
                                  t_knots: FArray, thetas: Sequence[FArray], effect: Any,
                                  rtol: float = 1e-7) -> tuple[list[FArray], float]:
    """:func:`simulate_extended_sweep` of several programs on the same knots, integrated
    together as one system."""
    w_lo, w_hi = sorted((crank.from_rad_s, crank.to_rad_s))
    speeds = np.linspace(max(w_lo, 1e-3), w_hi, N_SPEEDS)
    model, table, t_pre, x0 = extended_run(plant, valve, crank, [float(th[0]) for th in thetas],
                                           effect, speeds, 1801)
    t_eval = revolution_times(crank)
    res = simulate_model(model, table, Drive(crank, t_knots, np.stack(thetas)), x0, t_eval,
                         (0.0, float(t_eval[-1])), rtol=rtol, max_step_s=0.05,
                         pre_roll_s=t_pre)
    return ([gauge(crank, res.t_s, res.outputs[i], res.seconds).pp_in
             for i in range(len(thetas))], res.seconds)
