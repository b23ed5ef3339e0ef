"""Closed-loop stroke control along a ramp (Kramer (1967), recommendation 5, with feedback).

``stroke_control(ramp, ...)`` -> :class:`StrokeControl` (``summary()``, ``write_csv()``);
figures in :mod:`shakerctl.analyses.control_plot`.
"""

from shakerctl.analyses.control.core import stroke_control
from shakerctl.analyses.control.result import StrokeControl

__all__ = ["StrokeControl", "stroke_control"]
