"""Exact periodic steady states of the *linear* models, by harmonic superposition.

Three members of the catalogue leave the equations of motion linear: the baseline, the finite
connecting rod (``rod_kinematics``: only the crank input ``u(t)`` changes, Kramer (1967) Eq. 1
with ``u = R sin(wt) + sqrt(L^2 - R^2 cos^2(wt)) - L``) and the hydraulic spring in series with
the valve's damping (``fluid_compliance``, a Maxwell element whose impedance
``Z(s) = C k_h / (k_h + s C)`` takes the place of ``C`` in Eq. 14-15).  Their steady state is
the sum over the harmonics ``U_k`` of the crank input of ``H(j k w) U_k``; the beam FRF ``H``
is the shared model's (:mod:`shakerctl.model.linear`), written here for a complex,
frequency-dependent damper impedance.  The acceleration is read through the recording's
2nd-order low-pass (scenario ``[measurement]``) before its zero-to-peak value is taken.

This is exact (to the harmonic truncation, 31 harmonics) and vectorised over points: the
fitting of these candidates needs no time integration at all.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.model.params import G_IN_S2, ConstantMachine, VariableMachine
from shakerctl.model.scenario import MeasurementModel
from shakerctl.model.units import cpm_to_rad_s

N_SAMPLES = 128  #: samples per period for the input FFT and the output peak search
N_HARM = 31


def crank_harmonics(crank_throw_in: float, rod_length_in: ArrayLike | None,
                    n_points: int) -> NDArray[np.complex128]:
    """One-sided Fourier coefficients ``U_k`` (k = 1..N_HARM) of the crank displacement.

    ``u(tau) = sum_k 2 Re(U_k exp(i k tau))`` (the mean is irrelevant: ``H(0) = 0``).
    ``rod_length_in`` None or inf gives the pure sinusoid ``R sin(tau)``.  Shape
    ``(n_points, N_HARM)``.
    """
    out = np.zeros((n_points, N_HARM), dtype=complex)
    if rod_length_in is None:
        out[:, 0] = crank_throw_in / 2j
        return out
    lr = np.broadcast_to(np.asarray(rod_length_in, dtype=float), (n_points,))
    tau = 2.0 * np.pi * np.arange(N_SAMPLES) / N_SAMPLES
    r = crank_throw_in
    finite = np.isfinite(lr)
    out[~finite, 0] = r / 2j
    if np.any(finite):
        lf = lr[finite][:, None]
        u = r * np.sin(tau) + np.sqrt(lf**2 - (r * np.cos(tau)) ** 2) - lf
        spec = np.fft.rfft(u, axis=1) / N_SAMPLES
        out[finite] = spec[:, 1:N_HARM + 1]
    return out


def lowpass(omega: ArrayLike, meas: MeasurementModel) -> NDArray[np.complex128]:
    """The recording's 2nd-order low-pass ``wc^2 / (s^2 + 2 zeta wc s + wc^2)`` at ``s = jw``."""
    wc = 2.0 * np.pi * meas.accel_lowpass_hz
    s = 1j * np.asarray(omega, dtype=float)
    return wc**2 / (s**2 + 2.0 * meas.accel_lowpass_damping_ratio * wc * s + wc**2)


def _frf_variable(s: NDArray[Any], m1: Any, mt: Any, m3: NDArray[Any], k: NDArray[Any],
                  z: NDArray[Any], cb: NDArray[Any]) -> NDArray[np.complex128]:
    """Kramer (1967) Eq. 14-15 steady state with a complex damper impedance ``z(s)``.

    Same algebra as :func:`shakerctl.model.linear.frf_variable` (which takes a real ``C``).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        den = (mt * s + z) * (m3 * s**2 + (z + cb) * s + k) - z**2 * s
        return np.asarray(m1 * z * s**2 / den)


def _response(h: NDArray[Any], uk: NDArray[np.complex128], omega: NDArray[np.float64],
              meas: MeasurementModel) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Stroke p-p and filtered acceleration 0-p from per-harmonic FRF values ``h``."""
    kk = np.arange(1, N_HARM + 1)
    w = omega[:, None] * kk[None, :]
    xk = h * uk
    ak = -(w**2) * lowpass(w, meas) * xk
    nb = N_SAMPLES // 2 + 1
    sx = np.zeros((len(omega), nb), dtype=complex)
    sa = np.zeros_like(sx)
    sx[:, 1:N_HARM + 1] = xk * N_SAMPLES
    sa[:, 1:N_HARM + 1] = ak * N_SAMPLES
    x = np.fft.irfft(sx, n=N_SAMPLES, axis=1)
    a = np.fft.irfft(sa, n=N_SAMPLES, axis=1)
    if np.all(np.count_nonzero(np.abs(uk) > 0, axis=1) <= 1):
        # pure sinusoid: exact closed forms (no sampling error in the peaks)
        return 4.0 * np.abs(xk).sum(axis=1), 2.0 * np.abs(ak).sum(axis=1)
    return x.max(axis=1) - x.min(axis=1), np.abs(a).max(axis=1)


