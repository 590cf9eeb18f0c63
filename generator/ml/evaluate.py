"""Applying a trained model to records: window- and record-level metrics, the report and the figure.

``evaluate_dataset`` works on any :class:`generator.ml.dataset.WindowDataset`; ``evaluate_cwru``
builds one from the CWRU records of a folder (either format, any subset) at the model's sample rate,
window and transform, which is what ``faultgen evaluate`` runs.

Metrics (``classes`` order; classes without windows are left out of the means):

* ``accuracy``: fraction of windows classified correctly;
* ``macro_accuracy``: mean over classes of the per-class window recall (balanced accuracy);
* ``record_accuracy``: fraction of records whose majority vote over their windows is right (ties go
  to the class with the larger summed probability);
* ``per_class``: ``{class: {recall, precision, windows, records, record_recall}}`` (None when
  undefined);
* ``confusion``: window counts, rows = true class, columns = predicted class;
* ``per_record``: one entry per record (record, file, class, predicted, windows, window accuracy,
  votes and the record's metadata), for tables by speed, size or position.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ..errors import ConfigError

RECORD_FIELDS = ("cwru_record", "file", "fault_code", "defect_size_mils", "defect_size_mm", "load_hp", "speed_rpm",
                 "fs_native_hz", "channel")


def _safe(v: float) -> float | None:
    return None if v is None or not np.isfinite(v) else float(v)


def _plain(v):
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def metrics(y_true: np.ndarray, prob: np.ndarray, records: np.ndarray, classes: Sequence[str],
            record_info: dict[int, dict] | None = None) -> dict[str, Any]:
    """The metrics dict (see the module docstring) from per-window truth, probabilities and records."""
    k = len(classes)
    y_true = np.asarray(y_true, dtype=np.int64)
    y_pred = prob.argmax(1) if len(prob) else np.zeros(0, dtype=np.int64)
    conf = np.zeros((k, k), dtype=np.int64)
    np.add.at(conf, (y_true, y_pred), 1)
    support = conf.sum(1)
    predicted = conf.sum(0)
    recall = np.where(support > 0, np.diag(conf) / np.maximum(support, 1), np.nan)
    precision = np.where(predicted > 0, np.diag(conf) / np.maximum(predicted, 1), np.nan)
    per_record = []
    rec_true, rec_pred = [], []
    for r in np.unique(records):
        m = records == r
        votes = np.bincount(y_pred[m], minlength=k)
        tied = np.flatnonzero(votes == votes.max())
        winner = int(tied[np.argmax(prob[m][:, tied].sum(0))]) if len(tied) > 1 else int(tied[0])
        truth = int(y_true[m][0])
        rec_true.append(truth)
        rec_pred.append(winner)
        entry = {"class": classes[truth], "predicted": classes[winner], "correct": winner == truth,
                 "windows": int(m.sum()), "window_accuracy": float((y_pred[m] == truth).mean()),
                 "votes": {c: int(v) for c, v in zip(classes, votes)}}
        info = (record_info or {}).get(int(r), {"index": int(r)})
        per_record.append({**{key: _plain(v) for key, v in info.items()}, **entry})
    rec_true, rec_pred = np.array(rec_true, dtype=np.int64), np.array(rec_pred, dtype=np.int64)
    per_class = {}
    for i, c in enumerate(classes):
        rm = rec_true == i
        per_class[c] = {"recall": _safe(recall[i]), "precision": _safe(precision[i]), "windows": int(support[i]),
                        "records": int(rm.sum()),
                        "record_recall": _safe(float((rec_pred[rm] == i).mean())) if rm.any() else None}
    n = int(conf.sum())
    present = support > 0
    return {
        "accuracy": float(np.trace(conf) / n) if n else None,
        "macro_accuracy": float(np.mean(recall[present])) if present.any() else None,
        "record_accuracy": float((rec_true == rec_pred).mean()) if len(rec_true) else None,
        "per_class": per_class,
        "classes": list(classes),
        "confusion": conf.tolist(),
        "per_record": per_record,
    }


def evaluate_dataset(model, ds, batch_size: int = 256, record_fields: Sequence[str] = RECORD_FIELDS,
                     num_workers: int = 0) -> dict[str, Any]:
    """Metrics of ``model`` on every window of ``ds`` (whose classes must be the model's)."""
    from .train import predict

    prob, order, recs = predict(model, ds, batch_size=batch_size, num_workers=num_workers)
    info = {}
    for r in np.unique(recs):
        info[int(r)] = {("record" if f == "cwru_record" else f): ds.records[f][r]
                        for f in record_fields if f in ds.records}
    return metrics(ds.targets(order), prob, recs, ds.classes, info)


def check_model_input(ckpt: dict, path: str | Path) -> None:
    if len(ckpt["channels"]) != 1:
        raise ConfigError(f"{path}: the model reads {len(ckpt['channels'])} channels "
                          f"({', '.join(ckpt['channels'])}); a CWRU channel is one accelerometer")


def evaluate_cwru(model_path: str | Path, directory: str | Path | None = None, channel: str = "DE",
                  stride: int | None = None, records: Sequence[int] | None = None, batch_size: int = 256,
                  warn: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Load a model file and evaluate it on the CWRU records of ``directory`` (see the module docstring)."""
    from .cwru import check_channel
    from .dataset import cwru_dataset
    from .train import load_checkpoint

    channel = check_channel(channel)
    ckpt, model = load_checkpoint(model_path)
    check_model_input(ckpt, model_path)
    warn = warn or (lambda msg: print(f"faultgen: warning: {msg}", file=sys.stderr))
    if abs(ckpt["fs_hz"] - 12000.0) > 1e-6:
        warn(f"the model runs at {ckpt['fs_hz']:g} Hz: CWRU records are resampled to it "
             "(12 kHz records hold nothing above 6 kHz)")
    ds = cwru_dataset(directory, channel=channel, fs_hz=ckpt["fs_hz"], records=records, warn=warn,
                      window=ckpt["window"], stride=stride or ckpt["window"], transform=ckpt["transform"],
                      classes=ckpt["classes"])
    short = ds.records["file"][ds.records["n_windows"] == 0]
    for name in short:
        warn(f"{name}: shorter than one {ckpt['window']}-sample window, left out")
    result = evaluate_dataset(model, ds, batch_size=batch_size)
    ds.close()
    return result


def format_report(result: dict[str, Any], title: str = "", max_wrong: int = 12) -> str:
    """The printed summary: accuracies, per-class recall and the confusion matrix."""
    classes = result["classes"]
    n_win = sum(map(sum, result["confusion"]))
    n_rec = len(result["per_record"])

    def pct(v):
        return "  n/a" if v is None else f"{100 * v:5.1f}%"

    lines = [title] if title else []
    lines += [f"records: {n_rec}, windows: {n_win}",
              f"window accuracy {pct(result['accuracy'])}   macro (mean class recall) {pct(result['macro_accuracy'])}"
              f"   record accuracy (majority vote) {pct(result['record_accuracy'])}",
              "", f"{'class':<12}{'recall':>8}{'precision':>11}{'windows':>9}{'records':>9}{'rec. recall':>13}"]
    for c in classes:
        pc = result["per_class"][c]
        lines.append(f"{c:<12}{pct(pc['recall']):>8}{pct(pc['precision']):>11}{pc['windows']:>9}{pc['records']:>9}"
                     f"{pct(pc['record_recall']):>13}")
    width = max(11, max(len(c) for c in classes) + 1)
    lines += ["", "confusion matrix (windows; rows = true class, columns = predicted)",
              " " * 12 + "".join(f"{c:>{width}}" for c in classes)]
    for c, row in zip(classes, result["confusion"]):
        lines.append(f"{c:<12}" + "".join(f"{v:>{width}d}" for v in row))
    wrong = [r for r in result["per_record"] if not r["correct"]]
    if wrong:
        lines += ["", "misclassified records (majority vote):"]
        for r in wrong[:max_wrong]:
            name = r.get("file", r.get("record", r.get("index")))
            lines.append(f"  {name}: {r['class']} -> {r['predicted']} ({100 * r['window_accuracy']:.0f}% of "
                         f"{r['windows']} windows right)")
        if len(wrong) > max_wrong:
            lines.append(f"  ... and {len(wrong) - max_wrong} more (per_record in --json)")
    return "\n".join(lines)


def confusion_figure(result: dict[str, Any], title: str = ""):
    """The confusion matrix as a figure: cells coloured by row-normalised recall, labelled with counts."""
    from ..plots import _pyplot

    plt = _pyplot()
    classes = result["classes"]
    conf = np.asarray(result["confusion"], dtype=float)
    rows = conf.sum(1, keepdims=True)
    norm = np.divide(conf, rows, out=np.zeros_like(conf), where=rows > 0)
    fig, ax = plt.subplots(figsize=(5.8, 5.0))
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
    fig.colorbar(im, ax=ax, fraction=0.046, label="fraction of the true class")
    fig.tight_layout()
    return fig


def write_json(result: dict[str, Any], path: str | Path) -> None:
    from ..shards import atomic_path

    with atomic_path(Path(path)) as tmp:
        tmp.write_text(json.dumps(result, indent=1) + "\n")
