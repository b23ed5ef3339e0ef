"""The accelerometer's chain as states of a time-domain system.

The reading is the beam's acceleration through the accelerometer's mount (a ``bracket``
effect, :mod:`shakerctl.effects.bracket`; none unless
:attr:`~shakerctl.model.scenario.MeasurementModel.accel_bracket_hz` is finite) and then the
recording chain's 2nd-order low-pass.  In the time domain both are integrated alongside the
equations of motion, two states each, per point of a batch::

    a_filt'     = a_filt_dot
    a_filt_dot' = wf^2 (a_in - a_filt) - 2 zf wf a_filt_dot
    x_mount'    = v_mount                                        (with a mount)
    v_mount'    = wb^2 (x_beam - x_mount) + 2 zb wb (v_beam - v_mount)

``a_in`` the mount's absolute acceleration ``v_mount'`` (base-excited by the beam through a
spring-damper at ``wb``), or without a mount the beam's acceleration.  In the frequency domain
this is :func:`shakerctl.solvers.dynamics.bracket_frf` times
:func:`shakerctl.solvers.dynamics.lowpass_frf`.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Test Apparatus (the accelerometer and its recording chain).
Harris, C. M., Piersol, A. G. (2002). Harris' shock and vibration handbook, 5th ed.
McGraw-Hill. Ch. 2 (transmissibility of a base-excited system).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shakerctl.effects.base import Effect
from shakerctl.model.scenario import MeasurementModel
from shakerctl.solvers.build import split_effects

FArray = NDArray[np.float64]


def measured_by(effect: Effect | Sequence[Effect] | None,
                measurement: MeasurementModel) -> MeasurementModel:
    """The measurement model under the effects (:meth:`Effect.measurement`: an effect of the
    measuring chain changes it, the others leave it)."""
    for e in split_effects(effect).values():
        measurement = e.measurement(measurement)
    return measurement


@dataclass(frozen=True)
class AccelChain:
    """The accelerometer's chain of one measurement model: the low-pass (rad/s, damping
    ratio) and the mount (rad/s, damping ratio; infinite: none)."""

    lowpass_rad_s: float
    lowpass_damping_ratio: float
    mount_rad_s: float = math.inf
    mount_damping_ratio: float = 0.05

    @classmethod
    def of(cls, measurement: MeasurementModel) -> AccelChain:
        """The chain of ``measurement`` (its low-pass and, when finite, its mount)."""
        return cls(2.0 * math.pi * measurement.accel_lowpass_hz,
                   measurement.accel_lowpass_damping_ratio,
                   2.0 * math.pi * measurement.accel_bracket_hz,
                   measurement.accel_bracket_damping_ratio)

    @property
    def has_mount(self) -> bool:
        return math.isfinite(self.mount_rad_s)

    @property
    def names(self) -> list[str]:
        """The chain's states in order: ``a_filt, a_filt_dot`` and, with a mount,
        ``x_mount, v_mount``."""
        return ["a_filt", "a_filt_dot"] + (["x_mount", "v_mount"] if self.has_mount else [])

    @property
    def n_states(self) -> int:
        return len(self.names)

    @property
    def fastest_rad_s(self) -> float:
        """The mount's natural frequency (0 without a mount): a step bound for the
        integrator."""
        return self.mount_rad_s if self.has_mount else 0.0

    def rates(self, chain: FArray, x_beam: FArray, v_beam: FArray, a_beam: FArray) -> FArray:
        """The chain's state derivatives ``(n_states, batch)`` from its states ``chain``
        (same shape) and the beam's displacement, velocity and acceleration ``(batch,)``."""
        af, afd = chain[0], chain[1]
        a_in = a_beam
        rows = []
        if self.has_mount:
            wb, zb = self.mount_rad_s, self.mount_damping_ratio
            a_in = wb**2 * (x_beam - chain[2]) + 2.0 * zb * wb * (v_beam - chain[3])
            rows = [chain[3], a_in]
        wf, zf = self.lowpass_rad_s, self.lowpass_damping_ratio
        return np.array([afd, wf**2 * (a_in - af) - 2.0 * zf * wf * afd, *rows])

    def initial(self, x_beam: FArray, v_beam: FArray) -> FArray:
        """A start ``(n_states, batch)``: the low-pass at rest, the mount moving with the
        beam (displacement ``x_beam``, velocity ``v_beam``)."""
        x_b = np.atleast_1d(np.asarray(x_beam, float))
        rows = [np.zeros_like(x_b), np.zeros_like(x_b)]
        if self.has_mount:
            rows += [x_b, np.broadcast_to(np.asarray(v_beam, float), x_b.shape)]
        return np.array(rows)
