"""The equations of motion of any machine's network with its effects, for the time domain.

The machine's network (:mod:`shakerctl.model.network`) is assembled once
(:func:`shakerctl.model.assembly.assemble`) into ``M q'' + C q' + K q = F0 u + F1 u' + F2 u''``
over its independent coordinates ``q`` (``x = T q + e u`` gives every body; the beam's body is
always a coordinate).  The effects replace elements (:mod:`shakerctl.effects.base`): the
crank's kinematics ``u(phi)``; the crank link, rigid or a contact law between its two bodies
(then every body is a coordinate and the link's force enters as an element force); and the
valve dashpot's force law, viscous ``C v`` or an effect's law, or the Maxwell element of the
oil spring in series with it.  States::

    x = [p, v, s]

``p`` the positions that some force depends on (the beam's displacement first, then the crank
link's stretch when it is a contact, then the springs' stretches, each kept when independent of
the ones before: absolute positions that no force depends on are left out, so the steady state
is an isolated periodic orbit); ``v = q'`` the coordinates' velocities; ``s`` the oil spring's
deflection (with ``fluid_compliance``).  With ``K = L W`` (``p = W q``)::

    p' = W v
    M v' = -L p - C v + F0 u + F1 u' + F2 u'' + T' g_v F(v_rel) - g_c f(d, d')
    s' = v_rel - F / C,  F = k_h s                     (Maxwell element)

``g_v`` and ``g_c`` are the incidences of the valve dashpot and the contact link
(:func:`shakerctl.model.assembly.incidence`), ``v_rel = v_a - v_b`` the valve's relative
velocity, ``F`` the valve's force on its ``b`` end (the effect's
:meth:`~shakerctl.effects.base.Effect.damper_force`), ``d = x_b - x_a - u`` the link error and
``f`` its force on the link's ``a`` end (:func:`shakerctl.effects.clearance.contact_force`).
For the thesis's machines these are Kramer (1967), Eq. 6 and 14-15 with the beam damping
added (tests compare them with the closed forms).  Every function is vectorised over a batch of
points: a state array has shape ``(n_states, batch)``; the per-point matrices carry the batch
as their last axis.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.effects.base import Effect
from shakerctl.effects.clearance import Clearance, contact_damping, contact_force
from shakerctl.effects.fluid_compliance import FluidCompliance, maxwell_rates
from shakerctl.model.assembly import Assembly, assemble, incidence
from shakerctl.model.network import Network, ValveDashpot
from shakerctl.model.params import Plant

FArray = NDArray[np.float64]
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


@dataclass(frozen=True)
class Layout:
    """The state layout of one network under one set of effects (shared by a batch).

    ``w`` maps the coordinates to the position states (``p = W q``); ``keep_body`` names the
    body of each coordinate; ``beam_x``/``beam_v`` index the beam's position and velocity;
    ``link`` the contact link's position state (or -1), ``link_va``/``link_vb`` its ends'
    velocity states; ``valve`` the valve dashpot (or None) with ``vr_row``/``vr_ud``:
    ``v_rel = vr_row . x + vr_ud u'``.
    """

    names: tuple[str, ...]
    bodies: tuple[str, ...]
    beam: str
    w: FArray
    keep_body: tuple[str, ...]
    beam_x: int
    beam_v: int
    link: int
    link_va: int
    link_vb: int
    valve: ValveDashpot | None
    vr_row: FArray
    vr_ud: float
    maxwell: int


def _layout(asm: Assembly, net: Network, contact: bool, maxwell: bool) -> Layout:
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


@dataclass(frozen=True)
class Model:
    """A batch of points of one network with its effects: the structure (shared) and the
    per-point matrices and parameters (last axis the batch).

    ``a`` ``(n, n, B)`` and ``g`` ``(n, 3, B)``: the fixed linear elements,
    ``x' = a x + g [u, u', u'']`` without the valve and the contact; ``col_valve`` and
    ``col_link`` ``(n, B)``: the state derivative per unit valve force and per unit contact
    force; ``inv_mr_valve``/``inv_mr_link`` the inverse reduced masses the two elements see.
    ``coeff`` is the valve's coefficient per point (the viscous ``C``, or what the damper
    effect's law takes), updated in place by a simulation of a moving valve.
    """

    layout: Layout
    kin: Effect
    damper: Effect
    clearance: Clearance | None
    maxwell: bool
    r: float
    a: FArray
    g: FArray
    col_valve: FArray
    col_link: FArray
    inv_mr_valve: FArray
    inv_mr_link: FArray
    coeff: FArray
    k_h: FArray
    gap: FArray
    kc: FArray
    cc: FArray
    fric: FArray
    body_x: FArray    # (n_bodies, n): body displacement = body_x @ q + body_e u
    body_e: FArray
    rigid: Model | None = None  #: the same points with the crank link rigid (contact models)

    @property
    def n_states(self) -> int:
        return len(self.layout.names)

    @property
    def state_names(self) -> list[str]:
        return list(self.layout.names)

    @property
    def beam_x(self) -> int:
        return self.layout.beam_x

    @property
    def beam_v(self) -> int:
        return self.layout.beam_v

    @property
    def has_valve(self) -> bool:
        return self.layout.valve is not None

    @cached_property
    def law(self) -> Effect:
        """The valve's force law with its per-point parameters (seal friction per point)."""
        if self.fric.size and hasattr(self.damper, "friction_lb"):
            return replace(self.damper, friction_lb=self.fric)  # type: ignore[call-arg]
        return self.damper

    @cached_property
    def plan(self) -> Plan:
        """The structurally nonzero terms of the equations, for :func:`rhs`."""
        return _plan(self)

    @cached_property
    def half_gap(self) -> FArray:
        return np.asarray(0.5 * self.gap)

    def is_linear(self) -> bool:
        if self.clearance is not None and not self.clearance.is_off():
            return False
        return not self.has_valve or self.maxwell or self.damper.linear or self.damper.is_off()

    def take(self, idx: NDArray[np.intp]) -> Model:
        """The same model restricted to the batch columns ``idx``."""
        kw: dict[str, object] = {f: getattr(self, f)[..., idx] for f in PER_POINT
                                 if getattr(self, f).size}
        if self.rigid is not None:
            kw["rigid"] = self.rigid.take(idx)
        return replace(self, **kw)  # type: ignore[arg-type]

    def tile(self, reps: int) -> Model:
        """The model with its batch repeated ``reps`` times (``np.tile`` order)."""
        kw: dict[str, object] = {}
        for f in PER_POINT:
            v = getattr(self, f)
            if v.size:
                kw[f] = np.tile(v, (1,) * (v.ndim - 1) + (reps,))
        if self.rigid is not None:
            kw["rigid"] = self.rigid.tile(reps)
        return replace(self, **kw)  # type: ignore[arg-type]

    def with_coefficient(self, coeff: ArrayLike) -> Model:
        """The model with the valve's coefficient replaced (per point)."""
        c = np.broadcast_to(np.asarray(coeff, float), self.coeff.shape).copy()
        rigid = None if self.rigid is None else self.rigid.with_coefficient(c)
        return replace(self, coeff=c, rigid=rigid)

    def state_from_bodies(self, x_bodies: FArray, v_bodies: FArray,
                          s: FArray | None = None) -> FArray:
        """The state of this layout from every body's displacement and velocity
        (``(n_bodies, ...)``; ``s`` the oil spring's deflection): ``p = W q``, ``v = q'``."""
        lay = self.layout
        ix = [lay.bodies.index(b) for b in lay.keep_body]
        q = x_bodies[ix]
        rows = [np.tensordot(lay.w, q, axes=1), v_bodies[ix]]
        if self.maxwell:
            rows.append(np.asarray(s)[None])
        return np.concatenate(rows)

    def linear_matrices(self) -> tuple[FArray, FArray]:
        """``a`` and ``g`` with the valve's viscous coefficient (or its Maxwell element)
        folded in: the whole model when it is linear (:meth:`is_linear`, rigid link)."""
        a, g = self.a.copy(), self.g.copy()
        if not self.has_valve:
            return a, g
        lay = self.layout
        cv = self.col_valve
        one, zero = np.ones_like(self.coeff), np.zeros_like(self.coeff)
        if self.maxwell:
            # the Maxwell law's coefficients, read off the law at unit values
            m = lay.maxwell
            f_s, ds_s = maxwell_rates(zero, one, self.k_h, self.coeff)
            _, ds_v = maxwell_rates(one, zero, self.k_h, self.coeff)
            a[:, m, :] += cv * f_s
            a[m, :, :] += lay.vr_row[:, None] * ds_v
            a[m, m, :] += ds_s
            g[m, 1, :] += lay.vr_ud * ds_v
        else:
            # a linear law's force per unit relative velocity (the viscous C)
            c = (self.damper if self.damper.linear else _BASE).damper_force(one, self.coeff)
            a += cv[:, None, :] * lay.vr_row[None, :, None] * c
            g[:, 1, :] += cv * lay.vr_ud * c
        return a, g


