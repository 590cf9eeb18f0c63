"""Every figure faultgen draws (matplotlib imported lazily, Agg backend, written atomically by
:func:`save_figure`): a record and its envelope spectrum, simulated against real, a corpus's coverage,
a classifier's confusion matrix."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .analysis import envelope_spectrum


def pyplot():
    """matplotlib.pyplot on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


NEEDS_TOOLS = {"pgf"}  # formats matplotlib writes only through an outside program (LaTeX)


def figure_formats() -> set[str]:
    """The formats matplotlib writes a figure in by itself (png, pdf, svg, ...; not pgf, which needs LaTeX)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return set(FigureCanvasBase.get_supported_filetypes()) - NEEDS_TOOLS


def figure_format(path: str | Path) -> str:
    """The format a figure written to ``path`` takes: its suffix, lower case; png without one."""
    return Path(path).suffix.lstrip(".").lower() or "png"


def save_figure(fig, path: str | Path) -> None:
    from .io.atomic import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=figure_format(path), dpi=120)


def record_figure(signal: np.ndarray, fs_hz: float, channel: str, lines_hz: dict[str, float],
                  title: str, harmonics: int = 4, max_freq_hz: float | None = None,
                  time_window_s: float = 0.1):
    """The paper's Figs. 7-10: a time signal and its envelope spectrum with fault-frequency harmonics.

    ``lines_hz`` maps a name (e.g. "BPFO") to a frequency; its first ``harmonics`` multiples are marked.
    """
    plt = pyplot()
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

    plt = pyplot()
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


def coverage_figure(summary, max_values: int = 12):
    """Class balance and one bar chart (or histogram, above ``max_values`` distinct values) of record
    counts per swept parameter of a :class:`generator.io.summary.Summary`."""
    plt = pyplot()
    varying = summary.varying()
    n = 1 + len(varying)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    flat = axes.ravel()
    names = sorted(summary.classes, key=summary.class_names.index)
    flat[0].bar(names, [summary.classes[c] for c in names], color="tab:blue")
    flat[0].set_title("records per class")
    flat[0].tick_params(axis="x", rotation=20)
    for ax, (column, counts) in zip(flat[1:], varying.items()):
        unit = summary.units.get(column, "")
        numeric = all(isinstance(v, (int, float)) for v in counts)
        if numeric and len(counts) > max_values:
            ax.hist(summary.columns[column], bins=20, color="tab:green")
        else:
            keys = sorted(counts) if numeric else sorted(counts, key=str)
            ax.bar([f"{k:g}" if isinstance(k, float) else str(k) for k in keys], [counts[k] for k in keys],
                   color="tab:green")
            ax.tick_params(axis="x", rotation=30)
        ax.set_title(f"{column}{f' [{unit}]' if unit else ''}")
        ax.set_ylabel("records")
    for ax in flat[n:]:
        ax.axis("off")
    fig.suptitle(f"{summary.path.name}: {summary.n_records} records")
    fig.tight_layout()
    return fig


def confusion_figure(result: dict, title: str = ""):
    """The confusion matrix of an evaluation result (``classes``, ``confusion``, ``accuracy``,
    ``macro_accuracy``) as a figure: cells coloured by row-normalised recall, labelled with counts."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.8, 5.0))
    im = _draw_confusion(ax, result, title)
    fig.colorbar(im, ax=ax, fraction=0.046, label="fraction of the true class")
    fig.tight_layout()
    return fig


def _draw_confusion(ax, result: dict, title: str = ""):
    """The confusion matrix of ``result`` on ``ax``: cells coloured by row-normalised recall, labelled with
    counts and recall; returns the image (for a colour bar)."""
    classes = result["classes"]
    conf = np.asarray(result["confusion"], dtype=float)
    rows = conf.sum(1, keepdims=True)
    norm = np.divide(conf, rows, out=np.zeros_like(conf), where=rows > 0)
    im = ax.imshow(norm, vmin=0, vmax=1, cmap="Blues")
    for i in range(len(classes)):
        for j in range(len(classes)):
            ax.text(j, i, f"{int(conf[i, j])}\n{100 * norm[i, j]:.0f}%", ha="center", va="center", fontsize=8,
                    color="white" if norm[i, j] > 0.6 else "black")
    ax.set_xticks(range(len(classes)), classes, rotation=30, ha="right")
    ax.set_yticks(range(len(classes)), classes)
    ax.set_xlabel("predicted class")
    ax.set_ylabel("true class")
    acc = result["accuracy"]
    ax.set_title(title or (f"window accuracy {100 * acc:.1f}%, macro {100 * result['macro_accuracy']:.1f}%"
                           if acc is not None else "no windows"))
    return im


def evaluation_figure(result: dict, title: str = ""):
    """An evaluation result as three panels: the confusion matrix (as :func:`confusion_figure`), the records'
    reliability diagram (accuracy against the calibrated probability of the call per bin, the bar's width
    its bin, the diagonal perfect calibration; in the title the ECE swept and the ECE of these 10 bins, Guo et
    al. 2017) and the risk-coverage curve
    (accuracy of the records called, in order of confidence, against the share called)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15.0, 4.8))
    _draw_confusion(axes[0], result, title)
    cal = result.get("calibration") or {}
    ax = axes[1]
    bins = [b for b in cal.get("reliability_records", []) if b["n"]]
    ax.plot([0, 1], [0, 1], color="0.6", linestyle="--", linewidth=1, label="perfect calibration")
    if bins:
        ax.bar([(b["lo"] + b["hi"]) / 2 for b in bins], [b["accuracy"] for b in bins],
               width=[b["hi"] - b["lo"] for b in bins], edgecolor="black", alpha=0.7, label="records' accuracy")
        ax.plot([b["confidence"] for b in bins], [b["accuracy"] for b in bins], "o", color="C3",
                label="mean probability of the bin")
        for b in bins:
            ax.text((b["lo"] + b["hi"]) / 2, b["accuracy"] + 0.02, str(b["n"]), ha="center", fontsize=7)
    ece, width = cal.get("ece_records"), cal.get("ece_records_equal_width")
    ax.set_title("reliability over records" + (f" (ECE {ece:.3f} swept, {width:.3f} in these bins)"
                                               if ece is not None and width is not None else ""))
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.08)
    ax.set_xlabel(f"probability of the call ({cal.get('record_probability', 'mean')} of the windows, "
                  f"T = {cal.get('temperature', 1):g})")
    ax.set_ylabel("accuracy")
    ax.legend(fontsize=7, loc="upper left")
    ax = axes[2]
    curve = (result.get("risk_coverage") or {}).get("curve") or []
    if curve:
        ax.plot([p["coverage"] for p in curve], [p["accuracy"] for p in curve], drawstyle="steps-post")
    ax.axvline(0.7, color="0.6", linestyle=":", linewidth=1)
    ax.set_xlim(0, 1.02)
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("share of records called (coverage)")
    ax.set_ylabel("accuracy of the records called")
    signal = (result.get("risk_coverage") or {}).get("confidence", "entropy")
    ax.set_title(f"risk-coverage (records in order of confidence: {signal})")
    fig.tight_layout()
    return fig
