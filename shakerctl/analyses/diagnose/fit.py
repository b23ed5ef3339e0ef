"""Fitting a candidate to one machine's readings: tables, surrogate, profile, refinement, CV.

Strategy (argued here because fitting needs thousands of steady states):

1. *Table.*  The response at a test point depends on the point's configuration (frequency,
   spring, added weight), on the local parameter of its valve angle (variable machine) and on
   the candidate's global parameters.  The candidate is evaluated once on the tensor grid
   ``configurations x local nodes x global nodes`` (one batch of steady states).
2. *Surrogate.*  A not-a-knot cubic tensor-product spline in ``(ln local, phi_1, phi_2)`` per
   configuration interpolates stroke and ln(acceleration) (:mod:`.surrogate`).
3. *Profile.*  At every global node the per-angle parameters are fitted independently (each
   angle's points depend on its own parameter only) on a dense 1-D grid; the best global nodes
   start a bounded least-squares refinement of all parameters jointly on the surrogate (with
   the spline's analytic Jacobian).  This is a global search (no local minimum of the impact
   models traps it) at almost no cost.
4. *Zoom* (nonlinear candidates without per-angle parameters, i.e. constant-machine
   clearance): tables on boxes shrinking around the fit (:func:`zoom`), every stage checked on
   the exact model (``diagnose.core._refine``), because impact readings are too rough for the
   whole-range table's interpolant; the best stage is then polished on the exact model
   (:mod:`.polish`: the stiffness valley is narrower than the last table's nodes).
5. The chosen parameters are evaluated once more with the exact model (``exact_predict``), and
   leave-one-frequency-out cross-validation refits on the surrogate without each frequency.

A combination ``effect+sensor_gain`` reuses the effect's tables (:func:`_gain_table`): the
gain only scales the accelerations.

Residuals are normalised by the measurement resolution (:class:`Problem`): a stroke residual by
``sigma_s = sqrt(q^2/12 + (q/2)^2)`` (quantisation to ``q`` = 1/32 in plus a reading error of
half a division), an acceleration by the relative error ``sqrt((q_a / sqrt(12) a)^2 + 0.05^2)``
of ``ln a`` (quantisation to 0.25 g plus 5 % reading error).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import make_interp_spline

from shakerctl.analyses.diagnose.candidates import Candidate
from shakerctl.analyses.diagnose.context import Context
from shakerctl.analyses.diagnose.lsq import box_least_squares
from shakerctl.analyses.diagnose.surrogate import TensorSpline
from shakerctl.analyses.measured import MachineData
from shakerctl.model.scenario import MeasurementModel

Arr = NDArray[np.float64]
ACCEL_READING_REL = 0.05
N_DENSE = 64


@dataclass(frozen=True)
class Problem:
    """One machine's readings, indexed for fitting."""

    machine: str
    cfg_freq: Arr
    cfg_spring: Arr
    cfg_weight: Arr
    cfg: NDArray[np.int64]  # per point: index of its configuration
    group: NDArray[np.int64]  # per point: index of its valve angle (0 for constant)
    groups: Arr  # valve angles (NaN for the constant machine)
    freq: Arr
    spring: Arr
    weight: Arr
    valve: Arr
    stroke: Arr
    accel: Arr
    sig_s: float
    sig_a: Arr
    stroke_res: float
    accel_res: float
    has_valve: bool = False  #: readings at valve angles: one damping coefficient per angle

    @property
    def n(self) -> int:
        return len(self.freq)

    @property
    def has_s(self) -> NDArray[np.bool_]:
        return np.asarray(np.isfinite(self.stroke))

    @property
    def has_a(self) -> NDArray[np.bool_]:
        return np.asarray(np.isfinite(self.accel))

    @property
    def n_groups(self) -> int:
        return len(self.groups)


