"""Exact frequency-domain steady state of the linear models, and the measurement readings.

Why: a linear model driven by a periodic crank motion has a periodic steady state that is the
superposition of the harmonics of ``u`` through the model (no transient, no time stepping).
The crank motion (sinusoid, or the finite rod's ``u(phi)``, whose harmonics fall off like
``(R / 2L)^k``) is sampled at ``N`` phases and FFT'd; each harmonic ``k`` that is not zero to
rounding is solved through the state space of :mod:`shakerctl.solvers.dynamics`,
``(j k w I - A) X = G [1, j k w, -(k w)^2] U_k`` (the valve's Maxwell element included), which
for the thesis's machines is Kramer (1967), Eq. 8 and 10.  The acceleration is ``-(k w)^2`` times
the displacement and the measurement low-pass ``L(j k w)`` is applied per harmonic -- all exact.
The readings are taken on a band-limited (zero-padded) reconstruction of one period with
``upsample`` times the samples, so the peak of a sampled sinusoid is not missed.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shakerctl.effects.base import Effect
from shakerctl.model.scenario import MeasurementModel
from shakerctl.solvers.dynamics import FArray, Model, bracket_frf, lowpass_frf

CArray = NDArray[np.complex128]
HARMONIC_RTOL = 1e-14  #: harmonics of ``u`` below this share of the largest are rounding


@dataclass(frozen=True)
class Spectra:
    """The steady state's harmonics ``k`` (``(B, K)``, rfft of ``n`` samples, unnormalised):
    every body's displacement (``(B, n_bodies, K)``), the valve's relative velocity, the oil
    spring's deflection (zeros without it) and the crank's ``U``."""

    n: int
    k: NDArray[np.intp]
    s: CArray                 # j k w, (B, K)
    bodies: CArray
    v_rel: CArray
    spring: CArray
    u: CArray

    def take(self, idx: NDArray[np.intp]) -> Spectra:
        """The points ``idx``."""
        return Spectra(self.n, self.k, self.s[idx], self.bodies[idx], self.v_rel[idx],
                       self.spring[idx], self.u[idx])


def crank_spectrum(model: Model, n: int) -> CArray:
    """The rfft of ``u`` at the phases ``2 pi i / n`` (unnormalised; read-only, cached by the
    kinematics effect's value, the crank throw and ``n``)."""
    try:
        return _crank_spectrum(model.kin, float(model.r), int(n))
    except TypeError:  # an effect whose value does not hash: computed afresh
        return _crank_spectrum.__wrapped__(model.kin, float(model.r), int(n))


@functools.lru_cache(maxsize=256)
def _crank_spectrum(kin: Effect, r: float, n: int) -> CArray:
    ph = 2.0 * math.pi * np.arange(n) / n
    u, _, _ = kin.crank(ph, r)
    out = np.asarray(np.fft.rfft(np.asarray(u)))
    out.flags.writeable = False
    return out


def spectra(model: Model, omega: FArray, n: int, c_eq: FArray | None = None,
            matrices: tuple[FArray, FArray] | None = None) -> Spectra:
    """The steady state of the model's linear part (rigid link; the valve's law replaced by
    the viscous ``c_eq`` when given) harmonic by harmonic.  ``matrices`` (used without
    ``c_eq``): that linear part's :meth:`~shakerctl.solvers.dynamics.Model.linear_matrices`
    when the caller has them."""
    lin = model.rigid if model.rigid is not None else model
    if c_eq is not None:
        lin = lin.with_coefficient(c_eq)
    a, g = lin.linear_matrices() if matrices is None or c_eq is not None else matrices
    uspec = crank_spectrum(model, n)
    kk = np.arange(uspec.size)
    keep = np.flatnonzero((np.abs(uspec) > HARMONIC_RTOL * np.abs(uspec).max()) & (kk > 0))
    omega = np.asarray(omega, float)
    b, ns = omega.size, a.shape[0]
    s_all: CArray = np.asarray(1j * omega[:, None] * kk[None, :], dtype=complex)
    sk = s_all[:, keep]                                   # (B, Kk)
    uk = uspec[keep][None, :]
    mat = sk[:, :, None, None] * np.eye(ns) - a.transpose(2, 0, 1)[:, None]
    gt = g.transpose(2, 0, 1)                             # (B, ns, 3)
    rhs = (gt[:, None, :, 0] + gt[:, None, :, 1] * sk[..., None]
           + gt[:, None, :, 2] * (sk * sk)[..., None]) * uk[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.linalg.solve(mat, rhs[..., None])[..., 0]  # (B, Kk, ns)
    lay = lin.layout
    r = lay.w.shape[0]
    nq = len(lay.keep_body)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = x[..., r:r + nq] / sk[..., None]
    bodies_k = np.einsum("ij,bkj->bik", lin.body_x, q) + lin.body_e[None, :, None] * uk[:, None]
    vr = x @ lay.vr_row + lay.vr_ud * sk * uk if lay.valve is not None else np.zeros_like(sk)
    spring = x[..., lay.maxwell] if lin.maxwell else np.zeros_like(sk)
    nk = uspec.size
    out_b = np.zeros((b, len(lay.bodies), nk), complex)
    out_b[:, :, keep] = bodies_k
    # the crank's mean (a finite rod's) moves the body it drives; the coordinates' means are 0
    out_b[:, :, 0] = lin.body_e[None, :] * uspec[0]
    out_v = np.zeros((b, nk), complex)
    out_v[:, keep] = vr
    out_s = np.zeros((b, nk), complex)
    out_s[:, keep] = spring
    return Spectra(n, kk, s_all, out_b, out_v, out_s, np.broadcast_to(uspec, (b, nk)))


def at_phases(spec: CArray, n: int, phases: FArray) -> FArray:
    """The band-limited signal of the rfft ``spec`` (``(..., K)`` of ``n`` samples) at the
    crank phases ``phases``: ``(..., len(phases))`` (the samples of :func:`upsampled`)."""
    w, e = _phase_basis(spec.shape[-1], tuple(np.asarray(phases, float).tolist()))
    return np.asarray(((spec * w) @ e).real / n)


@functools.lru_cache(maxsize=64)
def _phase_basis(nk: int, phases: tuple[float, ...]) -> tuple[FArray, CArray]:
    """The weights of the one-sided spectrum and ``exp(j k phase)`` (read-only)."""
    k = np.arange(nk)
    e = np.exp(1j * np.outer(k, np.asarray(phases, float)))
    w = np.full(k.size, 2.0)
    w[0] = 1.0
    w.flags.writeable = False
    e.flags.writeable = False
    return w, e


def states_at(model: Model, sp: Spectra, phases: FArray) -> FArray:
    """The state of ``model``'s layout on the steady state ``sp`` at the crank phases:
    ``(n_states, B, len(phases))`` (a contact model's link at rest in its rigid position)."""
    xb = np.moveaxis(at_phases(sp.bodies, sp.n, phases), 1, 0)
    vb = np.moveaxis(at_phases(sp.bodies * sp.s[:, None], sp.n, phases), 1, 0)
    sp_s = at_phases(sp.spring, sp.n, phases) if model.maxwell else None
    return model.state_from_bodies(xb, vb, sp_s)


def upsampled(spec: CArray, n: int, m: int) -> FArray:
    """Band-limited reconstruction on ``m`` samples of the rfft ``spec`` of ``n`` samples."""
    return np.asarray(np.fft.irfft(spec, n=m, axis=-1) * (m / n))


def reading_frf(freq_hz: FArray, measurement: MeasurementModel) -> NDArray[np.complex128]:
    """The acceleration chain per harmonic: the mount's resonance (:func:`bracket_frf`, none
    unless a ``bracket`` effect sets it), then the recording low-pass (:func:`lowpass_frf`)."""
    lp = lowpass_frf(freq_hz, measurement.accel_lowpass_hz,
                     measurement.accel_lowpass_damping_ratio)
    if not math.isfinite(measurement.accel_bracket_hz):
        return lp  # no mount resonance: its transmissibility is 1
    return np.asarray(
        bracket_frf(freq_hz, measurement.accel_bracket_hz, measurement.accel_bracket_damping_ratio)
        * lp)


def linear_periodic(model: Model, omega: FArray, measurement: MeasurementModel, n: int = 256,
                    upsample: int = 4, c_eq: FArray | None = None,
                    matrices: tuple[FArray, FArray] | None = None,
                    state0: bool = True) -> dict[str, FArray]:
    """Steady state of a linear model (rigid link), exact; arrays ``(batch, n * upsample)``.

    Returns readings ``stroke``, ``accel``, ``accel_raw``, ``v_rel_amp`` (``(batch,)``), signals
    ``x_beam``, ``a_beam``, ``a_filt``, ``v_rel``, ``state0`` (``(n_states, batch)``, the state
    of ``model``'s layout at phase 0, with the link at rest in its rigid position for contact
    models: the shooting solver's first guess; only with ``state0``) and ``spectra``
    (:class:`Spectra`).  ``matrices``: see :func:`spectra`.
    """
    sp = spectra(model, omega, n, c_eq, matrices)
    lay = model.layout
    xs = sp.bodies[:, lay.bodies.index(lay.beam), :]
    a_s = sp.s**2 * xs
    omega = np.asarray(omega, float)
    fs = sp.k[None, :] * omega[:, None] / (2.0 * math.pi)
    lp = reading_frf(fs, measurement)
    m = n * upsample
    # the four signals in one transform (each row is transformed on its own)
    x_beam, a_beam, a_filt, v_rel = upsampled(np.stack([xs, a_s, a_s * lp, sp.v_rel]), n, m)
    out = {
        "stroke": x_beam.max(axis=1) - x_beam.min(axis=1),
        "accel": np.abs(a_filt).max(axis=1),
        "accel_raw": np.abs(a_beam).max(axis=1),
        "v_rel_amp": (0.5 * (v_rel.max(axis=1) - v_rel.min(axis=1)) if model.has_valve
                      else np.full(omega.size, np.nan)),
        "x_beam": x_beam, "a_beam": a_beam, "a_filt": a_filt, "v_rel": v_rel,
    }
    if state0:
        out["state0"] = states_at(model, sp, np.zeros(1))[..., 0]
    out["spectra"] = sp  # type: ignore[assignment]
    return out


def readings(x_beam: FArray, a_beam: FArray, omega: FArray, measurement: MeasurementModel,
             upsample: int = 4) -> dict[str, FArray]:
    """Readings from one steady-state period sampled at ``N`` equal steps (``(batch, N)``).

    The low-pass is applied per harmonic (exact for the periodic signal); stroke and filtered
    acceleration are read on the band-limited reconstruction (``upsample`` times denser),
    the raw acceleration on the samples.
    """
    n = x_beam.shape[-1]
    kk = np.arange(n // 2 + 1)
    fs = kk[None, :] * np.asarray(omega, float)[:, None] / (2.0 * math.pi)
    lp = reading_frf(fs, measurement)
    m = n * upsample
    xs = upsampled(np.fft.rfft(x_beam, axis=-1), n, m)
    af = upsampled(np.fft.rfft(a_beam, axis=-1) * lp, n, m)
    return {"stroke": xs.max(axis=1) - xs.min(axis=1), "accel": np.abs(af).max(axis=1),
            "accel_raw": np.abs(a_beam).max(axis=1),
            "a_filt": af[:, ::upsample]}