def _as(n: int, v: ArrayLike) -> NDArray[np.float64]:
    return np.broadcast_to(np.asarray(v, dtype=float), (n,)).astype(float)


def constant_response(machine: ConstantMachine, freq_cpm: ArrayLike, spring_lb_in: ArrayLike,
                      added_weight_lb: ArrayLike, beam_damping_ratio: float,
                      meas: MeasurementModel, rod_length_in: ArrayLike | None = None
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Stroke p-p (in) and acceleration 0-p (in/s^2) of the linear constant machine.

    Kramer (1967) Eq. 6 with beam damping ``c_b = 2 zeta sqrt(K (M1 + M2))``.
    """
    f = np.atleast_1d(np.asarray(freq_cpm, dtype=float))
    n = len(f)
    k, wt = _as(n, spring_lb_in), _as(n, added_weight_lb)
    m1 = machine.housing_mass_lb_s2_in
    m2 = machine.boom_mass_lb_s2_in + wt / G_IN_S2
    cb = 2.0 * beam_damping_ratio * np.sqrt(k * (m1 + m2))
    omega = cpm_to_rad_s(f)
    uk = crank_harmonics(machine.crank_throw_in, rod_length_in, n)
    s = 1j * omega[:, None] * np.arange(1, N_HARM + 1)[None, :]
    h = m1 * s**2 / ((m1 + m2)[:, None] * s**2 + cb[:, None] * s + k[:, None])
    return _response(h, uk, omega, meas)


def variable_response(machine: VariableMachine, freq_cpm: ArrayLike, spring_lb_in: ArrayLike,
                      added_weight_lb: ArrayLike, damping_lb_s_in: ArrayLike,
                      beam_damping_ratio: float, meas: MeasurementModel,
                      rod_length_in: ArrayLike | None = None,
                      hydraulic_stiffness_lb_in: ArrayLike | None = None
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Stroke p-p and acceleration 0-p of the linear variable machine (Kramer (1967) Eq. 14-15).

    ``hydraulic_stiffness_lb_in`` puts a spring in series with the damper (Maxwell element):
    ``Z(s) = C k_h / (k_h + s C)``; None or inf is the rigid oil column (``Z = C``).
    """
    f = np.atleast_1d(np.asarray(freq_cpm, dtype=float))
    n = len(f)
    k, wt, c = _as(n, spring_lb_in), _as(n, added_weight_lb), _as(n, damping_lb_s_in)
    m1 = machine.housing_mass_lb_s2_in
    mt = m1 + machine.slide_mass_lb_s2_in
    m3 = machine.rod_mass_lb_s2_in + wt / G_IN_S2
    cb = 2.0 * beam_damping_ratio * np.sqrt(k * (mt + m3))
    omega = cpm_to_rad_s(f)
    uk = crank_harmonics(machine.crank_throw_in, rod_length_in, n)
    s = 1j * omega[:, None] * np.arange(1, N_HARM + 1)[None, :]
    z: NDArray[Any] = np.asarray(c[:, None] + 0j * s)
    if hydraulic_stiffness_lb_in is not None:
        kh = _as(n, hydraulic_stiffness_lb_in)[:, None]
        fin = np.isfinite(kh)
        kh_safe = np.where(fin, kh, 1.0)
        z = np.where(fin, c[:, None] * kh_safe / (kh_safe + s * c[:, None]), z)
    h = _frf_variable(s, m1, mt, m3[:, None], k[:, None], z, cb[:, None])
    return _response(h, uk, omega, meas)
