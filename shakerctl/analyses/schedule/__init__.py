"""Convex valve schedule for a target stroke ramp (Kramer (1967), recommendation 5).

``schedule(ramp, ...)`` -> :class:`ValveSchedule` (``summary()``, ``plot()``, ``write_csv()``).
"""

from shakerctl.analyses.schedule.core import (
    DEFAULT_FREQ_CPM,
    DEFAULT_HOLD_S,
    DEFAULT_RATE_DEG_S,
    ramp_profile,
    schedule,
)
from shakerctl.analyses.schedule.result import ProgramStats, ValveSchedule

__all__ = ["DEFAULT_FREQ_CPM", "DEFAULT_HOLD_S", "DEFAULT_RATE_DEG_S", "ProgramStats",
           "ValveSchedule", "ramp_profile", "schedule"]
