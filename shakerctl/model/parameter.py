"""One parameter type for the effects, the valve law's calibration and the diagnosis's fits.

A :class:`Parameter` follows lmfit's ``Parameter``: a name (with its unit, ``gap_in``), a value,
the bounds ``min``/``max`` a fit keeps it within, its standard error and its correlations with
the other parameters of the same fit.  Two more fields say where it matters and how it is
searched: ``interest``, the range of interest (where synthetic tests draw hidden effects and the
diagnosis fits), and ``log``/``nodes``, the scale and the number of nodes of a start table over
the bounds (lmfit's ``brute_step``).

A declaration (an effect's :attr:`~shakerctl.effects.base.Effect.parameters`) carries a start
value and no standard error; a fit's result is the same parameter with its value, standard
error and correlations filled in (:meth:`Parameter.with_estimate`)::

    gap = Parameter("gap_in", 0.0316, 0.002, 0.25, (0.01, 0.10), per_point=True)
    fitted = gap.within_interest().with_estimate(0.041, 0.003)
    fitted.at_bound, fitted.clip(0.5)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

#: how close to a bound (as a fraction of the span) a value counts as at the bound
AT_BOUND_RTOL = 1e-3


@dataclass(frozen=True)
class Parameter:
    """A named parameter: value, bounds, range of interest, standard error and correlations.

    Attributes
    ----------
    name
        the name, with its unit (``gap_in``, ``friction_lb``); a stable JSON and TOML key.
    value
        the value: the start value of a declaration, the estimate of a fit.
    min, max
        the bounds a fit keeps the value within.
    interest
        the range of interest ``(lo, hi)`` within the bounds.
    stderr
        the standard error of a fitted value (``None``: not fitted or not determined).
    log
        whether the parameter is searched on a log scale (else linear).
    nodes
        the number of nodes of a start table over the bounds.
    per_point
        whether the parameter may take one value per point of a solver batch.
    group
        the valve angle (deg) of a per-angle parameter (``None``: a global one).
    correl
        correlations with the other free parameters of the same fit, by their labels.
    """

    name: str
    value: float
    min: float
    max: float
    interest: tuple[float, float]
    stderr: float | None = None
    log: bool = True
    nodes: int = 6
    per_point: bool = False
    group: float | None = None
    correl: Mapping[str, float] = field(default_factory=dict, hash=False)

    @property
    def label(self) -> str:
        """The name, with its valve angle for a per-angle parameter."""
        return self.name if self.group is None else f"{self.name}[{self.group:g} deg]"

    @property
    def at_bound(self) -> bool:
        """Whether the value is within :data:`AT_BOUND_RTOL` of the span from a bound."""
        span = self.max - self.min
        return bool(min(abs(self.value - self.min), abs(self.max - self.value))
                    < AT_BOUND_RTOL * span)

    def clip(self, value: float) -> float:
        """``value`` clipped to the bounds."""
        return float(np.clip(value, self.min, self.max))

    def within_interest(self) -> Parameter:
        """The parameter bounded to its range of interest."""
        lo, hi = self.interest
        return dataclasses.replace(self, min=lo, max=hi)

    def with_estimate(self, value: float, stderr: float | None,
                      correl: Mapping[str, float] | None = None,
                      group: float | None = None) -> Parameter:
        """The parameter as a fit's result: its value, standard error, correlations and
        (a per-angle parameter) valve angle."""
        return dataclasses.replace(self, value=float(value), stderr=stderr,
                                   correl=dict(correl or {}), group=group)

    def summary(self) -> dict[str, float | str | None]:
        """Name, value, standard error and bounds (JSON-ready)."""
        return {"name": self.name, "value": self.value, "stderr": self.stderr,
                "min": self.min, "max": self.max}

    # --- the unit coordinate of a fit: phi in [0, 1] across the bounds ---------------------
    def to_phys(self, phi: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """The physical value at the unit coordinate ``phi`` (0: ``min``, 1: ``max``)."""
        p = np.asarray(phi, dtype=float)
        if self.log:
            return np.asarray(self.min * (self.max / self.min) ** p)
        return np.asarray(self.min + (self.max - self.min) * p)

    def to_phi(self, value: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """The unit coordinate of a physical value (the inverse of :meth:`to_phys`)."""
        v = np.asarray(value, dtype=float)
        if self.log:
            return np.asarray(np.log(v / self.min) / np.log(self.max / self.min))
        return np.asarray((v - self.min) / (self.max - self.min))

    def dphys_dphi(self, phi: float) -> float:
        """Derivative of the physical value with respect to the unit coordinate."""
        if self.log:
            return float(self.to_phys(phi)) * float(np.log(self.max / self.min))
        return self.max - self.min


ACCEL_GAIN = Parameter("accel_gain", 1.0, 0.5, 5.0, (0.5, 5.0), nodes=6)
"""The reading-only gain of the acceleration chain: every recorded acceleration scaled by it
(the diagnosis's ``sensor_gain``, a saved model's ``accel_gain``)."""


def correlations(params: Iterable[Parameter]) -> dict[str, float]:
    """The correlations of global parameters as ``"a|b"`` -> value, each pair once in the
    parameters' order."""
    glob = [p for p in params if p.group is None]
    return {f"{a.name}|{b.name}": a.correl[b.name] for i, a in enumerate(glob)
            for b in glob[i + 1:] if b.name in a.correl}
