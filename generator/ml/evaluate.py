"""Applying a trained model to records: window- and record-level metrics and the printed report (the
confusion-matrix figure is :func:`generator.plots.confusion_figure`).

``evaluate_dataset`` works on any :class:`generator.ml.dataset.WindowDataset`; ``evaluate_index``
builds one from the records of a record index (:mod:`generator.realdata.index`) at the model's sample
rate, window and transform, which is what ``faultgen evaluate --index`` runs; ``evaluate_cwru`` is the
same on the index of a CWRU folder (:func:`generator.realdata.cwru.index`, ``--cwru``).

Before any window is classified every record is read (resampled to the model's rate with the
anti-alias filter of :func:`generator.sensor.resample`, scaled to m/s^2): a missing, truncated or
unreadable file, an unknown label, a NaN sample or a record shorter than one window stops it with one
line naming the index file and row.  The order-domain transforms take each record's own speed.  A
record whose speed or bearing lies outside what the model was trained on (the model file's
``training_domain``) gets one warning.

Metrics (``classes`` order; classes without windows are left out of the means):

* ``accuracy``: fraction of windows classified correctly;
* ``macro_accuracy``: mean over classes of the per-class window recall (balanced accuracy);
* ``record_accuracy``: fraction of records whose majority vote over their windows is right (ties go
  to the class with the larger summed probability);
* ``per_class``: ``{class: {recall, precision, windows, records, record_recall}}`` (None when
  undefined);
* ``confusion``: window counts, rows = true class, columns = predicted class;
* ``per_record``: one entry per record (record, file, class, predicted, windows, window accuracy,
  votes and the record's metadata), for tables by speed, size or position, and its calibrated
  ``probabilities`` ({class: p}, by the record-probability rule, default the record mean of the window
  probabilities), ``probability`` (that of the call), ``signals`` (every confidence signal of
  :func:`generator.ml.calibration.confidence_signals`), ``confidence`` (the chosen signal, default
  ``1 - H / ln K`` of the record's mean probability), ``called`` (False where the confidence is below
  ``abstain_below``) and ``window_probabilities`` (per window, tempered);
* ``calibration``: the temperature and where it came from, the ``record_probability`` rule, the expected calibration error over records
  (probability of the call against its correctness) and over windows by the equal-mass monotone sweep
  (:func:`generator.ml.calibration.ece_sweep`; ``ece_records_bins`` its bins) and by 10 equal-width bins
  (``..._equal_width``), and the records' reliability bins (equal-width);
* ``risk_coverage``: accuracy of the records called against the share called, in order of confidence
  (``confidence`` names the signal; :mod:`generator.ml.calibration`), ``record_accuracy_at_coverage`` at
  0.5 ... 1.0, and with ``abstain_below``: ``coverage`` and ``record_accuracy_called``.

A model file adapted by ``faultgen adapt`` carries a decision: the classes its label-shift estimate kept
(:mod:`generator.ml.labelshift`); the others' probability is set to zero before anything is counted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import ConfigError
from ..errors import warn as user_warning

RECORD_FIELDS = ("record", "file", "index_row", "channel", "speed_rpm", "fs_native_hz", "bearing", "group")
"""Per-record metadata copied into ``per_record`` where the dataset has it (an index's extra columns too)."""


def _safe(v: float) -> float | None:
    return None if v is None or not np.isfinite(v) else float(v)


def _plain(v):
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def metrics(y_true: np.ndarray, prob: np.ndarray, records: np.ndarray, classes: Sequence[str],
            record_info: dict[int, dict] | None = None, temperature: float | None = None,
            abstain_below: float | None = None, temperature_from: str = "default",
            confidence: str | None = None, record_probability: str | None = None) -> dict[str, Any]:
    """The metrics dict (see the module docstring) from per-window truth, probabilities and records;
    ``temperature`` of the reported probabilities (None: :data:`generator.ml.calibration.DEFAULT_TEMPERATURE`),
    ``abstain_below``: the confidence under which a record is left uncalled, ``confidence`` the signal that
    orders the records (:data:`generator.ml.calibration.CONFIDENCES`; None: the default; a ``line-`` one
    ranks by entropy until :func:`attach_signatures` re-ranks), ``record_probability`` the rule of the
    record's probability (:data:`generator.ml.calibration.RECORD_PROBABILITIES`)."""
    from . import calibration as cal

    temperature = cal.DEFAULT_TEMPERATURE if temperature is None else float(temperature)
    confidence = confidence or cal.DEFAULT_CONFIDENCE
    rule = record_probability or cal.DEFAULT_RECORD_PROBABILITY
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
    tempered = cal.temper(prob, temperature) if len(prob) else prob
    ids, mean_raw = cal.record_probabilities(prob, records) if len(prob) else (np.zeros(0), np.zeros((0, k)))
    _, rec_prob = cal.record_probability_rule(prob, records, rule, temperature) if len(prob) else (None, None)
    position = {r: i for i, r in enumerate(ids.tolist())}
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
        i = position[r.item() if isinstance(r, np.generic) else r]
        p_rec = rec_prob[i]
        signals = cal.confidence_signals(mean_raw[i:i + 1], votes[None], np.array([winner]))
        entry.update({"probabilities": {c: float(v) for c, v in zip(classes, p_rec)},
                      "probability": float(p_rec[winner]),
                      "signals": {name: float(v[0]) for name, v in signals.items()},
                      "window_probabilities": np.round(tempered[m], 6).tolist()})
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
    ok = [bool(r["correct"]) for r in per_record]
    p_call = [r["probability"] for r in per_record]
    win_ok = y_pred == y_true
    calibration = {"temperature": temperature, "temperature_from": temperature_from, "record_probability": rule,
                   "ece_estimator": "equal-mass monotone sweep (Roelofs et al. 2022)",
                   "ece_records": cal.ece_sweep(p_call, ok)[0], "ece_records_bins": cal.ece_sweep(p_call, ok)[1],
                   "ece_windows": cal.ece_sweep(tempered.max(1), win_ok)[0] if len(prob) else None,
                   "ece_records_equal_width": cal.expected_calibration_error(p_call, ok),
                   "ece_windows_equal_width": (cal.expected_calibration_error(tempered.max(1), win_ok) if len(prob)
                                               else None),
                   "reliability_records": cal.reliability(p_call, ok)}
    out = {
        "accuracy": float(np.trace(conf) / n) if n else None,
        "macro_accuracy": float(np.mean(recall[present])) if present.any() else None,
        "record_accuracy": float((rec_true == rec_pred).mean()) if len(rec_true) else None,
        "per_class": per_class,
        "classes": list(classes),
        "confusion": conf.tolist(),
        "per_record": per_record,
        "calibration": calibration,
    }
    rank_records(out, confidence, abstain_below)
    return out


def rank_records(result: dict[str, Any], confidence: str, abstain_below: float | None) -> None:
    """Set each record's ``confidence`` (its ``signals[confidence]``; a ``line-`` signal the record lacks, before
    :func:`attach_signatures`: its entropy), ``called`` and the ``risk_coverage`` section of ``result`` from
    the records' signals."""
    from . import calibration as cal

    if confidence not in cal.CONFIDENCES:
        raise ConfigError(f"--confidence {confidence}: one of {', '.join(cal.CONFIDENCES)}")
    per_record = result["per_record"]
    for r in per_record:
        r["confidence"] = float(r["signals"].get(confidence, r["signals"]["entropy"]))
        r["called"] = abstain_below is None or r["confidence"] >= abstain_below
    ok = [bool(r["correct"]) for r in per_record]
    curve = cal.risk_coverage([r["confidence"] for r in per_record], ok)
    called = [r for r in per_record if r["called"]]
    signal = confidence if all(confidence in r["signals"] for r in per_record) else cal.DEFAULT_CONFIDENCE
    result["risk_coverage"] = {
        "confidence": signal, "abstain_below": abstain_below,
        "coverage": len(called) / len(per_record) if per_record else None,
        "record_accuracy_called": (float(np.mean([r["correct"] for r in called])) if called else None),
        "record_accuracy_at_coverage": {f"{c:g}": cal.accuracy_at_coverage(curve, c) for c in cal.COVERAGES},
        "area_under_curve": cal.area_under_curve(curve), "curve": curve}


def evaluate_dataset(model, ds, batch_size: int = 256, record_fields: Sequence[str] = RECORD_FIELDS,
                     num_workers: int = 0, decision: Mapping[str, Any] | None = None,
                     temperature: float | None = None, abstain_below: float | None = None,
                     temperature_from: str = "default", confidence: str | None = None,
                     record_probability: str | None = None) -> dict[str, Any]:
    """Metrics of ``model`` on every window of ``ds`` (whose classes must be the model's); ``decision``: a
    model file's label-shift decision (:func:`model_decision`), whose dropped classes are masked out."""
    from .labelshift import keep_mask, mask_probabilities
    from .train import predict

    prob, order, recs = predict(model, ds, batch_size=batch_size, num_workers=num_workers)
    prob = mask_probabilities(prob, keep_mask(decision, ds.classes))
    info = {}
    for r in np.unique(recs):
        info[int(r)] = {f: ds.records[f][r] for f in record_fields if f in ds.records}
    out = metrics(ds.targets(order), prob, recs, ds.classes, info, temperature=temperature,
                  abstain_below=abstain_below, temperature_from=temperature_from, confidence=confidence,
                  record_probability=record_probability)
    if decision:
        out["decision"] = {"classes": list(decision["classes"]), "dropped": list(decision.get("dropped", []))}
    return out


def window_probabilities(model_path: str | Path, index, batch_size: int = 256) -> dict[str, Any]:
    """The window probabilities :func:`evaluate_index` computes, to measure record rules side by side without
    reading the records again: ``prob`` [N, K] (the label-shift mask applied), ``member_prob`` [M, N, K] (each
    ensemble member's; a single model: one), ``records`` [N], ``y`` [N] (the windows' true classes) and
    ``classes``."""
    from ..realdata.index import RecordIndex, read_index
    from .dataset import index_dataset
    from .labelshift import keep_mask, mask_probabilities
    from .model import Ensemble
    from .modelfile import load_checkpoint
    from .train import predict

    ckpt, model = load_checkpoint(model_path)
    check_model_input(ckpt, model_path)
    idx = index if isinstance(index, RecordIndex) else read_index(index)
    ds = index_dataset(idx, fs_hz=float(ckpt["fs_hz"]), window=ckpt["window"], stride=ckpt["window"],
                       transform=ckpt["transform"], classes=ckpt["classes"])
    try:
        ds.sources[0].load_all()
        keep = keep_mask(model_decision(ckpt), ds.classes)
        prob, order, recs = predict(model, ds, batch_size=batch_size)
        member_prob = np.stack([mask_probabilities(predict(m, ds, batch_size=batch_size)[0], keep)
                                for m in (model.members if isinstance(model, Ensemble) else [model])])
        return {"prob": mask_probabilities(prob, keep), "member_prob": member_prob, "records": recs,
                "y": ds.targets(order), "classes": list(ds.classes)}
    finally:
        ds.close()


def model_decision(ckpt: Mapping[str, Any]) -> dict | None:
    """The label-shift decision of a model file's last adaptation (None: every class, as trained)."""
    entries = ckpt.get("adaptations") or []
    return (entries[-1] or {}).get("decision") if entries and isinstance(entries[-1], dict) else None


def model_temperature(ckpt: Mapping[str, Any], temperature: float | None) -> tuple[float, str]:
    """(temperature, where it came from): the option, else the model file's ``calibration``, else the default."""
    from .calibration import DEFAULT_TEMPERATURE

    if temperature is not None:
        if not temperature > 0:
            raise ConfigError(f"--temperature {temperature:g}: must be positive")
        return float(temperature), "--temperature"
    own = (ckpt.get("calibration") or {}).get("temperature") if isinstance(ckpt.get("calibration"), dict) else None
    if own is not None:
        return float(own), "the model file"
    return DEFAULT_TEMPERATURE, "default (chosen on CWRU 1797 rpm records)"


def check_model_input(ckpt: dict, path: str | Path) -> None:
    if len(ckpt["channels"]) != 1:
        raise ConfigError(f"{path}: the model reads {len(ckpt['channels'])} channels "
                          f"({', '.join(ckpt['channels'])}); a real record is one sensor")


def input_warnings(ckpt: dict, source) -> list[str]:
    """What evaluate, adapt and fine-tune say of real records (``source``, an
    :class:`generator.realdata.source.IndexSource`) before they use them with the model file ``ckpt``: a
    line per rate below the model's (those records are resampled up and hold nothing above their Nyquist
    frequency), and one per record whose speed or bearing lies outside the model's training domain."""
    from .train import outside_training_domain

    fs = float(ckpt["fs_hz"])
    out = [f"the model runs at {fs:g} Hz: records at {rate:g} Hz are resampled up to it (they hold nothing "
           f"above {rate / 2:g} Hz)" for rate in sorted({float(v) for v in source.columns["fs_native_hz"] if v < fs})]
    same: dict[str, list[str]] = {}  # the same reason for many records: one line, with a count
    fast: list[tuple[float, str]] = []  # records at speeds outside the training range: one line for them all
    for r in range(source.n_records):
        speed = float(source.columns["speed_rpm"][r])
        if outside_training_domain(ckpt, speed):
            fast.append((speed, source.where(r)))
        reasons = outside_training_domain(ckpt, None, source.bearings[r])
        if reasons:
            same.setdefault("; ".join(reasons), []).append(source.where(r))

    def records(where: list[str]) -> str:
        if len(where) == 1:
            return where[0]
        more = f" and {len(where) - 2} more" if len(where) > 2 else ""
        return f"{len(where)} records ({', '.join(where[:2])}{more})"

    if fast:
        lo, hi = (ckpt.get("training_domain") or {})["speed_rpm"]
        speeds = sorted(v for v, _ in fast)
        at = f"{speeds[0]:.4g} rpm" if speeds[0] == speeds[-1] else f"{speeds[0]:.4g}-{speeds[-1]:.4g} rpm"
        verb = "are" if speeds[0] != speeds[-1] else "is"
        out.append(f"{records([w for _, w in fast])}: speed{'s' * (speeds[0] != speeds[-1])} {at} {verb} outside "
                   f"the training range {lo:.4g}-{hi:.4g} rpm")
    out += [f"{records(where)}: {reason}" for reason, where in same.items()]
    return out


def evaluate_index(model_path: str | Path, index, stride: int | None = None, records: Sequence | None = None,
                   batch_size: int = 256, warn: Callable[[str], None] | None = None,
                   loaded: tuple | None = None, temperature: float | None = None,
                   abstain_below: float | None = None, signatures: bool = False, confidence: str | None = None,
                   record_probability: str | None = None) -> dict[str, Any]:
    """Load a model file and evaluate it on the records of ``index`` (a CSV path or a
    :class:`generator.realdata.index.RecordIndex`); ``records`` keeps the rows whose ``record`` column
    is one of them; ``loaded``: the model file's ``load_checkpoint`` result, when the caller has it; a
    ``line-`` ``confidence`` reads the records' signatures (as ``signatures``)."""
    from . import calibration as cal
    from ..realdata.index import RecordIndex, read_index
    from .dataset import index_dataset
    from .modelfile import load_checkpoint

    confidence = confidence or cal.DEFAULT_CONFIDENCE
    if confidence not in cal.CONFIDENCES:
        raise ConfigError(f"--confidence {confidence}: one of {', '.join(cal.CONFIDENCES)}")
    if (record_probability or cal.DEFAULT_RECORD_PROBABILITY) not in cal.RECORD_PROBABILITIES:
        raise ConfigError(f"--record-probability {record_probability}: one of {', '.join(cal.RECORD_PROBABILITIES)}")
    signatures = signatures or confidence in cal.LINE_CONFIDENCES
    ckpt, model = loaded or load_checkpoint(model_path)
    check_model_input(ckpt, model_path)
    warn = warn or user_warning
    idx = index if isinstance(index, RecordIndex) else read_index(index)
    idx = idx.select_records(records)
    fs = float(ckpt["fs_hz"])
    ds = index_dataset(idx, fs_hz=fs, window=ckpt["window"], stride=stride or ckpt["window"],
                       transform=ckpt["transform"], classes=ckpt["classes"])
    try:
        source = ds.sources[0]
        for line in input_warnings(ckpt, source):
            warn(line)
        source.load_all()
        extra = tuple(k for r in idx.rows for k in r.extra)
        fields = tuple(dict.fromkeys(RECORD_FIELDS + extra))
        temp, origin = model_temperature(ckpt, temperature)
        result = evaluate_dataset(model, ds, batch_size=batch_size, record_fields=fields,
                                  decision=model_decision(ckpt), temperature=temp, abstain_below=abstain_below,
                                  temperature_from=origin, confidence=confidence,
                                  record_probability=record_probability)
    finally:
        ds.close()
    result["by_speed"] = by_speed(result)
    if signatures:
        attach_signatures(result, idx)
        rank_records(result, confidence, abstain_below)
    return result


def attach_signatures(result: dict[str, Any], idx) -> None:
    """Each record's kinematic signature beside its call (:func:`generator.realdata.signatures.record_signatures`,
    read from the signal and the bearing only): ``signature``, ``line_visible`` (the called class's line is
    the one that stands highest, or no line stands for a ``normal`` call), ``line_snr`` ({class: height}),
    ``line_evidence`` (:func:`generator.ml.calibration.line_evidence`) and the ``line-`` confidence signals
    in ``signals`` (:func:`rank_records` orders by them)."""
    from ..realdata.index import RecordIndex
    from ..realdata.signatures import THRESHOLD, record_signatures
    from .calibration import line_confidences, line_evidence

    for entry, row in zip(result["per_record"], idx.rows):
        sig = record_signatures(RecordIndex([row], idx.base, idx.name))[0]
        entry["signature"] = sig["signature"]
        entry["line_visible"] = sig["signature"] == entry["predicted"]
        entry["line_snr"] = sig["snr"]
        z = float(line_evidence([entry["predicted"]], [sig["snr"]], THRESHOLD)[0])
        entry["line_evidence"] = z
        line = line_confidences(np.array([entry["signals"]["entropy"]]), np.array([entry["line_visible"]]), np.array([z]))
        entry["signals"].update({name: float(v[0]) for name, v in line.items()})


def record_speed(r: Mapping[str, Any]) -> int:
    """A per-record result's speed for the tables (rpm, rounded): its table's nominal speed where the index
    has one (``speed_rpm_nominal``: a CWRU .mat file's own RPM value differs from it by a few rpm), else its
    ``speed_rpm``."""
    return round(r.get("speed_rpm_nominal") or r["speed_rpm"])


def by_speed(result: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Recall per speed and class from ``result["per_record"]``: ``{"1797/ball": {"records", "windows",
    "window_recall" (windows right / windows), "record_recall" (majority votes right / records)}, ...}``, for
    each speed (fastest first) and ``all``, and ``"SPEED/macro"``: the mean over the classes present there
    (the window macro accuracy of those records)."""
    per_record = result["per_record"]
    out: dict[str, dict[str, Any]] = {}
    speeds = sorted({record_speed(r) for r in per_record}, reverse=True)
    for speed, recs in [(s, [r for r in per_record if record_speed(r) == s]) for s in speeds] + [("all", per_record)]:
        recalls, rec_recalls = [], []
        for c in result["classes"]:
            rc = [r for r in recs if r["class"] == c]
            if not rc:
                continue
            win = sum(r["windows"] for r in rc)
            right = sum(r["window_accuracy"] * r["windows"] for r in rc)
            good = sum(bool(r["correct"]) for r in rc)
            recalls.append(right / win if win else float("nan"))
            rec_recalls.append(good / len(rc))
            out[f"{speed}/{c}"] = {"records": len(rc), "windows": win, "window_recall": recalls[-1],
                                   "record_recall": rec_recalls[-1]}
        if recalls:
            out[f"{speed}/macro"] = {"window_recall": float(np.mean(recalls)),
                                     "record_recall": float(np.mean(rec_recalls))}
    return out


def format_by_speed(table: Mapping[str, Mapping[str, Any]]) -> str:
    """:func:`by_speed` as printed rows: speed, class, records, windows, window recall, record recall."""
    lines = ["per speed and class (window recall = share of windows right; record recall = majority votes right)",
             f"{'speed':>6} {'class':<11} {'records':>7} {'windows':>8} {'window recall':>14} {'record recall':>14}"]
    last = None
    for key, v in table.items():
        speed, c = key.split("/", 1)
        if last is not None and speed != last:
            lines.append("")
        last = speed
        if c == "macro":
            lines.append(f"{speed:>6} {'macro':<11} {'':>7} {'':>8} {v['window_recall']:>14.3f} "
                         f"{v['record_recall']:>14.3f}")
        else:
            good = round(v["record_recall"] * v["records"])
            lines.append(f"{speed:>6} {c:<11} {v['records']:>7} {v['windows']:>8} {v['window_recall']:>14.3f} "
                         f"{good:>8}/{v['records']:<5}")
    return "\n".join(lines)


def evaluate_cwru(model_path: str | Path, directory: str | Path | None = None, channel: str | None = None,
                  stride: int | None = None, records: Sequence[int | str] | None = None, batch_size: int = 256,
                  warn: Callable[[str], None] | None = None, temperature: float | None = None,
                  abstain_below: float | None = None, signatures: bool = False, confidence: str | None = None,
                  record_probability: str | None = None) -> dict[str, Any]:
    """:func:`evaluate_index` on the index of the CWRU records of ``directory`` (default
    :func:`generator.realdata.cwru.default_dir`); ``channel`` None: each record on its own end; ``records``:
    record numbers or ranges (:func:`generator.realdata.cwru.index` names those the registry or the folder
    lacks)."""
    from ..realdata import cwru
    from .modelfile import load_checkpoint

    loaded = load_checkpoint(model_path)  # the model file first: its faults come before the folder's
    warn = warn or user_warning
    idx = cwru.require_index(directory, channel=channel, records=records, warn=warn)
    return evaluate_index(model_path, idx, stride=stride, batch_size=batch_size, warn=warn, loaded=loaded,
                          temperature=temperature, abstain_below=abstain_below, signatures=signatures,
                          confidence=confidence, record_probability=record_probability)


def format_evaluation(result: dict[str, Any], title: str = "", max_wrong: int = 12) -> str:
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
    cal, sel = result.get("calibration"), result.get("risk_coverage")
    if cal and sel:
        def num(v):
            return "n/a" if v is None else f"{v:.3f}"

        lines += ["", f"record probabilities ({cal.get('record_probability', 'mean')} of the windows', temperature "
                      f"{cal['temperature']:g}, {cal['temperature_from']}): "
                      f"ECE over records {num(cal['ece_records'])}, over windows {num(cal['ece_windows'])} "
                      f"(equal-mass bins, monotone sweep; 10 equal-width bins: "
                      f"{num(cal.get('ece_records_equal_width'))}, {num(cal.get('ece_windows_equal_width'))})",
                  f"risk-coverage (records called in order of confidence, {sel.get('confidence', 'entropy')}): "
                  + ", ".join(
                      f"{100 * float(c):.0f}% called {pct(v).strip()} right"
                      for c, v in sel["record_accuracy_at_coverage"].items())]
        if sel["abstain_below"] is not None:
            n_called = sum(bool(r["called"]) for r in result["per_record"])
            lines.append(f"abstaining below confidence {sel['abstain_below']:g}: {n_called} of {n_rec} records "
                         f"called ({pct(sel['coverage']).strip()}), {pct(sel['record_accuracy_called']).strip()} "
                         "of them right; the others: not diagnosable from this record by this model")
    if result.get("decision"):
        lines.append(f"classes dropped by the model's adaptation (masked out): "
                     f"{', '.join(result['decision']['dropped']) or 'none'}")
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




def format_records(result: dict[str, Any]) -> str:
    """One row per record: its class, the call, the calibrated probability of the call, the confidence,
    whether it was called, and (with signatures) the kinematic signature and whether the called class's line
    is the visible one."""
    sig = any("signature" in r for r in result["per_record"])
    head = f"{'record':<24} {'class':<11} {'call':<11} {'prob.':>6} {'conf.':>6} {'called':>6}"
    signal = (result.get("risk_coverage") or {}).get("confidence", "entropy")
    lines = [f"per record (prob. = probability of the call; conf. = its confidence, {signal})",
             head + (f"  {'signature':<11} {'line of the call'}" if sig else "")]
    for r in result["per_record"]:
        name = str(r.get("file", r.get("record", r.get("index"))))
        row = (f"{name[:24]:<24} {r['class']:<11} {r['predicted']:<11} {r['probability']:>6.3f} "
               f"{r['confidence']:>6.3f} {'yes' if r['called'] else 'no':>6}")
        if sig:
            seen = r.get("line_visible")
            what = ("no line stands (as for normal)" if r["predicted"] == "normal" else "visible") if seen else (
                "a line stands (not normal)" if r["predicted"] == "normal" else "not visible")
            row += f"  {r.get('signature', ''):<11} {what}"
        lines.append(row)
    return "\n".join(lines)