PER_POINT = ("a", "g", "col_valve", "col_link", "inv_mr_valve", "inv_mr_link", "coeff", "k_h",
             "gap", "kc", "cc", "fric")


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


def build_model(plants: Sequence[Plant | tuple[Network, float, float]],
                damping: ArrayLike | None, effect: Effect | Sequence[Effect] | None,
                effect_params: Mapping[str, ArrayLike] | None = None,
                _rigid: bool = False) -> Model:
    """Batch model of one network at many points (one plant per point).

    Parameters
    ----------
    plants
        per point, a :class:`~shakerctl.model.params.Plant` or ``(network, spring_lb_in,
        added_weight_lb)``; every point has the same network layout and crank throw.
    damping
        the valve's coefficient per point (``None`` for a machine without a valve).
    effect
        ``None``, one effect or effects on different elements.
    effect_params
        per-point values (arrays ``(n,)``) of the effects' parameters that may vary within a
        batch (each effect's ``per_point``), overriding the instances' values.
    """
    unique = {p: _network(p) for p in dict.fromkeys(plants)}
    nets = [unique[p] for p in plants]
    net0 = nets[0][0]
    shape = _shape(net0)
    if any(_shape(nt) != shape for nt, _, _ in unique.values()):
        raise ValueError("a batch must hold one machine layout")
    r = net0.crank_throw_in
    if any(nt.crank_throw_in != r for nt, _, _ in unique.values()):
        raise ValueError("a batch must share the crank throw")
    slots = split_effects(effect)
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
    for key in nets:
        if key not in asms:
            net, k, w = key
            asm = assemble(net, k, w, keep=net.beam, crank_rigid=not contact)
            if lay is None:
                lay = _layout(asm, net, contact, maxwell)
            asms[key] = (asm, _matrices(asm, net, lay, contact))
        for name, v in zip(cols, asms[key][1], strict=True):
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
    return {k: v for k, v in (given or {}).items()
            if k not in Clearance.per_point}


