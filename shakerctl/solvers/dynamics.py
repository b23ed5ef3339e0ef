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
the preceding ones; absolute positions that no force depends on are left out, so the steady state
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
from dataclasses import dataclass, replace
from functools import cached_property

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.effects.base import Effect
from shakerctl.effects.clearance import Clearance, contact_force
from shakerctl.effects.fluid_compliance import maxwell_rates
from shakerctl.model.network import ValveDashpot

FArray = NDArray[np.float64]
_BASE = Effect()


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


def bracket_frf(freq_hz: FArray, fb_hz: float, zeta: float) -> NDArray[np.complex128]:
    """A base-excited mount's transmissibility ``(wb^2 + 2 zeta wb s) / (s^2 + 2 zeta wb s +
    wb^2)`` at ``s = j 2 pi f`` (1 where ``fb_hz`` is infinite: no mount resonance)."""
    s = 1j * 2.0 * math.pi * np.asarray(freq_hz, float)
    if not math.isfinite(fb_hz):
        return np.asarray(np.ones_like(s))
    wb = 2.0 * math.pi * fb_hz
    return np.asarray((wb**2 + 2.0 * zeta * wb * s) / (s * s + 2.0 * zeta * wb * s + wb**2))


def lowpass_frf(freq_hz: FArray, fc_hz: float, zeta: float) -> NDArray[np.complex128]:
    """2nd-order low-pass ``wf^2 / (s^2 + 2 zeta wf s + wf^2)`` at ``s = j 2 pi f``."""
    s = 1j * 2.0 * math.pi * np.asarray(freq_hz, float)
    wf = 2.0 * math.pi * fc_hz
    return np.asarray(wf**2 / (s * s + 2.0 * zeta * wf * s + wf**2))