def make_problem(data: MachineData, meas: MeasurementModel) -> Problem:
    # configurations of every row (also the blank ones): one test grid, one set of tables
    all_keys = np.column_stack([data.freq_cpm, data.spring_lb_in, data.added_weight_lb])
    uniq = np.unique(all_keys, axis=0)
    d = data.informative()
    keys = np.column_stack([d.freq_cpm, d.spring_lb_in, d.added_weight_lb])
    cfg = np.array([int(np.flatnonzero((uniq == row).all(axis=1))[0]) for row in keys],
                   dtype=np.int64)
    has_valve = bool(np.isfinite(d.valve_deg).any())
    if has_valve:
        groups, group = np.unique(d.valve_deg, return_inverse=True)
    else:
        groups, group = np.array([np.nan]), np.zeros(len(d), dtype=np.int64)
    qs, qa = meas.stroke_resolution_in, meas.accel_resolution_in_s2
    sig_s = float(np.sqrt(qs**2 / 12.0 + (qs / 2.0) ** 2))
    a = np.where(np.isfinite(d.accel_0p_in_s2), np.maximum(d.accel_0p_in_s2, qa / 2.0), np.nan)
    sig_a = np.sqrt((qa / np.sqrt(12.0) / np.where(np.isfinite(a), a, 1.0)) ** 2
                    + ACCEL_READING_REL**2)
    return Problem(d.machine, uniq[:, 0], uniq[:, 1], uniq[:, 2], cfg.ravel().astype(np.int64),
                   group.ravel().astype(np.int64), groups, d.freq_cpm, d.spring_lb_in,
                   d.added_weight_lb, d.valve_deg, d.stroke_pp_in, a, sig_s, sig_a, qs, qa,
                   has_valve)


@dataclass(frozen=True)
class Table:
    """The candidate on the grid: ``s[cfg, (local,) global...]`` and ``lna`` likewise."""

    cand: Candidate
    axes: tuple[Arr, ...]  # ln(local) nodes (if any), then phi nodes per global parameter
    s: Arr
    lna: Arr
    spline: TensorSpline | None  # None: no parameter axis (the constant machine's baseline)
    #: ``s`` and ``lna`` interpolated on :data:`N_DENSE` nodes of the ``ln local`` axis (the
    #: start search of a fit; None without that axis)
    dense: tuple[Arr, Arr, Arr] | None = None


Box = tuple[tuple[float, float], ...]


def _grid_axes(cand: Candidate, box: Box | None = None, nodes: int | None = None) -> list[Arr]:
    """Table axes: ln(local) nodes (if any), then the unit coordinate of every global parameter
    over its whole range, or over ``box`` (a zoomed table) with ``nodes`` nodes."""
    axes: list[Arr] = []
    if cand.local is not None:
        axes.append(np.linspace(np.log(cand.local.min), np.log(cand.local.max), cand.local.nodes))
    for q, p in enumerate(cand.params):
        lo, hi = (0.0, 1.0) if box is None else box[q]
        axes.append(np.linspace(lo, hi, max(nodes or p.nodes, 4)))
    return axes


_TABLE_CACHE: dict[tuple[object, ...], Table] = {}
_TABLE_CACHE_MAX = 64


def build_table(cand: Candidate, prob: Problem, ctx: Context, box: Box | None = None,
                nodes: int | None = None) -> Table:
    """Evaluate the candidate on ``configurations x nodes`` (one batch); over the whole range
    of the global parameters, or over ``box`` (unit coordinates) with ``nodes`` per axis.

    Whole-range tables depend on the test grid, the scenario and the candidate only, not on
    the readings: they are kept in memory (per process) and reused for another dataset on the
    same grid.
    """
    key = (cand.name, cand.params, cand.local, ctx, prob.machine, prob.cfg_freq.tobytes(),
           prob.cfg_spring.tobytes(), prob.cfg_weight.tobytes(), box, nodes)
    hit = _TABLE_CACHE.get(key)
    if hit is not None:
        return hit
    if cand.base is not None:
        tab = _gain_table(cand, prob, ctx, box, nodes)
    else:
        tab = _build_table(cand, prob, ctx, _grid_axes(cand, box, nodes))
    if len(_TABLE_CACHE) >= _TABLE_CACHE_MAX:
        _TABLE_CACHE.clear()
    _TABLE_CACHE[key] = tab
    return tab


def clear_table_cache() -> None:
    _TABLE_CACHE.clear()


def cached_keys() -> set[tuple[object, ...]]:
    """The keys of the tables kept now (see :func:`cached_since`)."""
    return set(_TABLE_CACHE)