def _network(p: Plant | tuple[Network, float, float]) -> tuple[Network, float, float]:
    if isinstance(p, Plant):
        return p.network, p.k, 0.0
    return p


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
        for name in e.per_point:
            out[name] = np.full(b, float(getattr(e, name)))
            present.add(name)
    for name, values in (given or {}).items():
        if name not in out:
            raise ValueError(f"no per-point parameter {name!r} (per-point: "
                             f"{', '.join(sorted(out))})")
        if name not in present:
            raise ValueError(f"per-point {name!r} given but its effect is not in the model")
        out[name] = np.broadcast_to(np.asarray(values, float), (b,)).copy()
    return out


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
    return u, du * omega, d2u * (omega * omega)


def link_error(model: Model, t: FArray, x: FArray, omega: FArray,
               cv: CrankValues | None = None) -> tuple[FArray, FArray]:
    """Link error ``d = x_b - x_a - u`` and its rate (contact models)."""
    lay = model.layout
    u, ud, _ = crank(model, t, omega, cv)
    return x[lay.link] - u, x[lay.link_vb] - x[lay.link_va] - ud


def contact_mode(model: Model, d: FArray) -> NDArray[np.int8]:
    """``+1`` / ``-1`` in contact on either side of the gap, ``0`` inside it."""
    h = model.half_gap
    return np.asarray((d > h).view(np.int8) - (d < -h).view(np.int8))


