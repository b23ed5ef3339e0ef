"""From a network and its effects to a batch :class:`~shakerctl.solvers.dynamics.Model`.

The machine's network is assembled (:func:`shakerctl.model.assembly.assemble`, the beam's body
kept as a coordinate; every body a coordinate when an effect replaces the rigid crank by a
contact law), the effects are placed on the elements they act on (:func:`split_effects`), the
state layout is chosen (:func:`layout`) and the per-point matrices of the equations of
:mod:`shakerctl.solvers.dynamics` are built once per distinct configuration of the batch.

A configuration's network, assembly, layout and matrices are pure functions of values that
compare and hash by value (frozen dataclasses of floats and strings), so they are kept in
bounded caches keyed by those values (:func:`_configuration`); the cached arrays are
read-only, and a batch's per-point matrices are fresh copies.  A model therefore depends only
on the arguments of :func:`build_model`, never on the calls before it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from shakerctl.effects.base import Effect
from shakerctl.effects.clearance import Clearance, contact_damping
from shakerctl.effects.fluid_compliance import FluidCompliance
from shakerctl.model.assembly import Assembly, assemble, incidence
from shakerctl.model.machine import Configuration
from shakerctl.model.network import Network, ValveDashpot
from shakerctl.solvers.dynamics import FArray, Layout, Model

_BASE = Effect()


def split_effects(effect: Effect | Sequence[Effect] | None) -> dict[str, Effect]:
    """Effects by slot (``kinematics``, ``link``, ``damper``); missing slots are baseline.
    Two effects on the same element are refused (their laws do not compose)."""
    if effect is None:
        effs: tuple[Effect, ...] = ()
    elif isinstance(effect, Effect):
        effs = (effect,)
    else:
        effs = tuple(effect)
    slots: dict[str, Effect] = {}
    for e in effs:
        if e.slot in slots:
            raise ValueError(f"effects {slots[e.slot].name!r} and {e.name!r} both act on the "
                             f"{e.slot} element and cannot be combined")
        slots[e.slot] = e
    return slots


def layout(asm: Assembly, net: Network, contact: bool, maxwell: bool) -> Layout:
    n = asm.n
    rows: list[tuple[str, FArray]] = [(f"x_{net.beam}", asm.t[asm.index(net.beam)])]
    if contact:
        c = net.crank
        rows.append((f"e_{c.name}", incidence(asm, c.a, c.b) @ asm.t))
    for el in net.elements:
        if hasattr(el, "stiffness_lb_in"):
            rows.append((f"x_{el.name}", incidence(asm, el.a, el.b) @ asm.t))
    chosen: list[tuple[str, FArray]] = []
    for name, row in rows:
        trial = np.array([r for _, r in chosen] + [row])
        if np.linalg.matrix_rank(trial) > len(chosen):
            chosen.append((name, row))
    w = np.array([r for _, r in chosen])
    r = len(chosen)
    names = [nm.replace(" ", "_") for nm, _ in chosen] + [f"v_{b}" for b in asm.coords]
    valve = next((el for el in net.elements if isinstance(el, ValveDashpot)), None)
    ns = r + n + (1 if maxwell else 0)
    vr_row = np.zeros(ns)
    vr_ud = 0.0
    if valve is not None:
        g = incidence(asm, valve.a, valve.b)
        vr_row[r:r + n] = -(g @ asm.t)
        vr_ud = -float(g @ asm.e)
        if maxwell:
            names.append(f"s_{valve.name}".replace(" ", "_"))
    link = va = vb = -1
    if contact:
        link = 1
        va = r + asm.coords.index(net.crank.a)
        vb = r + asm.coords.index(net.crank.b)
    return Layout(tuple(names), asm.bodies, net.beam, w, asm.coords, 0,
                  r + asm.coords.index(net.beam), link, va, vb, valve, vr_row, vr_ud,
                  ns - 1 if maxwell else -1)


def _matrices(asm: Assembly, net: Network, lay: Layout, contact: bool
              ) -> tuple[FArray, FArray, FArray, FArray, float, float]:
    """``a``, ``g``, ``col_valve``, ``col_link`` and the inverse reduced masses of one point."""
    n, r, ns = asm.n, lay.w.shape[0], len(lay.names)
    minv = np.linalg.inv(asm.m)
    lmat = asm.k @ np.linalg.pinv(lay.w)
    a = np.zeros((ns, ns))
    a[:r, r:r + n] = lay.w
    a[r:r + n, :r] = -minv @ lmat
    a[r:r + n, r:r + n] = -minv @ asm.c
    g = np.zeros((ns, 3))
    g[r:r + n, 0] = minv @ asm.f0
    g[r:r + n, 1] = minv @ asm.f1
    g[r:r + n, 2] = minv @ asm.f2
    col_valve = np.zeros(ns)
    inv_v = math.nan
    if lay.valve is not None:
        tg = asm.t.T @ incidence(asm, lay.valve.a, lay.valve.b)
        col_valve[r:r + n] = minv @ tg
        inv_v = float(tg @ minv @ tg)
    col_link = np.zeros(ns)
    inv_l = math.nan
    if contact:
        gc = asm.t.T @ incidence(asm, net.crank.a, net.crank.b)
        col_link[r:r + n] = -(minv @ gc)
        inv_l = float(gc @ minv @ gc)
    return a, g, col_valve, col_link, inv_v, inv_l


def build_model(plants: Sequence[Configuration],
                damping: ArrayLike | None, effect: Effect | Sequence[Effect] | None,
                effect_params: Mapping[str, ArrayLike] | None = None,
                _rigid: bool = False) -> Model:
    """Batch model of one network at many points (one plant per point).

    Parameters
    ----------
    plants
        per point, a :class:`~shakerctl.model.machine.Configuration`; every point has the
        same network layout and crank throw.
    damping
        the valve's coefficient per point (``None`` for a machine without a valve).
    effect
        ``None``, one effect or effects on different elements.
    effect_params
        per-point values (arrays ``(n,)``) of the effects' parameters that may vary within a
        batch (each effect's parameters marked ``per_point``), overriding the instances'
        values.
    """
    slots = split_effects(effect)
    effs = tuple(slots.values())
    # a batch repeats a few configurations, often as the same objects: each object's
    # configuration is looked up once (a value's hash recurses through its network)
    by_object: dict[int, tuple[Network, float, float]] = {}
    nets = []
    for p in plants:
        cfg = by_object.get(id(p))
        if cfg is None:
            cfg = by_object[id(p)] = _extended_of(p, effs)
        nets.append(cfg)
    unique = dict.fromkeys(by_object.values())
    net0 = nets[0][0]
    shape = _shape(net0)
    if any(_shape(nt) != shape for nt, _, _ in unique):
        raise ValueError("a batch must hold one machine layout")
    r = net0.crank_throw_in
    if any(nt.crank_throw_in != r for nt, _, _ in unique):
        raise ValueError("a batch must share the crank throw")
    if "damper" in slots and not net0.has_valve:
        raise ValueError(f"effect {slots['damper'].name!r} acts on a valve dashpot and this "
                         "machine has none")
    damper = slots.get("damper", _BASE)
    maxwell = isinstance(damper, FluidCompliance) and not damper.is_off()
    link = slots.get("link")
    clear = link if isinstance(link, Clearance) and not link.is_off() and not _rigid else None
    contact = clear is not None
    b = len(nets)
    per = _per_point_values(slots, effect_params, b, contact, maxwell)
    asms: dict[tuple[Network, float, float], tuple[Assembly, tuple[object, ...]]] = {}
    cols: dict[str, list[object]] = {k: [] for k in ("a", "g", "cv", "cl", "iv", "il")}
    lay: Layout | None = None
    for key in unique:
        asm, own, mats = _configuration(key, contact, maxwell)
        if lay is None:
            lay = own
        elif own.names != lay.names:
            mats = _matrices(asm, key[0], lay, contact)
        asms[key] = (asm, mats)
    per_object = {id(cfg): asms[cfg][1] for cfg in by_object.values()}
    for key in nets:
        for name, v in zip(cols, per_object[id(key)], strict=True):
            cols[name].append(v)
    assert lay is not None
    asm0 = next(iter(asms.values()))[0]
    if not net0.has_valve:
        coeff = np.full(b, np.nan)
    elif damping is None:
        raise ValueError("a machine with a valve needs the valve's coefficient per point")
    else:
        coeff = np.broadcast_to(np.asarray(damping, float), (b,)).copy()
    inv_l = np.array(cols["il"], float)
    cc = (contact_damping(per["contact_stiffness_lb_in"], 1.0 / inv_l) if contact
          else np.zeros(b))
    return Model(lay, slots.get("kinematics", _BASE), damper, clear, maxwell, r,
                 np.stack(cols["a"], axis=-1), np.stack(cols["g"], axis=-1),  # type: ignore[arg-type]
                 np.stack(cols["cv"], axis=-1), np.stack(cols["cl"], axis=-1),  # type: ignore[arg-type]
                 np.array(cols["iv"], float), inv_l, coeff,
                 per["hydraulic_stiffness_lb_in"], per["gap_in"], per["contact_stiffness_lb_in"],
                 cc, per["friction_lb"], asm0.t, asm0.e,
                 build_model(plants, damping, effect, _rigid_params(effect_params), True)
                 if contact else None)


def _rigid_params(given: Mapping[str, ArrayLike] | None) -> dict[str, ArrayLike]:
    contact = {p.name for p in Clearance.parameters if p.per_point}
    return {k: v for k, v in (given or {}).items() if k not in contact}


def _read_only(*arrays: object) -> None:
    for a in arrays:
        if isinstance(a, np.ndarray):
            a.flags.writeable = False


@functools.lru_cache(maxsize=1024)
def _configuration_cached(cfg: tuple[Network, float, float], contact: bool, maxwell: bool
                          ) -> tuple[Assembly, Layout, tuple[FArray, FArray, FArray, FArray,
                                                             float, float]]:
    net, k, w = cfg
    asm = assemble(net, k, w, keep=net.beam, crank_rigid=not contact)
    lay = layout(asm, net, contact, maxwell)
    mats = _matrices(asm, net, lay, contact)
    _read_only(*vars(asm).values(), lay.w, lay.vr_row, *mats)
    return asm, lay, mats


def _configuration(cfg: tuple[Network, float, float], contact: bool, maxwell: bool
                   ) -> tuple[Assembly, Layout, tuple[FArray, FArray, FArray, FArray,
                                                      float, float]]:
    """The assembly of one configuration, its own state layout and its matrices
    (:func:`_matrices`), cached by value (read-only arrays)."""
    try:
        return _configuration_cached(cfg, contact, maxwell)
    except TypeError:  # a value that does not hash: built afresh
        net, k, w = cfg
        asm = assemble(net, k, w, keep=net.beam, crank_rigid=not contact)
        lay = layout(asm, net, contact, maxwell)
        return asm, lay, _matrices(asm, net, lay, contact)


@functools.lru_cache(maxsize=1024)
def _extended_cached(p: Configuration, effects: tuple[Effect, ...]
                     ) -> tuple[Network, float, float]:
    return extended_configuration(p, effects)


def _extended_of(p: Configuration, effects: tuple[Effect, ...]
                 ) -> tuple[Network, float, float]:
    """:func:`_extended` of a configuration, cached by value."""
    try:
        return _extended_cached(p, effects)
    except TypeError:  # a value that does not hash: built afresh
        return extended_configuration(p, effects)


def extended_configuration(p: Configuration, effects: Iterable[Effect]
                           ) -> tuple[Network, float, float]:
    """The configuration's network with every effect's elements
    (:meth:`Effect.extend_configuration`, told the configuration's added weight), its beam
    spring and its added weight."""
    net = p.network
    for e in effects:
        net = e.extend_configuration(net, p.added_weight_lb)
    return net, p.k, p.added_weight_lb


def _shape(net: Network) -> tuple[object, ...]:
    return (tuple(b.name for b in net.bodies),
            tuple((type(e).__name__, e.name, e.a, e.b) for e in net.elements), net.beam)


def _per_point_values(slots: Mapping[str, Effect], given: Mapping[str, ArrayLike] | None,
                      b: int, contact: bool, maxwell: bool) -> dict[str, FArray]:
    """Every per-point parameter of the effects present, from the instances or ``given``."""
    out = {"gap_in": np.zeros(b), "contact_stiffness_lb_in": np.full(b, np.inf),
           "hydraulic_stiffness_lb_in": np.full(b, np.inf), "friction_lb": np.zeros(0)}
    present = set()
    for e in slots.values():
        if (e.slot == "link" and not contact) or (isinstance(e, FluidCompliance)
                                                  and not maxwell):
            continue
        for par in e.parameters:
            if par.per_point:
                out[par.name] = np.full(b, float(getattr(e, par.name)))
                present.add(par.name)
    for name, values in (given or {}).items():
        if name not in out:
            raise ValueError(f"no per-point parameter {name!r} (per-point: "
                             f"{', '.join(sorted(out))})")
        if name not in present:
            raise ValueError(f"per-point {name!r} given but its effect is not in the model")
        out[name] = np.broadcast_to(np.asarray(values, float), (b,)).copy()
    return out
