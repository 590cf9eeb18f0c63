"""Figures (matplotlib imported lazily, Agg backend, written atomically)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .analysis import envelope_spectrum


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path) -> None:
    from .shards import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".") or "png", dpi=120)


def record_figure(signal: np.ndarray, fs_hz: float, channel: str, lines_hz: dict[str, float],
                  title: str, harmonics: int = 4, max_freq_hz: float | None = None,
                  time_window_s: float = 0.1):
    """The paper's Figs. 7-10: a time signal and its envelope spectrum with fault-frequency harmonics.

    ``lines_hz`` maps a name (e.g. "BPFO") to a frequency; its first ``harmonics`` multiples are marked.
    """
    plt = _pyplot()
    fig, (ax_t, ax_e) = plt.subplots(2, 1, figsize=(9, 6.5))
    n = min(len(signal), int(time_window_s * fs_hz))
    t = np.arange(n) / fs_hz
    ax_t.plot(t * 1e3, signal[:n], lw=0.6, color="tab:blue")
    ax_t.set_xlabel("time (ms)")
    ax_t.set_ylabel(f"acceleration {channel} (m/s$^2$)")
    ax_t.set_title(title)
    freqs, amp = envelope_spectrum(signal, fs_hz)
    top = max_freq_hz or 5.5 * max(lines_hz.values(), default=100.0)
    sel = freqs <= top
    ax_e.plot(freqs[sel], amp[sel], lw=0.7, color="k")
    colours = ["tab:red", "tab:green", "tab:orange", "tab:purple"]
    for (name, f0), colour in zip(lines_hz.items(), colours):
        for k in range(1, harmonics + 1):
            ax_e.axvline(k * f0, color=colour, ls="--", lw=0.8, alpha=0.8,
                         label=f"{name} = {f0:.1f} Hz and harmonics" if k == 1 else None)
    ax_e.set_xlabel("frequency (Hz)")
    ax_e.set_ylabel("envelope amplitude (m/s$^2$)")
    ax_e.set_xlim(0, top)
    ax_e.legend(loc="upper right")
    fig.tight_layout()
    return fig


def compare_figure(pair: dict, rep: dict):
    """Simulated (left) and real (right): time signal, spectrum, envelope spectrum with fault lines."""
    from scipy import signal as sps

    plt = _pyplot()
    fs = pair["fs_hz"]
    fig, axes = plt.subplots(3, 2, figsize=(12, 9))
    colours = {"BPFO": "tab:red", "BPFI": "tab:green", "2xBSF": "tab:orange"}
    for col, (key, name_key, lines_key, side) in enumerate(
            (("sim", "sim_name", "sim_lines", "simulated"), ("real", "real_name", "real_lines", "real"))):
        x = pair[key]
        ind = rep[side]
        n = min(len(x), int(0.1 * fs))
        ax = axes[0, col]
        ax.plot(np.arange(n) / fs * 1e3, x[:n], lw=0.5)
        ax.set_title(f"{side}: {pair[name_key]}", fontsize=9)
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("acceleration (m/s$^2$)")
        ax.text(0.01, 0.97, f"RMS {ind['rms']:.3g}  crest {ind['crest_factor']:.1f}  kurtosis {ind['kurtosis']:.1f}",
                transform=ax.transAxes, va="top", fontsize=8, bbox=dict(fc="w", alpha=0.8))
        f, p = sps.welch(x - x.mean(), fs=fs, nperseg=min(len(x), 2048))
        ax = axes[1, col]
        ax.semilogy(f, p, lw=0.7)
        ax.axvspan(2000, 4000, color="0.9")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("PSD ((m/s$^2$)$^2$/Hz)")
        fe, a = envelope_spectrum(x, fs, band=(2000, min(4500, 0.45 * fs)))
        sel = fe <= 600
        ax = axes[2, col]
        ax.plot(fe[sel], a[sel], lw=0.7, color="k")
        for name, colour in colours.items():
            f0 = pair[lines_key].get(name)
            if f0:
                for k in (1, 2, 3):
                    ax.axvline(k * f0, color=colour, ls="--", lw=0.7, label=f"{name} {f0:.1f} Hz" if k == 1 else None)
        ax.set_xlim(0, 600)
        ax.set_xlabel("envelope frequency (Hz), band 2-4.5 kHz")
        ax.set_ylabel("envelope amplitude (m/s$^2$)")
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig
