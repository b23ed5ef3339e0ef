"""shakerctl: design tool for variable-stroke inertia tree shakers, after Kramer (1967)."""

__version__ = "0.1.0"