def cached_since(known: set[tuple[object, ...]]) -> dict[tuple[object, ...], Table]:
    """The tables kept that are not among ``known`` (keys from :func:`cached_keys`): to hand
    a worker process's tables to its parent."""
    return {k: t for k, t in _TABLE_CACHE.items() if k not in known}


def keep(tables: dict[tuple[object, ...], Table]) -> None:
    """Keep tables built elsewhere (by a worker process) under their keys."""
    for key, tab in tables.items():
        if len(_TABLE_CACHE) >= _TABLE_CACHE_MAX:
            _TABLE_CACHE.clear()
        _TABLE_CACHE[key] = tab


def _build_table(cand: Candidate, prob: Problem, ctx: Context, axes: list[Arr]) -> Table:
    shape = (len(prob.cfg_freq),) + tuple(len(a) for a in axes)
    idx = np.indices(shape).reshape(len(shape), -1)
    j = idx[0]
    local = None
    pos = 1
    if cand.local is not None:
        local = np.exp(axes[0][idx[1]])
        pos = 2
    theta = np.zeros((idx.shape[1], cand.n_global))
    for q, p in enumerate(cand.params):
        theta[:, q] = p.to_phys(axes[q + (pos - 1)][idx[pos + q]])
    s, a = cand.evaluate(ctx, prob.cfg_freq[j], prob.cfg_spring[j], prob.cfg_weight[j], local,
                         theta)
    s = np.asarray(s, dtype=float).reshape(shape)
    lna = np.log(np.maximum(np.asarray(a, dtype=float), 1e-9)).reshape(shape)
    return _make_table(cand, axes, s, lna)


def _gain_table(cand: Candidate, prob: Problem, ctx: Context, box: Box | None,
                nodes: int | None) -> Table:
    """The table of ``base+sensor_gain`` from the base candidate's (no steady state of its
    own): the strokes are the base's, ``ln a`` the base's plus ``ln(gain)`` on the gain axis."""
    assert cand.base is not None
    base = build_table(cand.base, prob, ctx, None if box is None else box[:-1], nodes)
    gax = _grid_axes(cand, box, nodes)[-1]  # the gain is the last global parameter
    s = np.repeat(base.s[..., None], len(gax), axis=-1)
    lna = base.lna[..., None] + np.log(cand.params[-1].to_phys(gax))
    return _make_table(cand, [*base.axes, gax], s, lna)


def _make_table(cand: Candidate, axes: list[Arr], s: Arr, lna: Arr) -> Table:
    if not axes:
        return Table(cand, (), s, lna, None)
    dense = None
    if cand.local is not None:
        ln_axis = axes[0]
        nodes = np.linspace(ln_axis[0], ln_axis[-1], N_DENSE)
        dense = (nodes, make_interp_spline(ln_axis, s, k=3, axis=1)(nodes),
                 make_interp_spline(ln_axis, lna, k=3, axis=1)(nodes))
    return Table(cand, tuple(axes), s, lna,
                 TensorSpline.interpolate(axes, s, lna, cand.local is not None), dense)


@dataclass(frozen=True)
class Fit:
    """Fitted parameters of one candidate (on a training subset)."""

    phi: Arr  # unit coordinates of the global parameters
    lnlocal: Arr  # ln of the per-angle parameter (NaN where an angle had no training point)
    cost: float  # sum of squared normalised residuals (training points)
    jac: Arr | None
    n_res: int


def _residuals(prob: Problem, idx: NDArray[np.int64], s_mod: Arr, lna_mod: Arr) -> Arr:
    hs, ha = prob.has_s[idx], prob.has_a[idx]
    rs = (prob.stroke[idx][hs] - s_mod[hs]) / prob.sig_s
    ra = (np.log(prob.accel[idx][ha]) - lna_mod[ha]) / prob.sig_a[idx][ha]
    return np.concatenate([rs, ra])


def surrogate_predict(tab: Table, prob: Problem, idx: NDArray[np.int64], phi: Arr,
                      lnlocal: Arr) -> tuple[Arr, Arr]:
    """Stroke and ln(accel) at points ``idx`` from the surrogate."""
    if tab.spline is None:
        return tab.s[prob.cfg[idx]], tab.lna[prob.cfg[idx]]
    return tab.spline(*_spline_args(tab, prob, idx, phi, lnlocal))


