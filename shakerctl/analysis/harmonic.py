"""Exact frequency-domain steady state of the linear models, and the measurement readings.

Why: a linear model driven by a periodic crank motion has a periodic steady state that is the
superposition of the harmonics of ``u`` through the FRF (no transient, no time stepping).  The
crank motion (sinusoid, or the finite rod's ``u(phi)``, whose harmonics fall off like
``(R / 2L)^k``) is sampled at ``N`` phases and FFT'd; each harmonic ``k`` is multiplied by the
beam FRF ``H(j k w)`` (Kramer (1967), Eq. 8 and 10; the damper coefficient replaced by the
Maxwell impedance ``Z(jw)`` under ``fluid_compliance``), the acceleration by ``-(k w)^2`` and the
measurement low-pass ``L(j k w)`` -- all exact.  The readings are taken on a band-limited
(zero-padded) reconstruction of one period with ``upsample`` times the samples, so the peak of a
sampled sinusoid is not missed.  Cost: a few FFTs per batch (microseconds per point).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from shakerctl.analysis.dynamics import FArray, Model, lowpass_frf
from shakerctl.model.scenario import MeasurementModel

CArray = NDArray[np.complex128]


def damper_impedance(model: Model, omega_k: FArray, c_eq: FArray | None = None) -> CArray:
    """Complex damper impedance per point and harmonic (``(batch, K)``)."""
    c = (model.coeff if c_eq is None else c_eq)[:, None]
    if not model.maxwell:
        return np.asarray(c + 0j * omega_k)
    kh = model.k_h[:, None]
    return np.asarray(c * kh / (kh + 1j * omega_k * c))


def beam_and_slide_frf(model: Model, omega_k: FArray,
                       c_eq: FArray | None = None) -> tuple[CArray, CArray]:
    """Beam and slide displacement per unit crank displacement (rigid link), ``(batch, K)``.

    Constant: ``H = M1 s^2 / (Mt s^2 + c_b s + K)`` (slide = beam).  Variable, damper
    impedance ``Z``: ``H = M1 Z s^2 / ((Mt s + Z)(M3 s^2 + (Z + c_b) s + K) - Z^2 s)`` and the
    slide ``X2 = (M1 s^2 U + Z s X3) / (Mt s^2 + Z s)`` (Kramer (1967), Eq. 14-15).
    """
    s = 1j * omega_k
    m1, m2, k, cb = (a[:, None] for a in (model.m1, model.m2, model.k, model.cb))
    mt = m1 + m2
    with np.errstate(divide="ignore", invalid="ignore"):
        if model.machine == "constant":
            hc = np.asarray(m1 * s**2 / (mt * s**2 + cb * s + k), dtype=complex)
            return hc, hc
        z = damper_impedance(model, omega_k, c_eq)
        m3 = model.m3[:, None]
        h = m1 * z * s**2 / ((mt * s + z) * (m3 * s**2 + (z + cb) * s + k) - z**2 * s)
        h2 = (m1 * s**2 + z * s * h) / (mt * s**2 + z * s)
    return np.asarray(h), np.asarray(h2)


def crank_spectrum(model: Model, n: int) -> tuple[FArray, CArray]:
    """Phases ``2 pi i / n`` and the rfft of ``u`` there (unnormalised)."""
    ph = 2.0 * math.pi * np.arange(n) / n
    u, _, _ = model.kin.crank(ph, model.r)
    return ph, np.fft.rfft(np.asarray(u))


def upsampled(spec: CArray, n: int, m: int) -> FArray:
    """Band-limited reconstruction on ``m`` samples of the rfft ``spec`` of ``n`` samples."""
    return np.asarray(np.fft.irfft(spec, n=m, axis=-1) * (m / n))


def linear_periodic(model: Model, omega: FArray, measurement: MeasurementModel, n: int = 256,
                    upsample: int = 4, c_eq: FArray | None = None) -> dict[str, FArray]:
    """Steady state of a linear model (rigid link), exact; arrays ``(batch, n * upsample)``.

    Returns readings ``stroke``, ``accel``, ``accel_raw``, ``v_rel_amp`` (``(batch,)``), signals
    ``x_beam``, ``a_beam``, ``a_filt``, ``v_rel`` and ``state0`` (``(n_states, batch)``, the
    state at phase 0 in the layout of :mod:`shakerctl.analysis.dynamics`, with the link rigid
    (``e = u``) for clearance models: the shooting solver's first guess).
    """
    _, uspec = crank_spectrum(model, n)
    kk = np.arange(uspec.shape[-1])
    omega = np.asarray(omega, float)
    omega_k = omega[:, None] * kk[None, :]
    h, h2 = beam_and_slide_frf(model, omega_k, c_eq)
    h[:, 0] = 0.0
    h2[:, 0] = 0.0
    xs = h * uspec[None, :]
    x2s = h2 * uspec[None, :]
    s = 1j * omega_k
    a_s = s**2 * xs
    fs = kk[None, :] * omega[:, None] / (2.0 * math.pi)
    lp = lowpass_frf(fs, measurement.accel_lowpass_hz, measurement.accel_lowpass_damping_ratio)
    m = n * upsample
    x_beam = upsampled(xs, n, m)
    a_beam = upsampled(a_s, n, m)
    a_filt = upsampled(a_s * lp, n, m)
    vr_s = s * (x2s - xs)
    v_rel = upsampled(vr_s, n, m)
    out = {
        "stroke": x_beam.max(axis=1) - x_beam.min(axis=1),
        "accel": np.abs(a_filt).max(axis=1),
        "accel_raw": np.abs(a_beam).max(axis=1),
        "v_rel_amp": 0.5 * (v_rel.max(axis=1) - v_rel.min(axis=1)),
        "x_beam": x_beam, "a_beam": a_beam, "a_filt": a_filt, "v_rel": v_rel,
    }
    # state at phase 0 (sample 0 of each signal)
    x3_0 = x_beam[:, 0]
    v3_0 = upsampled(s * xs, n, m)[:, 0]
    x2_0 = upsampled(x2s, n, m)[:, 0]
    v2_0 = upsampled(s * x2s, n, m)[:, 0]
    u0, du0, _ = model.kin.crank(np.zeros(1), model.r)
    ud0 = du0[0] * omega
    rows: list[FArray]
    if model.machine == "constant":
        rows = [x2_0, v2_0] if model.clearance is None else [
            np.full_like(x2_0, u0[0]), v2_0 - ud0, x2_0, v2_0]
    else:
        rows = [v2_0, x3_0, v3_0] if model.clearance is None else [
            np.full_like(x2_0, u0[0]), v2_0 - ud0, v2_0, x3_0, v3_0]
        if model.maxwell:
            z = damper_impedance(model, omega_k, c_eq)
            f0 = upsampled(z * vr_s, n, m)[:, 0]
            rows.append(f0 / model.k_h)
    out["state0"] = np.vstack(rows)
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
    lp = lowpass_frf(fs, measurement.accel_lowpass_hz, measurement.accel_lowpass_damping_ratio)
    m = n * upsample
    xs = upsampled(np.fft.rfft(x_beam, axis=-1), n, m)
    af = upsampled(np.fft.rfft(a_beam, axis=-1) * lp, n, m)
    return {"stroke": xs.max(axis=1) - xs.min(axis=1), "accel": np.abs(af).max(axis=1),
            "accel_raw": np.abs(a_beam).max(axis=1), "a_filt": af[:, ::upsample]}
