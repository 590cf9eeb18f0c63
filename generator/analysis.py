"""Signal analysis used by plots, tests and the CLI: envelope spectrum, peaks, condition indicators."""

from __future__ import annotations

import numpy as np
from scipy import signal as sps


def envelope_spectrum(x: np.ndarray, fs: float, band: tuple[float, float] | None = None,
                      pad: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude spectrum of the Hilbert envelope of ``x`` (optionally band-passed first).

    ``pad`` zero-pads the FFT (finer frequency grid for peak reading; resolution is still 1/T).
    Returns (frequencies in Hz, amplitudes in the signal's unit).
    """
    x = np.asarray(x, dtype=float)
    x = x - x.mean()
    if band is not None:
        sos = sps.butter(4, band, btype="bandpass", fs=fs, output="sos")
        x = sps.sosfiltfilt(sos, x)
    env = np.abs(sps.hilbert(x))
    env = env - env.mean()
    n = len(env) * pad
    amp = np.abs(np.fft.rfft(env * np.hanning(len(env)), n)) * 2 / np.sum(np.hanning(len(env)))
    return np.fft.rfftfreq(n, 1 / fs), amp


def peak_near(freqs: np.ndarray, amp: np.ndarray, f0: float, tol_hz: float) -> tuple[float, float]:
    """(frequency, amplitude) of the largest line within ``tol_hz`` of ``f0``, refined by a parabola."""
    sel = np.flatnonzero((freqs >= f0 - tol_hz) & (freqs <= f0 + tol_hz))
    i = sel[np.argmax(amp[sel])]
    return _refine(freqs, amp, i)


def strongest_peak(freqs: np.ndarray, amp: np.ndarray, fmin: float, fmax: float) -> tuple[float, float]:
    """(frequency, amplitude) of the largest line in [fmin, fmax]."""
    sel = np.flatnonzero((freqs >= fmin) & (freqs <= fmax))
    i = sel[np.argmax(amp[sel])]
    return _refine(freqs, amp, i)


def _refine(freqs, amp, i):
    if 0 < i < len(amp) - 1:
        a, b, c = amp[i - 1], amp[i], amp[i + 1]
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
        return float(freqs[i] + shift * (freqs[1] - freqs[0])), float(b)
    return float(freqs[i]), float(amp[i])


def fault_line(x: np.ndarray, fs: float, f0: float, band: tuple[float, float] = (2000.0, 5500.0),
               tol: float = 0.015) -> float:
    """Amplitude of the strongest envelope-spectrum line within ``tol`` (relative) of ``f0`` (a fault's
    kinematic frequency), the envelope taken of ``x`` band-passed to ``band``."""
    freqs, amp = envelope_spectrum(x, fs, band, pad=1)
    return peak_near(freqs, amp, f0, tol * f0)[1]


def kurtosis(x: np.ndarray) -> float:
    """Pearson kurtosis (3 for Gaussian noise)."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    return float(np.mean(x**4) / np.mean(x**2) ** 2)


def indicators(x: np.ndarray) -> dict[str, float]:
    """RMS, peak, crest factor and kurtosis of a signal."""
    x = np.asarray(x, dtype=float)
    rms = float(np.sqrt(np.mean((x - x.mean()) ** 2)))
    peak = float(np.max(np.abs(x - x.mean())))
    return {"rms": rms, "peak": peak, "crest_factor": peak / rms if rms else float("nan"),
            "kurtosis": kurtosis(x)}


LINE_TOLERANCE = 0.015
"""How far (relative) a kinematic line may lie from its computed frequency: speed uncertainty and slip."""
LINE_BACKGROUND = 0.15
"""The neighbourhood (relative) whose median amplitude is a line's background."""
MIN_BACKGROUND_BINS = 4
"""Envelope-spectrum bins a line's background neighbourhood must span for its median to mean anything."""


def shortest_for_lines(fault_hz: dict[str, float]) -> tuple[float, str, float]:
    """(seconds, line name, line Hz): the shortest record whose envelope spectrum (bins of 1/duration Hz)
    gives the slowest of the lines :func:`fault_signature` reads (BPFO, BPFI, BSF) a background of
    :data:`MIN_BACKGROUND_BINS` bins in its +-:data:`LINE_BACKGROUND` neighbourhood; a shorter record's
    line heights compare a bin with its next one or two (a 300-sample record read as "diagnosable")."""
    name, f = min((("BPFO", fault_hz["bpfo_hz"]), ("BPFI", fault_hz["bpfi_hz"]), ("BSF", fault_hz["bsf_hz"])),
                  key=lambda item: item[1])
    return MIN_BACKGROUND_BINS / (2.0 * LINE_BACKGROUND * f), name, f


def line_snr(freqs: np.ndarray, amp: np.ndarray, f0: float, tol: float = LINE_TOLERANCE,
             background: float = LINE_BACKGROUND) -> float:
    """Height of a spectral line: the largest amplitude within ``tol`` (relative) of ``f0`` over the
    median amplitude within ``background`` of it (the line's own neighbourhood left out).  A spectrum too
    coarse for those (a short record: bins wider than the tolerance) takes the bin nearest ``f0`` as the line
    and every other bin as its background."""
    near = (freqs >= f0 * (1 - tol)) & (freqs <= f0 * (1 + tol))
    if not near.any():
        near = np.zeros(len(freqs), dtype=bool)
        near[int(np.argmin(np.abs(freqs - f0)))] = True
    around = (freqs >= f0 * (1 - background)) & (freqs <= f0 * (1 + background)) & ~near
    if not around.any():
        around = ~near
    return float(amp[near].max() / np.median(amp[around]))


def fault_signature(x: np.ndarray, fs: float, shaft_hz: float, fault_hz: dict[str, float],
                    band: tuple[float, float] = (2000.0, 5500.0),
                    threshold: float = 4.0) -> tuple[str, dict[str, float]]:
    """Which fault class's kinematic line stands out in the envelope spectrum of ``x``.

    ``fault_hz`` is :meth:`generator.bearing.Bearing.fault_frequencies` at ``shaft_hz``.  The envelope
    of ``x`` band-passed to ``band`` (the resonance band) is searched for BPFO (outer race), BPFI (inner
    race) and 2 x BSF or BSF (ball), each within 1.5 % (speed uncertainty, slip); the class with the
    highest :func:`line_snr` wins if it exceeds ``threshold``, else ``"normal"``.  Returns (class,
    {class: line SNR}).
    """
    freqs, amp = envelope_spectrum(x, fs, band, pad=1)
    lines = {"outer_race": (fault_hz["bpfo_hz"],), "inner_race": (fault_hz["bpfi_hz"],),
             "ball": (2 * fault_hz["bsf_hz"], fault_hz["bsf_hz"])}
    snr = {cls: max(line_snr(freqs, amp, f) for f in fs_) for cls, fs_ in lines.items()}
    best = max(snr, key=snr.get)
    return (best if snr[best] > threshold else "normal"), snr