def _spline_args(tab: Table, prob: Problem, idx: NDArray[np.int64], phi: Arr, lnlocal: Arr
                 ) -> tuple[NDArray[np.int64], NDArray[np.int64], Arr | None, Arr]:
    """The surrogate's arguments at points ``idx``, the coordinates clipped to the table."""
    off = tab.cand.local is not None
    lnl = np.clip(lnlocal, tab.axes[0][0], tab.axes[0][-1]) if off else None
    ph = np.array([np.clip(phi[q], tab.axes[off + q][0], tab.axes[off + q][-1])
                   for q in range(len(phi))])
    return prob.cfg[idx], prob.group[idx], lnl, ph


def _residual_jacobian(tab: Table, prob: Problem, idx: NDArray[np.int64], phi: Arr,
                       lnlocal: Arr, present: NDArray[np.bool_]) -> Arr:
    """d(residuals of :func:`_residuals`)/d(phi, ln local of the present angles), from the
    surrogate's analytic derivatives (inside the table, where the fit's bounds keep it)."""
    res = _Residuals.of(tab, prob, idx, present, lnlocal)
    return res(np.concatenate([phi, lnlocal[present]]))[1]


@dataclass(frozen=True)
class _Residuals:
    """The normalised residuals of :func:`_residuals` and their Jacobian (:func:`_residual_
    jacobian`) as functions of ``x = (phi, ln local of the present angles)``, one pass of the
    surrogate for both (what the fit's least squares calls)."""

    tab: Table
    prob: Problem
    idx: NDArray[np.int64]
    lnl0: Arr  # ln local per angle (NaN: no training point), the present ones replaced by x
    present: NDArray[np.bool_]
    #: per point: the column of its angle's ln local in the Jacobian (-1 without that axis)
    col: NDArray[np.int64]
    rows_s: NDArray[np.int64]  # the points with a stroke reading
    rows_a: NDArray[np.int64]  # with an acceleration reading
    target_s: Arr  # stroke readings / sigma_s
    target_a: Arr  # ln a readings / sigma_a
    inv_s: float
    inv_a: Arr

    @classmethod
    def of(cls, tab: Table, prob: Problem, idx: NDArray[np.int64],
           present: NDArray[np.bool_], lnl0: Arr) -> _Residuals:
        hs, ha = prob.has_s[idx], prob.has_a[idx]
        inv_a = 1.0 / prob.sig_a[idx][ha]
        n_glob = tab.cand.n_global
        if tab.cand.local is not None:
            pos = np.full(prob.n_groups, -1, dtype=np.int64)
            pos[np.flatnonzero(present)] = n_glob + np.arange(int(present.sum()))
            col = pos[prob.group[idx]]
        else:
            col = np.full(len(idx), -1, dtype=np.int64)
        return cls(tab, prob, np.asarray(idx), np.asarray(lnl0, dtype=float), present, col,
                   np.flatnonzero(hs), np.flatnonzero(ha),
                   prob.stroke[idx][hs] / prob.sig_s, np.log(prob.accel[idx][ha]) * inv_a,
                   1.0 / prob.sig_s, inv_a)

    def unpack(self, x: Arr) -> tuple[Arr, Arr]:
        """``(phi, ln local per angle)`` of ``x``."""
        n_glob = self.tab.cand.n_global
        lnl = self.lnl0.copy()
        if self.tab.cand.local is not None:
            lnl[self.present] = x[n_glob:]
        return x[:n_glob], lnl

    def __call__(self, x: Arr) -> tuple[Arr, Arr]:
        """Residuals ``(m,)`` and Jacobian ``(m, len(x))`` at ``x``."""
        assert self.tab.spline is not None
        phi, lnl = self.unpack(x)
        cfg, grp, lnl_c, ph = _spline_args(self.tab, self.prob, self.idx, phi, lnl)
        val, dg, dl = self.tab.spline.values_and_jacobian(cfg, grp, lnl_c, ph)
        rs, ra = self.rows_s, self.rows_a
        r = np.concatenate([self.target_s - val[0, rs] * self.inv_s,
                            self.target_a - val[1, ra] * self.inv_a])
        jac = np.zeros((len(r), len(x)))
        n_glob = len(phi)
        jac[:len(rs), :n_glob] = -dg[:, 0, rs].T * self.inv_s
        jac[len(rs):, :n_glob] = -dg[:, 1, ra].T * self.inv_a[:, None]
        if self.tab.cand.local is not None:  # a point of an angle not in x has no column
            ks, ka = self.col[rs] >= 0, self.col[ra] >= 0
            jac[np.flatnonzero(ks), self.col[rs][ks]] = -dl[0, rs][ks] * self.inv_s
            jac[len(rs) + np.flatnonzero(ka), self.col[ra][ka]] = (-dl[1, ra][ka]
                                                                    * self.inv_a[ka])
        return r, jac


