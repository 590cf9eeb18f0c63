"""From the integrator's samples to a sensor signal: anti-alias resampling and additive noise."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from scipy import signal as sps


def resample(x: np.ndarray, fs_in: float, fs_out: float, axis: int = -1) -> np.ndarray:
    """Resample ``x`` from ``fs_in`` to ``fs_out`` with an anti-alias low-pass filter.

    A rational ratio with a small numerator and denominator (1e5 Hz -> 12 kHz is 3/25) uses
    :func:`scipy.signal.resample_poly` (Kaiser-windowed FIR, cut-off at the lower Nyquist).  Any other
    ratio is low-pass filtered at 0.45 fs_out (zero-phase Butterworth) and interpolated with a cubic
    spline at the output instants.
    """
    ratio = Fraction(fs_out / fs_in).limit_denominator(1000)
    if ratio == 1 and abs(fs_out / fs_in - 1) <= 1e-9:
        return np.array(x, copy=True)
    if abs(float(ratio) - fs_out / fs_in) <= 1e-12 * fs_out / fs_in:
        return sps.resample_poly(x, ratio.numerator, ratio.denominator, axis=axis)
    from scipy.interpolate import CubicSpline

    y = x
    if fs_out < fs_in:
        sos = sps.butter(10, 0.45 * fs_out, fs=fs_in, output="sos")
        y = sps.sosfiltfilt(sos, x, axis=axis)
    n_in = x.shape[axis]
    t_in = np.arange(n_in) / fs_in
    n_out = int(np.floor((n_in - 1) / fs_in * fs_out)) + 1
    t_out = np.arange(n_out) / fs_out
    return CubicSpline(t_in, y, axis=axis)(t_out)


def add_noise(x: np.ndarray, snr_db: float | None, rng: np.random.Generator) -> np.ndarray:
    """Add white Gaussian noise to each channel (row) of ``x`` at ``snr_db`` relative to its power."""
    if snr_db is None:
        return x
    power = np.mean(x**2, axis=-1, keepdims=True)
    sigma = np.sqrt(power / 10 ** (snr_db / 10))
    return x + sigma * rng.standard_normal(x.shape)
