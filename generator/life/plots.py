"""Figures of a RUL evaluation (:func:`generator.life.evaluate.evaluate_model`), per run: the health
indicator against time, and the predicted RUL against time with the true RUL, the alpha cone of Saxena
et al. (2010) (``(1 +- alpha)`` x the true RUL) and the lambda points (``t_P + lambda (t_EoL - t_P)``).
Time and RUL in hours.  matplotlib on the Agg backend, each file published atomically
(:func:`generator.plots.save_figure`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError

H = 3600.0


def draw_run(ax_hi, ax_rul, result: dict, run_id: str) -> None:
    """One run on two axes: its health indicator (left) and its predicted RUL in the cone (right)."""
    s = result["series"][run_id]
    p = next(x for x in result["per_run"] if x["run"] == run_id)
    alpha = float(result["alpha"])
    t = np.asarray(s["t_s"]) / H
    t_eol = float(p["t_eol_s"]) / H
    if s["health_indicator"] is not None:
        ax_hi.plot(t, s["health_indicator"], lw=0.8, color="tab:blue", label="health indicator")
    ax_hi.set_xlim(0, max(t_eol, t[-1]))
    ax_hi.set_xlabel("time (h)")
    ax_hi.set_ylabel("health indicator")
    mono = p["hi_monotonicity"]
    ax_hi.set_title(f"{run_id}: health indicator" + ("" if mono is None else f", monotonicity {mono:.3f}"),
                    fontsize=9)
    # the true RUL from the first snapshot to the end of life, and its cone
    t_true = np.array([t[0], t_eol])
    r_true = t_eol - t_true
    ax_rul.fill_between(t_true, (1 - alpha) * r_true, (1 + alpha) * r_true, color="tab:green", alpha=0.18,
                        lw=0, label=f"alpha cone ({alpha:g})")
    ax_rul.plot(t_true, r_true, color="k", lw=1.0, label="true RUL")
    pred = np.asarray(s["predicted_rul_s"]) / H
    ax_rul.plot(t, pred, color="tab:red", lw=0.8, label="predicted RUL")
    rows = [row for row in result["rows"] if row["run"] == run_id]
    ax_rul.plot([row["t_cut_s"] / H for row in rows], [row["predicted_rul_s"] / H for row in rows], "o",
                ms=3.5, color="tab:red", mfc="white", label="scored estimate")
    for lam, t_lam, ok in zip(result["lambdas"], p["t_lambda_s"], p["alpha_lambda_passed"]):
        if ok is None:  # after a cut run's last snapshot: no prediction
            continue
        ax_rul.axvline(t_lam / H, color="tab:green" if ok else "tab:gray", ls=":", lw=0.9)
        ax_rul.annotate(f"$\\lambda$ {lam:g}{' in' if ok else ''}", (t_lam / H, 0.98),
                        xycoords=("data", "axes fraction"), fontsize=7, ha="right", va="top", rotation=90,
                        color="tab:green" if ok else "tab:gray")
    top = float(r_true[0]) * (1 + alpha)
    finite = pred[np.isfinite(pred)]
    if finite.size:
        top = max(top, min(float(np.percentile(finite, 98)), 3.0 * float(r_true[0])))
    ax_rul.set_ylim(0, 1.08 * top if top > 0 else 1.0)
    ax_rul.set_xlim(0, max(t_eol, t[-1]))
    ax_rul.set_xlabel("time (h)")
    ax_rul.set_ylabel("RUL (h)")
    al = p["alpha_lambda_accuracy"]
    ax_rul.set_title(f"{run_id}: PHM 2012 score {p['phm2012_score']:.3f} ({p['cuts']} cut"
                     f"{'s' * (p['cuts'] != 1)})" + ("" if al is None else f", alpha-lambda {al:.2f}"), fontsize=9)
    ax_rul.legend(loc="center right", fontsize=7)  # the top holds the lambda labels


def run_figure(result: dict, run_id: str):
    """One run's figure: health indicator and predicted RUL side by side."""
    from ..plots import pyplot

    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.4))
    draw_run(a, b, result, run_id)
    fig.tight_layout()
    return fig


def runs_figure(result: dict):
    """Every run of ``result``, one row each."""
    from ..plots import pyplot

    plt = pyplot()
    ids = [p["run"] for p in result["per_run"]]
    fig, axes = plt.subplots(len(ids), 2, figsize=(11, 3.0 * len(ids)), squeeze=False)
    for (a, b), run_id in zip(axes, ids):
        draw_run(a, b, result, run_id)
    fig.suptitle(f"{Path(result['model']).name} on {result['runs_dir']}: PHM 2012 score "
                 f"{result['phm2012_score']:.4f} (best constant {result['best_constant_phm2012_score']:.4f}, "
                 f"best proportional {result['best_proportional_phm2012_score']:.4f})", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.985))
    return fig


def check_plot_target(target: str | Path) -> None:
    """Refuse a ``--plot`` that is neither a figure file (a suffix) nor a folder: an existing file without a
    suffix."""
    target = Path(target)
    if not target.suffix and target.exists() and not target.is_dir():
        raise ConfigError(f"--plot {target}: a file without a suffix; name a folder (one figure per run) or a "
                          "figure file such as F.png (every run in one figure)")


def plot_targets(result: dict, target: str | Path) -> dict[str, Path]:
    """Where :func:`save_plots` writes: ``{"": target}`` for a file with a suffix (every run in one figure),
    else ``{run: target/run.png}`` (a folder, one figure per run)."""
    check_plot_target(target)
    target = Path(target)
    if target.suffix:
        return {"": target}
    return {p["run"]: target / f"{p['run']}.png" for p in result["per_run"]}


def save_plots(result: dict, target: str | Path) -> list[Path]:
    """Draw ``result`` to ``target`` (:func:`plot_targets`); the files written."""
    from ..plots import pyplot, save_figure

    plt = pyplot()
    written = []
    for run_id, path in plot_targets(result, target).items():
        fig = runs_figure(result) if run_id == "" else run_figure(result, run_id)
        try:
            save_figure(fig, path)
        finally:
            plt.close(fig)
        written.append(path)
    return written