def fit_at(tab: Table, prob: Problem, phi: Arr, cost: float) -> Fit:
    """A fit of a candidate without per-angle parameters placed at ``phi`` (e.g. a nested
    model's optimum): the Jacobian from ``tab``'s surrogate, ``cost`` as evaluated."""
    idx = np.arange(prob.n)
    jac = _residual_jacobian(tab, prob, idx, phi, np.zeros(0), np.zeros(0, bool))
    return Fit(np.asarray(phi, dtype=float), np.zeros(0), float(cost), jac, jac.shape[0])


def _profile_start(tab: Table, prob: Problem, train: NDArray[np.int64]
                   ) -> list[tuple[Arr, Arr, float]]:
    """Best per-angle local parameters at every global node; the few best nodes."""
    cand = tab.cand
    nglob = cand.n_global
    gshape = tab.s.shape[1 + (cand.local is not None):]
    nodes = [np.array(ix) for ix in np.ndindex(*gshape)] if nglob else [np.zeros(0, int)]
    phis = [np.array([tab.axes[(cand.local is not None) + q][ix[q]] for q in range(nglob)])
            for ix in nodes]
    hs, ha = prob.has_s[train], prob.has_a[train]
    cfg = prob.cfg[train]
    out: list[tuple[Arr, Arr, float]] = []
    if cand.local is None:
        for ix, phi in zip(nodes, phis, strict=True):
            sl = (slice(None),) + tuple(int(i) for i in ix)
            r = _residuals(prob, train, tab.s[sl][cfg], tab.lna[sl][cfg])
            out.append((phi, np.zeros(0), float(r @ r)))
    else:
        assert tab.dense is not None
        dense, s_d, a_d = tab.dense
        grp = prob.group[train]
        for ix, phi in zip(nodes, phis, strict=True):
            sl = (slice(None), slice(None)) + tuple(int(i) for i in ix)
            sm, am = s_d[sl][cfg], a_d[sl][cfg]  # (n_train, N_DENSE)
            r2 = np.zeros_like(sm)
            r2[hs] = ((prob.stroke[train][hs, None] - sm[hs]) / prob.sig_s) ** 2
            r2[ha] += ((np.log(prob.accel[train][ha])[:, None] - am[ha])
                       / prob.sig_a[train][ha, None]) ** 2
            per = np.zeros((prob.n_groups, N_DENSE))
            np.add.at(per, grp, r2)
            best = np.argmin(per, axis=1)
            present = np.bincount(grp, minlength=prob.n_groups) > 0
            lnl = np.where(present, dense[best], np.nan)
            out.append((phi, lnl, float(per[np.arange(prob.n_groups), best].sum())))
    out.sort(key=lambda t: t[2])
    return out


