"""A resonance of the accelerometer's mount: the reading is a bracket's motion, not the beam's.

"The acceleration was monitored by an Endevco Model 2219E accelerometer mounted to the boom
directly under the clamp" (Kramer (1967), Test Apparatus).  The thesis does not say how: a
block or an angle bolted under the hydraulic clamp's jaw is a mass on a spring, excited at its
base by the boom.  The accelerometer then reads the mount's absolute acceleration, the beam's
through the mount's transmissibility (a base-excited single degree of freedom)::

    A_read / A_beam = (wb^2 + 2 zeta wb s) / (s^2 + 2 zeta wb s + wb^2)

ahead of the recording chain's low-pass (:attr:`shakerctl.model.scenario.MeasurementModel.
accel_bracket_hz`).  Below the resonance it raises the readings by ``1 / (1 - (f / fb)^2)``
(a gain that grows with the frequency: unlike a gain error of the chain, not the same factor at
every point); a harmonic near ``fb`` (an impact's) is amplified most.  The stroke, read at the
stroke stand's arm, is unchanged.  Damping ratio 0.05 (a bolted steel mount).  Range: the
readings' fundamental is 5.4-10 Hz (325-600 cpm); an angle or a plate of a few inches under
a 0.1 lb accelerometer resonates at tens to hundreds of Hz, so 12-400 Hz is of interest
(fitted within 6-4000 Hz, log); an infinite ``bracket_hz`` is the baseline exactly.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Test Apparatus.
Harris, C. M., Piersol, A. G. (2002). Harris' shock and vibration handbook, 5th ed.
McGraw-Hill. Ch. 2 (transmissibility of a base-excited system) and Ch. 15 (accelerometer
mounting).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

from shakerctl.effects.base import Effect, Meas, Slot, register
from shakerctl.model.parameter import Parameter

BRACKET_DAMPING_RATIO = 0.05  #: a bolted steel mount


@register
@dataclass(frozen=True)
class Bracket(Effect):
    """The accelerometer on a mount resonating at ``bracket_hz`` (Hz)."""

    bracket_hz: float = 69.3

    name: ClassVar[str] = "bracket"
    slot: ClassVar[Slot] = "sensor"
    linear: ClassVar[bool] = True
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("bracket_hz", 69.3, 6.0, 4000.0, (12.0, 400.0), nodes=7),)

    def is_off(self) -> bool:
        return math.isinf(self.bracket_hz)

    def measurement(self, measurement: Meas) -> Meas:
        # the scenario's MeasurementModel, a dataclass with the mount's two fields
        return replace(measurement,  # type: ignore[type-var]
                       accel_bracket_hz=float(self.bracket_hz),
                       accel_bracket_damping_ratio=BRACKET_DAMPING_RATIO)
