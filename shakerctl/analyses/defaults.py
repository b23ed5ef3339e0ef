"""Default settings of the analyses, importable without the numerical libraries.

The command-line options show these as their defaults, so ``shakerctl --help`` reads them
without importing python-control, numpy or cvxpy.
"""

from __future__ import annotations

DEFAULT_DAMPING = "0.5,1,2,4,8,16,32"
"""Damping coefficients (lb-s/in) of the variable machine's default Bode family."""

DEFAULT_RATE_DEG_S = 30.0
"""Valve slew limit, deg/s: a small electric quarter-turn actuator (90 deg in 3 s)."""

DEFAULT_FREQ_CPM = 408.0
"""Crank speed of a valve schedule, cpm."""

DEFAULT_HOLD_S = 1.0
"""Seconds a valve schedule holds the end stroke after the ramp."""