def fit_candidate(tab: Table, prob: Problem, train: NDArray[np.int64] | None = None,
                  n_starts: int = 3) -> Fit:
    """Fit on the training points (all points when ``train`` is None)."""
    tr = np.arange(prob.n) if train is None else np.asarray(train)
    cand = tab.cand
    starts = _profile_start(tab, prob, tr)
    nglob = cand.n_global
    if nglob == 0 and cand.local is None:
        phi, lnl, cost = starts[0]
        return Fit(phi, lnl, cost, None, len(_residuals(prob, tr, *surrogate_predict(
            tab, prob, tr, phi, lnl))))
    best: Fit | None = None
    lo_l = tab.axes[0][0] if cand.local is not None else 0.0
    hi_l = tab.axes[0][-1] if cand.local is not None else 0.0
    gax = tab.axes[(cand.local is not None):]
    glo = np.array([a[0] for a in gax])
    ghi = np.array([a[-1] for a in gax])
    seen: list[Arr] = []
    for phi0, lnl0, _ in starts:
        if len(seen) >= n_starts:
            break
        if any(np.allclose(phi0, p, atol=0.2) for p in seen) and nglob:
            continue
        seen.append(phi0)
        present = np.isfinite(lnl0) if cand.local is not None else np.zeros(0, bool)
        x0 = np.concatenate([phi0, lnl0[present]])
        lo = np.concatenate([glo, np.full(int(present.sum()), lo_l)])
        hi = np.concatenate([ghi, np.full(int(present.sum()), hi_l)])

        res = _Residuals.of(tab, prob, tr, present, lnl0)
        x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
        sol = box_least_squares(res, x0, lo, hi, max_nfev=200)
        phi, lnl = res.unpack(sol.x)
        cost = sol.cost
        if best is None or cost < best.cost:
            best = Fit(phi, lnl, cost, sol.jac, len(sol.fun))
    assert best is not None
    return best


def zoom(cand: Candidate, tab: Table, prob: Problem, ctx: Context, fit: Fit,
         half_width: float, nodes: int = 4) -> tuple[Table, Fit]:
    """Refit on a table zoomed on the fit: the box ``phi +- half_width`` node spacings of
    ``tab`` (kept inside ``[0, 1]``), ``nodes`` nodes per global parameter (one batch).

    Needed where the readings are sharp functions of the parameters (impacts: the filtered
    acceleration peak of a clearance model varies by several reading errors between the whole-
    range table's nodes, so its interpolant is off by more than the noise); the zoomed table's
    interpolant is checked against the exact model by the caller.
    """
    off = cand.local is not None
    box = []
    for q in range(cand.n_global):
        ax = tab.axes[off + q]
        h = half_width * float(ax[1] - ax[0])
        lo = float(np.clip(fit.phi[q] - h, 0.0, 1.0 - 2.0 * h))
        box.append((round(lo, 12), round(lo + 2.0 * h, 12)))
    fine = build_table(cand, prob, ctx, tuple(box), nodes)
    return fine, fit_candidate(fine, prob)


def exact_predict(cand: Candidate, prob: Problem, ctx: Context, fit: Fit) -> tuple[Arr, Arr]:
    """Stroke and acceleration at every point with the exact model at the fitted parameters."""
    theta = np.tile(np.array([p.to_phys(fit.phi[q]) for q, p in enumerate(cand.params)],
                             dtype=float), (prob.n, 1))
    local = None
    if cand.local is not None:
        lnl = np.where(np.isfinite(fit.lnlocal), fit.lnlocal, np.nanmedian(fit.lnlocal))
        local = np.exp(lnl[prob.group])
    s, a = cand.evaluate(ctx, prob.freq, prob.spring, prob.weight, local, theta)
    return np.asarray(s, dtype=float), np.asarray(a, dtype=float)


@dataclass(frozen=True)
class CrossValidation:
    """Leave-one-frequency-out: held-out predictions at every point."""

    stroke_pred: Arr
    lna_pred: Arr

    def stroke_rms(self, prob: Problem) -> float:
        r = prob.stroke - self.stroke_pred
        return float(np.sqrt(np.nanmean(r[prob.has_s] ** 2))) if prob.has_s.any() else np.nan


def cross_validate(tab: Table, prob: Problem, full: Fit) -> CrossValidation:
    sp = np.full(prob.n, np.nan)
    ap = np.full(prob.n, np.nan)
    for f in np.unique(prob.freq):
        test = np.flatnonzero(prob.freq == f)
        train = np.flatnonzero(prob.freq != f)
        if len(train) == 0:
            fit = full
        else:
            fit = fit_candidate(tab, prob, train, n_starts=2)
        lnl = fit.lnlocal
        if tab.cand.local is not None:
            # an angle measured only at the held-out frequency keeps its full-data value
            lnl = np.where(np.isfinite(lnl), lnl, full.lnlocal)
        s, a = surrogate_predict(tab, prob, test, fit.phi, lnl)
        sp[test], ap[test] = s, a
    return CrossValidation(sp, ap)