@dataclass(frozen=True)
class Plan:
    """The structurally nonzero entries of ``a``; the rows of ``col_valve`` and ``col_link``
    with their coefficients; the terms of ``v_rel`` (state index, coefficient)."""

    nz: NDArray[np.bool_]
    valve_rows: tuple[tuple[int, FArray], ...]
    link_rows: tuple[tuple[int, FArray], ...]
    vr_terms: tuple[tuple[int, float], ...]


def _plan(model: Model) -> Plan:
    ns = model.a.shape[0]
    vrow = model.layout.vr_row
    return Plan(np.any(model.a != 0, axis=2),
                tuple((i, model.col_valve[i]) for i in range(ns)
                      if np.any(model.col_valve[i] != 0)),
                tuple((i, model.col_link[i]) for i in range(ns)
                      if np.any(model.col_link[i] != 0)),
                tuple((int(j), float(vrow[j])) for j in np.flatnonzero(vrow)))


def valve_velocity(model: Model, x: FArray, ud: FArray | float) -> FArray:
    """``v_rel = v_a - v_b`` across the valve dashpot (NaN without one)."""
    lay = model.layout
    out = np.full(x.shape[1:], np.nan if lay.valve is None else 0.0)
    if lay.valve is not None:
        for j, c in model.plan.vr_terms:
            out += c * x[j]
        if lay.vr_ud != 0.0:
            out += lay.vr_ud * np.asarray(ud)
    return out


def rhs(model: Model, t: FArray, x: FArray, omega: FArray,
        mode: NDArray[np.int8] | None = None,
        cv: CrankValues | None = None) -> tuple[FArray, FArray]:
    """State derivative ``x'`` (shape of ``x``) and the valve's relative velocity.

    ``x`` has shape ``(n_states, batch)``; ``t`` and ``omega`` broadcast to ``(batch,)``.
    ``mode`` (contact models) freezes the contact state (:func:`contact_mode`) instead of
    taking it from ``x``: within a mode the link law is linear (the shooting solver steps
    mode by mode and locates the switches).  ``cv``: see :func:`crank`.
    """
    u, ud, udd = crank(model, t, omega, cv)
    plan = model.plan
    out = np.empty(x.shape)
    lay = model.layout
    vr = np.empty(x.shape[1])
    _linear_part(model.a, model.g, plan.nz, np.ascontiguousarray(x, dtype=float), _vec(u),
                 _vec(ud), _vec(udd), lay.vr_row, lay.vr_ud, out, vr)
    if lay.valve is None:
        vr[:] = np.nan
    else:
        if model.maxwell:
            force, out[lay.maxwell] = maxwell_rates(vr, x[lay.maxwell], model.k_h, model.coeff)
        else:
            force = model.law.damper_force(vr, model.coeff)
        for i, c in plan.valve_rows:
            out[i] += c * force
    if model.clearance is not None:
        d = x[lay.link] - u
        dd = x[lay.link_vb] - x[lay.link_va] - ud
        md = contact_mode(model, d) if mode is None else mode
        f = contact_force(d, dd, md, model.half_gap, model.kc, model.cc)
        for i, c in plan.link_rows:
            out[i] += c * f
    return out, vr


