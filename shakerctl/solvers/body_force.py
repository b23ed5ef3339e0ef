"""An external force on one body of the machine, as an input of a time-domain system.

A force ``F`` (lb) on a body enters the equations of motion
(:mod:`shakerctl.solvers.dynamics`) as ``M v' = ... + T' e_body F``: the states' rates per unit
force are the column ``M^-1 T' e_body`` on the coordinates' velocities (zero on the positions
and on an oil spring's deflection).  :class:`BodyForce` holds that column for every point of a
batch; :func:`shakerctl.solvers.timedomain.extended_system` takes it and adds one input a point
(``f_<body>``), so that a force law outside the model -- a nonlinear spring, a hand on the
beam -- can be closed around the machine with python-control's ``interconnect``.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15 (the equations of motion the force enters).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from shakerctl.effects.base import Effect
from shakerctl.model.assembly import assemble
from shakerctl.model.machine import Configuration
from shakerctl.solvers.build import extended_configuration, split_effects
from shakerctl.solvers.dynamics import FArray, Model


@dataclass(frozen=True, eq=False)
class BodyForce:
    """A force on the body ``body``: the states' rates per unit force, ``column``
    ``(n_states, batch)`` (1/(lb s) on the velocities' rows)."""

    body: str
    column: FArray

    @property
    def label(self) -> str:
        """The input's base name, ``f_<body>`` (spaces as underscores)."""
        return f"f_{self.body}".replace(" ", "_")

    @classmethod
    def on(cls, model: Model, plants: Sequence[Configuration],
           body: str | None = None,
           effect: Effect | Sequence[Effect] | None = None) -> BodyForce:
        """The force on ``body`` (default the beam's) of the batch ``model`` built by
        :func:`shakerctl.solvers.build.build_model` from ``plants`` and ``effect``.

        Parameters
        ----------
        model
            the batch.
        plants
            the model's points, as given to ``build_model``.
        body
            a body of the model's network that is one of its coordinates (the beam's always
            is).
        effect
            the effects the model was built with (they may add bodies).

        Returns
        -------
        BodyForce

        Raises
        ------
        ValueError
            when ``body`` is not a coordinate of the model, or the plants' assembly does not
            match the model's layout.
        """
        lay = model.layout
        name = lay.beam if body is None else body
        if name not in lay.keep_body:
            raise ValueError(f"{name!r} is not a coordinate of the model "
                             f"({', '.join(lay.keep_body)})")
        effs = tuple(split_effects(effect).values())
        r, ns = lay.w.shape[0], len(lay.names)
        out = np.zeros((ns, len(plants)))
        for i, p in enumerate(plants):
            net, k, w = extended_configuration(p, effs)
            asm = assemble(net, k, w, keep=net.beam, crank_rigid=model.clearance is None)
            if asm.coords != lay.keep_body:
                raise ValueError("the plants' assembly does not match the model's layout")
            out[r:r + asm.n, i] = np.linalg.solve(asm.m, asm.t[asm.index(name)])
        return cls(name, out)
