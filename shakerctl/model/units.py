"""Unit conversions and grid parsing.

A grid string is a comma list (``325,408``) or an inclusive linear range ``start:stop:count``
(``100:800:701``).  Each number is a plain decimal (``325``, ``-0.5``, ``1e3``): no spaces
inside it, no ``inf`` or ``nan``.  A range's count is checked against :data:`MAX_GRID_POINTS`
(or the caller's limit) before any array is allocated.
"""

from __future__ import annotations

import math
import re

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.errors import InputError
from shakerctl.model.ranges import RANGES, Range

CPM_TO_RAD_S = 2.0 * math.pi / 60.0
#: the most grid points one command computes unless its ``--max-points`` raises the limit
#: (50,000 points as JSON take about 6 s and 300 MB, and give 15 MB of text)
MAX_GRID_POINTS = 50_000

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_COUNT = re.compile(r"\d+")
_HELP = "give a comma list (325,408) or a range start:stop:count (100:800:701)"


def cpm_to_rad_s(freq_cpm: ArrayLike) -> NDArray[np.float64]:
    """Crank speed in cycles per minute to angular frequency in rad/s."""
    return np.asarray(freq_cpm, dtype=float) * CPM_TO_RAD_S


def rad_s_to_cpm(omega_rad_s: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(omega_rad_s, dtype=float) / CPM_TO_RAD_S


def _number(token: str, text: str, what: str) -> float:
    t = token.strip()
    if t == "":
        raise InputError(f"{what}: empty value in {text!r}; {_HELP}")
    if _NUMBER.fullmatch(t) is None:
        if _NUMBER.fullmatch(re.sub(r"\s+", "", t)) is not None:
            raise InputError(f"{what}: a space inside the number {t!r} in {text!r}; separate "
                             "values with commas")
        bare = split_freq_unit(t)[0]
        if what == "--freq" and bare != t and _NUMBER.fullmatch(bare) is not None:
            raise InputError(f"{what}: a unit after {t!r} in {text!r}; give the unit once, "
                             "after the last value (325,408rpm or 5:10:6hz)")
        raise InputError(f"{what}: cannot read {t!r} in {text!r} as a number; {_HELP}")
    v = float(t)
    if not math.isfinite(v):
        raise InputError(f"{what}: {t!r} is not a finite number")
    return v


def grid_size(text: str, what: str) -> int:
    """The number of values of a grid string, found without building it.

    Raises :class:`InputError` naming ``what`` when the string is malformed.
    """
    t = text.strip()
    if t == "":
        raise InputError(f"{what}: empty value; {_HELP}")
    if ":" in t:
        parts = t.split(":")
        if len(parts) != 3:
            raise InputError(f"{what}: cannot read {text!r}; {_HELP}")
        count = parts[2].strip()
        if _COUNT.fullmatch(count) is None:
            raise InputError(f"{what}: the count {count!r} in {text!r} must be a whole number "
                             "of points (1 or more)")
        n = int(count) if len(count) < 20 else 10**19
        if n < 1:
            raise InputError(f"{what}: the count in {text!r} must be 1 or more")
        return n
    return t.count(",") + 1


def parse_grid(text: str, what: str, *, rng: Range | None = None, scale: float = 1.0,
               max_points: int = MAX_GRID_POINTS) -> NDArray[np.float64]:
    """Parse a grid string (``a,b,c`` or ``start:stop:count``) into an array.

    Parameters
    ----------
    text
        The grid string.
    what
        The option it came from (``--freq``), named in every message.
    rng
        If given, every value times ``scale`` must lie in this plausible range.
    scale
        Factor applied to the values (a unit conversion) before ``rng`` is checked.
    max_points
        A grid with more values is refused before it is allocated.

    Raises
    ------
    InputError
        Malformed, empty, a space inside a number, not finite, too many points, or outside
        ``rng``.
    """
    n = grid_size(text, what)
    if n > max_points:
        shown = f"{n:,}" if n < 10**19 else "more than 10^19"
        raise InputError(f"{what}: {shown} values requested, above the limit of "
                         f"{max_points:,} grid points (--max-points raises it)")
    t = text.strip()
    if ":" in t:
        start_s, stop_s, _ = t.split(":")
        grid = np.linspace(_number(start_s, text, what), _number(stop_s, text, what), n)
    else:
        grid = np.asarray([_number(v, text, what) for v in t.split(",")], dtype=float)
    grid = grid * scale
    if rng is not None:
        for v in sorted({float(grid.min()), float(grid.max())}):
            rng.check(v, what=what)
    return np.asarray(grid, dtype=float)


def split_freq_unit(text: str) -> tuple[str, float]:
    """A frequency grid string without its unit suffix, and the factor to cpm.

    ``rad/s`` and ``hz`` convert, ``cpm``, its synonym ``rpm`` (or no suffix) do not; case is
    ignored and a space may stand before the suffix.
    """
    t = text.strip()
    for suffix, factor in (("rad/s", 1.0 / CPM_TO_RAD_S), ("hz", 60.0), ("cpm", 1.0),
                           ("rpm", 1.0)):
        if t.lower().endswith(suffix):
            return t[: -len(suffix)].rstrip(), factor
    return t, 1.0


def parse_freq(text: str, *, max_points: int = MAX_GRID_POINTS) -> NDArray[np.float64]:
    """Frequencies in cpm (suffix ``cpm``, ``rpm`` or none); a suffix ``rad/s`` or ``hz``
    converts (e.g. ``30:60:31rad/s``).

    The values must lie in the plausible crank-speed range ``RANGES["freq_cpm"]``.
    """
    t, scale = split_freq_unit(text)
    return parse_grid(t, "--freq", rng=RANGES["freq_cpm"], scale=scale, max_points=max_points)