def _vec(v: FArray | float) -> FArray:
    return np.asarray(v, dtype=float).reshape(-1)


@numba.njit(cache=True)
def _linear_part(a: FArray, g: FArray, nz: NDArray[np.bool_], x: FArray, u: FArray,
                 ud: FArray, udd: FArray, vr_row: FArray, vr_ud: float, out: FArray,
                 vr: FArray) -> None:  # pragma: no cover - compiled
    """``out = a x + g [u, u', u'']`` (the structurally nonzero ``a[i, j]`` of ``nz``) and
    ``vr = vr_row . x + vr_ud u'`` per column (the inputs of size 1 or the batch)."""
    ns, b = x.shape
    nu, nd, ndd = u.size, ud.size, udd.size
    for c in range(b):
        vr[c] = vr_ud * ud[c if nd > 1 else 0]
    for j in range(ns):
        if vr_row[j] != 0.0:
            for c in range(b):
                vr[c] += vr_row[j] * x[j, c]
    for i in range(ns):
        for c in range(b):
            out[i, c] = (g[i, 0, c] * u[c if nu > 1 else 0] + g[i, 1, c] * ud[c if nd > 1 else 0]
                         + g[i, 2, c] * udd[c if ndd > 1 else 0])
        for j in range(ns):
            if nz[i, j]:
                for c in range(b):
                    out[i, c] += a[i, j, c] * x[j, c]


def warm() -> None:
    """Compile (or load from numba's cache) the kernel of :func:`rhs` in this process (before
    forking workers, which then inherit it)."""
    x = np.zeros((2, 1))
    _linear_part(np.zeros((2, 2, 1)), np.zeros((2, 3, 1)), np.zeros((2, 2), bool), x,
                 np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(2), 0.0, np.empty((2, 1)),
                 np.empty(1))


def fastest_rates(model: Model, omega: FArray, v_rel_amp: FArray) -> tuple[FArray, FArray]:
    """Fastest local rates (1/s) per point, for the step size: ``(oscillatory, decaying)``.

    Oscillatory (accuracy-limited): the contact frequency ``sqrt(k_c / m_r)`` and the Maxwell
    spring's ``sqrt(k_h / m_r)``, ``m_r`` the reduced mass the element sees.  Decaying
    (stability-limited, real eigenvalues): the contact damping's ``c_c / m_r``, the valve law's
    ``dF/dv / m_r`` at rest and at the expected relative velocity (friction: ``F_c / v_eps``)
    and the Maxwell relaxation ``k_h / C + C / m_r``.
    """
    osc = np.asarray(omega, float) * np.ones_like(model.coeff)
    dec = np.zeros_like(model.coeff)
    if model.clearance is not None:
        osc = np.maximum(osc, np.sqrt(model.kc * model.inv_mr_link))
        dec = np.maximum(dec, model.cc * model.inv_mr_link)
    if model.has_valve:
        inv = model.inv_mr_valve
        if model.maxwell:
            osc = np.maximum(osc, np.sqrt(model.k_h * inv))
            dec = np.maximum(dec, model.k_h / model.coeff + model.coeff * inv)
        else:
            slope = np.maximum(model.law.damper_slope(0.0, model.coeff),
                               model.law.damper_slope(v_rel_amp, model.coeff))
            dec = np.maximum(dec, slope * inv)
    return np.asarray(osc), np.asarray(dec)


def lowpass_frf(freq_hz: FArray, fc_hz: float, zeta: float) -> NDArray[np.complex128]:
    """2nd-order low-pass ``wf^2 / (s^2 + 2 zeta wf s + wf^2)`` at ``s = j 2 pi f``."""
    s = 1j * 2.0 * math.pi * np.asarray(freq_hz, float)
    wf = 2.0 * math.pi * fc_hz
    return np.asarray(wf**2 / (s**2 + 2.0 * zeta * wf * s + wf**2))
