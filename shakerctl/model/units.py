"""Unit conversions and frequency-grid parsing."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.errors import InputError

CPM_TO_RAD_S = 2.0 * math.pi / 60.0


def cpm_to_rad_s(freq_cpm: ArrayLike) -> NDArray[np.float64]:
    """Crank speed in cycles per minute to angular frequency in rad/s."""
    return np.asarray(freq_cpm, dtype=float) * CPM_TO_RAD_S


def rad_s_to_cpm(omega_rad_s: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(omega_rad_s, dtype=float) / CPM_TO_RAD_S


def parse_grid(text: str, what: str) -> NDArray[np.float64]:
    """Parse ``a,b,c`` or ``start:stop:count`` (inclusive, linear) into an array.

    Raises :class:`InputError` naming ``what`` on malformed input.
    """
    text = text.strip()
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
            if count < 1:
                raise ValueError
            return np.linspace(start, stop, count)
        vals = [float(v) for v in text.split(",") if v.strip() != ""]
        if not vals:
            raise ValueError
        return np.asarray(vals, dtype=float)
    except ValueError:
        raise InputError(
            f"{what}: cannot read {text!r}; give a comma list (325,408) "
            "or a range start:stop:count (100:800:701)"
        ) from None


def parse_freq(text: str) -> NDArray[np.float64]:
    """Frequencies in cpm; a suffix ``rad/s`` or ``hz`` converts (e.g. ``30:60:31rad/s``)."""
    t = text.strip().lower().replace(" ", "")
    scale = 1.0
    for suffix, factor in (("rad/s", 1.0 / CPM_TO_RAD_S), ("hz", 60.0), ("cpm", 1.0)):
        if t.endswith(suffix):
            t = t[: -len(suffix)]
            scale = factor
            break
    grid = parse_grid(t, "--freq") * scale
    if np.any(grid <= 0):
        raise InputError(f"--freq: frequencies must be positive, got {text!r}")
    return grid
