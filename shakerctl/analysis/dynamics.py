"""The nonlinear equations of motion, built from the same :class:`Plant` as the linear model.

Coordinates (absolute displacements, in): housing ``x1`` (M1), boom/slide ``x2`` (M2), rod and
beam ``x3`` (M3, variable machine).  The crank ``u(t)`` (effect slot *kinematics*), the crank
link between M1 and M2 (slot *link*: rigid ``x2 - x1 = u``, or the clearance contact law) and
the damper between M2 and M3 (slot *damper*: ``C v``, ``C v + F_c tanh(v/v_eps)``, ``c2 v|v|``
or the Maxwell element) are taken from the effects; the beam spring ``K`` and the structural
damping ``c_b`` act on the beam mass.  States (absolute positions that no force depends on are
left out, so the steady state is an isolated periodic orbit):

* constant, rigid -- states ``x2, v2``: ``Mt v2' = M1 u'' - c_b v2 - K x2``;
* constant, clearance -- ``e, v1, x2, v2`` (``e = x2 - x1``): ``M1 v1' = f``,
  ``M2 v2' = -f - c_b v2 - K x2``;
* variable, rigid -- ``v2, x3, v3``: ``Mt v2' = M1 u'' - F``, ``M3 v3' = F - c_b v3 - K x3``;
* variable, clearance -- ``e, v1, v2, x3, v3``: ``M1 v1' = f``, ``M2 v2' = -f - F``,
  ``M3 v3' = F - c_b v3 - K x3``;
* with ``fluid_compliance`` one more state ``s`` (last): ``F = k_h s``, ``s' = v2 - v3 - F/C``.

``Mt = M1 + M2``; the rigid rows are Kramer (1967), Eq. 6 and 14-15 with ``c_b`` added (the
same equations as :mod:`shakerctl.model.linear`), ``f`` the link force of
:mod:`shakerctl.effects.clearance` at ``d = e - u``, ``F`` the damper force at
``v = v2 - v3``.  Every function here is vectorised over a batch of points: a state array has
shape ``(n_states, batch)`` and each parameter broadcasts against ``(batch,)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.effects.base import Effect
from shakerctl.effects.clearance import CONTACT_DAMPING_RATIO, Clearance
from shakerctl.effects.coulomb_friction import CoulombFriction
from shakerctl.effects.fluid_compliance import FluidCompliance
from shakerctl.model.params import Plant

FArray = NDArray[np.float64]
_BASE = Effect()


def split_effects(effect: Effect | Sequence[Effect] | None) -> dict[str, Effect]:
    """Effects by slot (``kinematics``, ``link``, ``damper``); missing slots are baseline."""
    if effect is None:
        effs: tuple[Effect, ...] = ()
    elif isinstance(effect, Effect):
        effs = (effect,)
    else:
        effs = tuple(effect)
    slots: dict[str, Effect] = {}
    for e in effs:
        if e.slot in slots:
            raise ValueError(f"effects {slots[e.slot].name!r} and {e.name!r} both fill the "
                             f"{e.slot} slot and cannot be combined")
        slots[e.slot] = e
    return slots


@dataclass(frozen=True)
class Model:
    """Structure (shared by the whole batch) and per-point parameters (arrays ``(batch,)``)."""

    machine: str
    kin: Effect
    damper: Effect
    clearance: Clearance | None
    maxwell: bool
    m1: FArray
    m2: FArray
    m3: FArray
    k: FArray
    cb: FArray
    r: float
    coeff: FArray            # per-point damper coefficient (C, or c2)
    k_h: FArray              # hydraulic stiffness (inf when absent)
    gap: FArray
    kc: FArray
    cc: FArray               # contact damping
    fric: FArray = field(default_factory=lambda: np.zeros(0))  # Coulomb friction per point

    @cached_property
    def law(self) -> Effect:
        """The damper effect with its per-point parameters (Coulomb friction per point)."""
        if isinstance(self.damper, CoulombFriction) and self.fric.size:
            return replace(self.damper, friction_lb=self.fric)  # type: ignore[arg-type]
        return self.damper

    @cached_property
    def inv(self) -> dict[str, FArray]:
        """Reciprocal masses and half gap, precomputed for :func:`rhs`."""
        return {"m1": 1.0 / self.m1, "m2": 1.0 / self.m2, "m3": 1.0 / self.m3,
                "mt": 1.0 / (self.m1 + self.m2), "half_gap": 0.5 * self.gap,
                "neg_half_gap": -0.5 * self.gap,
                "nan": np.full(self.m1.shape, np.nan)}

    @property
    def n_states(self) -> int:
        n = 2 if self.machine == "constant" else 3
        return n + (2 if self.clearance is not None else 0) + (1 if self.maxwell else 0)

    @property
    def state_names(self) -> list[str]:
        if self.machine == "constant":
            names = ["x2", "v2"] if self.clearance is None else ["e", "v1", "x2", "v2"]
        else:
            names = ["v2", "x3", "v3"] if self.clearance is None else ["e", "v1", "v2", "x3",
                                                                        "v3"]
        return names + (["s"] if self.maxwell else [])

    @property
    def beam_x(self) -> int:
        return self.state_names.index("x2" if self.machine == "constant" else "x3")

    @property
    def beam_v(self) -> int:
        return self.beam_x + 1

    def is_linear(self) -> bool:
        if self.clearance is not None and not self.clearance.is_off():
            return False
        return self.damper.linear or self.damper.is_off()

    def take(self, idx: NDArray[np.intp]) -> Model:
        """The same model restricted to the batch columns ``idx``."""
        kw = {f: getattr(self, f)[idx] for f in PER_POINT if getattr(self, f).size}
        return replace(self, **kw)  # type: ignore[arg-type]

    def tile(self, reps: int) -> Model:
        """The model with its batch repeated ``reps`` times (``np.tile`` order)."""
        kw = {f: np.tile(getattr(self, f), reps) for f in PER_POINT if getattr(self, f).size}
        return replace(self, **kw)  # type: ignore[arg-type]


PER_POINT = ("m1", "m2", "m3", "k", "cb", "coeff", "k_h", "gap", "kc", "cc", "fric")
PER_POINT_PARAMS = {"gap_in": "gap", "contact_stiffness_lb_in": "kc", "friction_lb": "fric",
                    "hydraulic_stiffness_lb_in": "k_h"}


def build_model(plants: Sequence[Plant], damping: FArray | None,
                effect: Effect | Sequence[Effect] | None,
                effect_params: Mapping[str, ArrayLike] | None = None) -> Model:
    """Batch model of ``plants`` (one per point, same machine and crank throw).

    ``effect_params`` optionally gives per-point values (arrays ``(n,)``) of the effects'
    global parameters, overriding the instances' values: ``gap_in``,
    ``contact_stiffness_lb_in``, ``friction_lb``, ``hydraulic_stiffness_lb_in`` (the
    effect must be present; ``rod_length_in`` cannot vary within a batch).
    """
    machine = plants[0].machine
    if any(p.machine != machine for p in plants):
        raise ValueError("a batch must hold one machine")
    r = plants[0].crank_throw_in
    if any(p.crank_throw_in != r for p in plants):
        raise ValueError("a batch must share the crank throw")
    slots = split_effects(effect)
    for e in slots.values():
        if machine not in e.machines:
            raise ValueError(f"effect {e.name!r} does not apply to the {machine} machine")
    n = len(plants)
    m1 = np.array([p.m1 for p in plants], float)
    m2 = np.array([p.m2 for p in plants], float)
    m3 = np.array([p.m3 if p.m3 is not None else np.nan for p in plants], float)
    if machine == "variable":
        if damping is None:
            raise ValueError("the variable machine needs a damping coefficient per point")
        coeff = np.broadcast_to(np.asarray(damping, float), (n,)).copy()
    else:
        coeff = np.full(n, np.nan)
    damper = slots.get("damper", _BASE)
    maxwell = isinstance(damper, FluidCompliance) and not damper.is_off()
    k_h = np.full(n, damper.hydraulic_stiffness_lb_in if maxwell else np.inf)  # type: ignore[attr-defined]
    link = slots.get("link")
    clear = link if isinstance(link, Clearance) and not link.is_off() else None
    if clear is not None:
        gap = np.full(n, clear.gap_in)
        kc = np.full(n, clear.contact_stiffness_lb_in)
        cc = np.array([clear.contact_damping(a, b) for a, b in zip(m1, m2, strict=True)])
    else:
        gap, kc, cc = np.zeros(n), np.full(n, np.inf), np.zeros(n)
    fric = np.full(n, damper.friction_lb) if isinstance(damper, CoulombFriction) \
        else np.zeros(0)  # type: ignore[attr-defined]
    arrays = {"gap": gap, "kc": kc, "k_h": k_h, "fric": fric}
    present = {"gap": clear is not None, "kc": clear is not None, "k_h": maxwell,
               "fric": fric.size > 0}
    for name, values in (effect_params or {}).items():
        if name not in PER_POINT_PARAMS:
            raise ValueError(f"no per-point parameter {name!r} (per-point: "
                             f"{', '.join(PER_POINT_PARAMS)})")
        field_name = PER_POINT_PARAMS[name]
        if not present[field_name]:
            raise ValueError(f"per-point {name!r} given but its effect is not in the model")
        arrays[field_name] = np.broadcast_to(np.asarray(values, float), (n,)).copy()
    if clear is not None and effect_params and "contact_stiffness_lb_in" in effect_params:
        cc = 2.0 * CONTACT_DAMPING_RATIO * np.sqrt(arrays["kc"] * m1 * m2 / (m1 + m2))
    return Model(machine, slots.get("kinematics", _BASE), damper, clear, maxwell, m1, m2, m3,
                 np.array([p.k for p in plants], float),
                 np.array([p.c_beam for p in plants], float), r, coeff, arrays["k_h"],
                 arrays["gap"], arrays["kc"], cc, arrays["fric"])


CrankValues = tuple[float | FArray, float | FArray, float | FArray]


def crank(model: Model, t: FArray, omega: FArray,
          cv: CrankValues | None = None) -> tuple[FArray, FArray, FArray]:
    """``u, u', u''`` at times ``t`` (broadcasting with ``omega``).

    ``cv`` optionally gives ``(u, du/dphi, d2u/dphi2)`` precomputed at the (common) phase
    ``omega t`` of every column -- the fixed-step integrator's nodes are at the same phases
    for every point of a batch.
    """
    if cv is None:
        u, du, d2u = model.kin.crank(omega * t, model.r)
    else:
        u, du, d2u = cv  # type: ignore[assignment]
    return u, du * omega, d2u * omega**2


def link_error(model: Model, t: FArray, x: FArray, omega: FArray,
               cv: CrankValues | None = None) -> tuple[FArray, FArray]:
    """Link error ``d = x2 - x1 - u`` and its rate (clearance models)."""
    u, ud, _ = crank(model, t, omega, cv)
    v2 = x[3] if model.machine == "constant" else x[2]
    return x[0] - u, v2 - x[1] - ud


def contact_mode(model: Model, d: FArray) -> NDArray[np.int8]:
    """``+1`` / ``-1`` in contact on either side of the gap, ``0`` inside it."""
    inv = model.inv
    return np.asarray((d > inv["half_gap"]).view(np.int8)
                      - (d < inv["neg_half_gap"]).view(np.int8))


def rhs(model: Model, t: FArray, x: FArray, omega: FArray,
        mode: NDArray[np.int8] | None = None,
        cv: CrankValues | None = None) -> tuple[FArray, FArray]:
    """State derivative ``x'`` (shape of ``x``) and the piston relative velocity ``v2 - v3``.

    ``x`` has shape ``(n_states, batch)``; ``t`` and ``omega`` broadcast to ``(batch,)``.
    ``mode`` (clearance models) freezes the contact state (:func:`contact_mode`) instead of
    taking it from ``x``: within a mode the link law is linear (the shooting solver steps
    mode by mode and locates the switches).  ``cv``: see :func:`crank`.
    """
    u, ud, udd = crank(model, t, omega, cv)
    k, cb = model.k, model.cb
    inv = model.inv
    out = np.empty_like(x)
    if model.clearance is not None:
        e, v1 = x[0], x[1]
        d = e - u
        md = contact_mode(model, d) if mode is None else mode
        v2_link = x[3] if model.machine == "constant" else x[2]
        # Kelvin-Voigt while in contact (Clearance.link_force), nothing inside the gap
        f = (md != 0) * (model.kc * (d - md * inv["half_gap"])
                         + model.cc * (v2_link - v1 - ud))
        if model.machine == "constant":
            x2, v2 = x[2], x[3]
            out[0] = v2 - v1
            out[1] = f * inv["m1"]
            out[2] = v2
            out[3] = (-f - cb * v2 - k * x2) * inv["m2"]
            return out, inv["nan"]
        v2, x3, v3 = x[2], x[3], x[4]
        vr = v2 - v3
        fd = _damper(model, x, vr)
        out[0] = v2 - v1
        out[1] = f * inv["m1"]
        out[2] = (-f - fd) * inv["m2"]
        out[3] = v3
        out[4] = (fd - cb * v3 - k * x3) * inv["m3"]
        if model.maxwell:
            out[5] = vr - fd / model.coeff
        return out, vr
    if model.machine == "constant":
        x2, v2 = x[0], x[1]
        out[0] = v2
        out[1] = (model.m1 * udd - cb * v2 - k * x2) * inv["mt"]
        return out, inv["nan"]
    v2, x3, v3 = x[0], x[1], x[2]
    vr = v2 - v3
    fd = _damper(model, x, vr)
    out[0] = (model.m1 * udd - fd) * inv["mt"]
    out[1] = v3
    out[2] = (fd - cb * v3 - k * x3) * inv["m3"]
    if model.maxwell:
        out[3] = vr - fd / model.coeff
    return out, vr


def _damper(model: Model, x: FArray, vr: FArray) -> FArray:
    if model.maxwell:
        return model.k_h * x[-1]
    return model.law.damper_force(vr, model.coeff)


def fastest_rates(model: Model, omega: FArray, v_rel_amp: FArray) -> tuple[FArray, FArray]:
    """Fastest local rates (1/s) per point, for the step size: ``(oscillatory, decaying)``.

    Oscillatory (accuracy-limited): the contact frequency ``sqrt(k_c / m_r)`` and the Maxwell
    spring's ``sqrt(k_h / m_r)``.  Decaying (stability-limited, real eigenvalues): the damper's
    ``dF/dv / m_r`` at rest and at the expected relative velocity (friction: ``F_c / v_eps``)
    and the Maxwell relaxation ``k_h / C``.
    """
    osc = np.asarray(omega, float) * np.ones_like(model.k)
    dec = np.zeros_like(model.k)
    if model.clearance is not None:
        mr = model.m1 * model.m2 / (model.m1 + model.m2)
        osc = np.maximum(osc, np.sqrt(model.kc / mr))
        dec = np.maximum(dec, model.cc / mr)
    if model.machine == "variable":
        mslide = model.m2 if model.clearance is not None else model.m1 + model.m2
        mr = mslide * model.m3 / (mslide + model.m3)
        if model.maxwell:
            osc = np.maximum(osc, np.sqrt(model.k_h / mr))
            dec = np.maximum(dec, model.k_h / model.coeff + model.coeff / mr)
        else:
            slope = np.maximum(model.law.damper_slope(0.0, model.coeff),
                               model.law.damper_slope(v_rel_amp, model.coeff))
            dec = np.maximum(dec, slope / mr)
    return np.asarray(osc), np.asarray(dec)


def lowpass_frf(freq_hz: FArray, fc_hz: float, zeta: float) -> NDArray[np.complex128]:
    """2nd-order low-pass ``wf^2 / (s^2 + 2 zeta wf s + wf^2)`` at ``s = j 2 pi f``."""
    s = 1j * 2.0 * math.pi * np.asarray(freq_hz, float)
    wf = 2.0 * math.pi * fc_hz
    return np.asarray(wf**2 / (s**2 + 2.0 * zeta * wf * s + wf**2))
