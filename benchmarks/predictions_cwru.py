"""Predictions a user can act on, on the shared CWRU drive-end records: adaptation that never hurts,
calibrated probabilities, abstention.

From one sim-trained model file (``--model``), on the 46 drive-end records of ``../shared/cwru`` (12 kHz DE
faults at 1797, 1772 and 1750 rpm and the normal baseline; :func:`adapt_cwru.drive_end_rows`):

* **Adaptation** (``faultgen adapt``'s function with its defaults: ``--method`` (cbst), the EM label-shift
  estimate, the guard) on each target, evaluated on the same records (transductive), beside the same
  model not adapted, window macro accuracy: the 46 whole, each speed alone, the 46 without each class
  (a rig without a healthy record, without ball faults, ...), and the benchmark protocol (b) of
  ``adapt_cwru.py`` (adapt on 1797 rpm, evaluate on 1772 and 1750).  One line per target
  (``target=NAME source=... adapted=... gain=... kept=...`` and the guard's own line), then
  ``adapt_gain_min=`` (the smallest adapted-minus-source macro over the targets; target: >= -0.01).
* **Calibration** over the records (``faultgen evaluate``'s result, its defaults): ``ece=``
  over the 46 (target <= 0.05) by the reported estimator (equal-mass bins, monotone sweep; ``ece_bins=``
  the bins it used), ``ece_1772_1750=`` over the 30 records no choice was made on, the baselines of the
  same run ``ece_uncalibrated=`` (temperature 1) and ``ece_temperature_2=`` (the earlier default), and
  ``ece_if_calibrated_mean=``: the
  ECE a perfectly calibrated model with the same probabilities would show on as many records (the
  sampling floor of the figure); the same four by Guo et al.'s 10 equal-width bins
  (``ece_equal_width_10...``).
* **Abstention**: ``record_accuracy_at_coverage_0.7=`` on the 46, records called in order of the
  default confidence (target >= 0.95), ``record_accuracy_at_coverage_0.7_1772_1750=``, and the baseline
  ``record_accuracy_at_coverage_0.7_vote_share=`` (the majority's vote share as the confidence); beside
  them, the calls that rest on a visible kinematic line (``faultgen evaluate --signatures``: the record's
  signature is its call): ``coverage_line_visible=`` and ``record_accuracy_line_visible=`` (not a tuned
  rule: what a user reading the signature column would see).

* **Variants** (:func:`measure_variants`), from the same window probabilities: every record-probability
  rule (mean of the window probabilities at T = 1, at T = 2, at a fitted T; the tempered product; the
  smoothed vote share; one-, two- and three-parameter Platt and Beta maps; maps adding the call's
  kinematic-line evidence ``z``; fitted parameters ``..._theta=``, ln T for the fitted temperatures) with
  ``probability_KEY_loo_log_loss_1797=`` (the choosing figure), ``..._ece_{1797,1772_1750,all}=``, the
  same by 10 equal-width bins, the log loss, ``..._ece_if_calibrated_mean_all=`` and
  ``..._ece_if_calibrated_share_at_most_0p05_all=`` (the share of the 2000 draws of a perfectly calibrated
  model with these probabilities whose ECE over the 46 meets the target of 0.05); every confidence
  signal (``faultgen evaluate``'s, the ensemble members' agreement and mutual information, the entropy
  plus a weighted line evidence, each rule's probability) with ``confidence_KEY_acc70_{1797,1772_1750,all}=``
  and ``..._auc_...=``; then ``chosen_probability=``, ``chosen_confidence=`` (made on the 1797 rpm records
  only, by the criteria of :func:`measure_variants`) and ``default_is_chosen=`` (1: ``faultgen evaluate``'s
  defaults are the choice).  ``--json FILE`` writes the table.

Tuning: the temperature, the confidence signal, the record-probability rule and the guard's thresholds
are chosen on the 16 records at 1797 rpm only (docs/predictions.md, "What was tuned on what"); everything
at 1772 and 1750 rpm is reported, never chosen on.  The figures need the model file; ``--quick`` (the test's) takes any small model and four
records per speed, for the plumbing, not the figures.

    .venv/bin/python benchmarks/predictions_cwru.py --model M.pt [--cwru DIR] [--method cbst] [--work DIR]
        [--threads N] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from adapt_cwru import SPEEDS, default_cwru, drive_end_rows, write  # noqa: E402

CLASS_NAMES = ("normal", "outer_race", "inner_race", "ball")
QUICK = tuple(f"{s}_{c}_DE12" for s in (1797, 1772, 1750) for c in ("IR_7", "B_7", "OR@6_7")) + ("1797_Normal",)


def vote_share_curve(result: dict) -> float | None:
    from generator.ml.calibration import accuracy_at_coverage, risk_coverage

    share = [r["votes"][r["predicted"]] / r["windows"] for r in result["per_record"]]
    return accuracy_at_coverage(risk_coverage(share, [r["correct"] for r in result["per_record"]]), 0.7)


def subset(result: dict, speeds) -> tuple[float | None, float | None, float | None]:
    """(ECE over records by the reported estimator, by 10 equal-width bins, record accuracy at 70 % coverage) of
    the records of ``speeds`` in ``result``."""
    from generator.ml.calibration import accuracy_at_coverage, ece_sweep, expected_calibration_error, risk_coverage
    from generator.ml.evaluate import record_speed

    recs = [r for r in result["per_record"] if record_speed(r) in speeds]
    ok = [r["correct"] for r in recs]
    p = [r["probability"] for r in recs]
    return (ece_sweep(p, ok)[0], expected_calibration_error(p, ok),
            accuracy_at_coverage(risk_coverage([r["confidence"] for r in recs], ok), 0.7))


def ece_floor(result: dict, estimator, draws: int = 2000) -> float:
    """The mean ECE (by ``estimator(p, correct)``) over records that a perfectly calibrated model giving the same
    probabilities would show on this many records: each record right with the probability of its call
    (``draws`` draws, seed 0)."""
    p = np.array([r["probability"] for r in result["per_record"]])
    rng = np.random.default_rng(0)
    return float(np.mean([estimator(p, rng.random(len(p)) < p) for _ in range(draws)]))


CHOOSE_SPEED = 1797
"""The speed whose 16 records every choice below is made on; 1772 and 1750 rpm are only reported."""
ECE_SPEEDS = {"1797": (1797,), "1772_1750": (1772, 1750), "all": (1797, 1772, 1750)}


def probability_variants(w: dict, res: dict) -> list[tuple[str, int, object, object]]:
    """The record-probability rules measured: ``(key, fitted parameters, x0 for
    :func:`generator.ml.calibration.fit_log_loss` or None, predict(theta) -> probability of each record's
    call)``, from the window probabilities ``w`` (:func:`generator.ml.evaluate.window_probabilities`) and the
    default evaluation ``res`` (its calls, and its records' kinematic-line evidence)."""
    from generator.ml import calibration as cal

    call = np.array([res["classes"].index(r["predicted"]) for r in res["per_record"]])
    rows = np.arange(len(call))
    prob, recs = w["prob"], w["records"]

    def at_call(rule, t=1.0):
        return np.clip(cal.record_probability_rule(prob, recs, rule, t)[1][rows, call], 1e-6, 1 - 1e-6)

    p1, p2, vs = at_call("mean", 1.0), at_call("mean", 2.0), at_call("vote-share")
    z = np.array([r["line_evidence"] for r in res["per_record"]])
    logit = lambda p: np.log(p) - np.log1p(-p)  # noqa: E731
    sig = lambda x: 1.0 / (1.0 + np.exp(-x))  # noqa: E731
    return [
        ("mean_t1", 0, None, lambda th: p1),
        ("mean_t2", 0, None, lambda th: p2),
        ("mean_t_fitted", 1, ("bounded", np.log(0.25), np.log(16.0)), lambda th: at_call("mean", np.exp(th[0]))),
        ("product_t_fitted", 1, ("bounded", np.log(0.05), np.log(50.0)), lambda th: at_call("product", np.exp(th[0]))),
        ("vote_share_platt_scale", 1, ("bounded", 0.01, 20.0), lambda th: cal.platt(vs, 0.0, th[0])),
        ("mean_t1_platt_scale", 1, ("bounded", 0.01, 20.0), lambda th: cal.platt(p1, 0.0, th[0])),
        ("mean_t1_platt", 2, (0.0, 1.0), lambda th: cal.platt(p1, th[0], th[1])),
        ("mean_t1_beta", 3, (1.0, 1.0, 0.0), lambda th: cal.beta_map(p1, *th)),
        ("mean_t2_plus_line", 1, ("bounded", -5.0, 5.0), lambda th: sig(logit(p2) + th[0] * z)),
        ("mean_t1_platt_scale_plus_line", 2, (1.0, 0.0), lambda th: sig(th[0] * logit(p1) + th[1] * z)),
        ("vote_share_platt_scale_plus_line", 2, (1.0, 0.0), lambda th: sig(th[0] * logit(vs) + th[1] * z)),
    ]


def majority_calls(prob: np.ndarray, records: np.ndarray) -> np.ndarray:
    """Each record's majority vote over its windows (ties to the larger summed probability, as ``evaluate``)."""
    out = []
    for r in np.unique(records):
        p = prob[records == r]
        votes = np.bincount(p.argmax(1), minlength=p.shape[1])
        tied = np.flatnonzero(votes == votes.max())
        out.append(int(tied[np.argmax(p[:, tied].sum(0))]))
    return np.array(out)


def confidence_variants(w: dict, res: dict, probabilities: dict[str, tuple[int, np.ndarray]]
                        ) -> list[tuple[str, int, np.ndarray]]:
    """The abstention orders measured: ``(key, fitted parameters, score of each record)``: ``faultgen evaluate``'s
    signals, the ensemble members' record-call agreement (ties by entropy) and mutual information, the
    entropy plus a weighted line evidence (a fixed grid), and each probability rule's probability of the call."""
    from generator.ml import calibration as cal

    per = res["per_record"]
    call = np.array([res["classes"].index(r["predicted"]) for r in per])
    ent = np.array([r["signals"]["entropy"] for r in per])
    names = {"entropy": "entropy", "vote-share": "vote_share", "margin": "margin",
             "window-agreement": "window_agreement", "mean-probability": "mean_probability",
             "line-first": "line_first", "line-prominence": "line_prominence"}
    out = [(names[c], 0, np.array([r["signals"][c] for r in per]) + (0 if c == "entropy" else 1e-9 * ent))
           for c in cal.CONFIDENCES]
    member_calls = np.stack([majority_calls(m, w["records"]) for m in w["member_prob"]])
    out.append(("member_agreement", 0, cal.member_agreement(member_calls, call) + 1e-3 * ent))
    out.append(("member_mutual_information", 0, -cal.mutual_information(w["member_prob"], w["records"])[1]))
    z = np.clip(np.array([r["line_evidence"] for r in per]), -2.0, 2.0) / 2.0
    for weight in (0.05, 0.1, 0.2, 0.3, 0.5, 1.0):
        out.append((f"entropy_plus_line_{weight:g}".replace(".", "p"), 1, ent + weight * z))
    out += [(f"probability_{k}", n_par, p + 1e-9 * ent) for k, (n_par, p) in probabilities.items()]
    return out


def fit_on(predict, x0, rows: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """The parameters of a probability rule fitted by log loss on the records ``rows``."""
    from generator.ml.calibration import fit_log_loss

    return fit_log_loss(lambda th: predict(th)[rows], x0, ok[rows])


def measure_variants(w: dict, res: dict) -> dict:
    """Every variant on the records at :data:`CHOOSE_SPEED` (where the choice is made: the probability rule by
    the leave-one-record-out log loss of the call's probability against its correctness, ties (1e-4) by the
    Brier score, then fewer parameters; the confidence by record accuracy at 70 % coverage, then the area
    under the accuracy-coverage curve, then fewer parameters, then the earlier listed), then on the others
    and on all, with the choices."""
    from generator.ml import calibration as cal
    from generator.ml.evaluate import record_speed

    per = res["per_record"]
    ok = np.array([bool(r["correct"]) for r in per])
    speed = np.array([record_speed(r) for r in per])
    masks = {k: np.isin(speed, v) for k, v in ECE_SPEEDS.items()}
    tune = np.flatnonzero(masks["1797"])
    probs, table = {}, {"probability": {}, "confidence": {}}
    for key, n_par, x0, predict in probability_variants(w, res):
        if x0 is None:
            loo = predict(None)[tune]
            theta = None
        else:
            loo = np.empty(len(tune))
            for j, i in enumerate(tune):  # leave record i out, fit on the others, predict it
                loo[j] = predict(fit_on(predict, x0, tune[tune != i], ok))[i]
            theta = fit_on(predict, x0, tune, ok)
        p = predict(theta)
        probs[key] = (n_par, p)
        row = {"params": n_par, "theta": None if theta is None else [float(t) for t in theta],
               "loo_log_loss_1797": cal.log_loss(loo, ok[tune]), "loo_brier_1797": cal.brier(loo, ok[tune])}
        for k, m in masks.items():
            row[f"ece_{k}"] = cal.ece_sweep(p[m], ok[m])[0]
            row[f"ece_equal_width_10_{k}"] = cal.expected_calibration_error(p[m], ok[m])
            row[f"log_loss_{k}"] = cal.log_loss(p[m], ok[m])
        rng = np.random.default_rng(0)
        floor = np.array([cal.ece_sweep(p, rng.random(len(p)) < p)[0] for _ in range(2000)])
        row["ece_if_calibrated_mean_all"] = float(floor.mean())
        row["ece_if_calibrated_share_at_most_0p05_all"] = float(np.mean(floor <= 0.05))
        table["probability"][key] = row
    for key, n_par, score in confidence_variants(w, res, probs):
        row = {"params": n_par}
        for k, m in masks.items():
            curve = cal.risk_coverage(score[m], ok[m])
            row[f"acc70_{k}"] = cal.accuracy_at_coverage(curve, 0.7)
            row[f"auc_{k}"] = cal.area_under_curve(curve)
        table["confidence"][key] = row
    pk = list(table["probability"])
    table["chosen_probability"] = min(pk, key=lambda k: (round(table["probability"][k]["loo_log_loss_1797"], 4),
                                                         round(table["probability"][k]["loo_brier_1797"], 4),
                                                         table["probability"][k]["params"], pk.index(k)))
    ck = list(table["confidence"])
    table["chosen_confidence"] = max(ck, key=lambda k: (round(table["confidence"][k]["acc70_1797"], 6),
                                                        round(table["confidence"][k]["auc_1797"], 6),
                                                        -table["confidence"][k]["params"], -ck.index(k)))
    return table


def commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", required=True, type=Path, metavar="M.pt", help="sim-trained model file")
    p.add_argument("--cwru", type=Path, default=None, help="CWRU folder (default $FAULTGEN_CWRU_DIR or ../shared/cwru)")
    p.add_argument("--method", default="cbst", help="faultgen adapt --method (default cbst)")
    p.add_argument("--work", type=Path, default=None, help="folder for indexes and model files (default: temporary)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    p.add_argument("--quick", action="store_true", help="ten records, one self-training round: the plumbing only")
    p.add_argument("--json", type=Path, default=None, metavar="FILE",
                   help="write the variants' table (every record-probability rule and confidence, by speed) as JSON")
    args = p.parse_args(argv)

    import torch

    from generator.ml.adapt import AdaptConfig, adapt, target_index
    from generator.ml.calibration import ece_sweep, expected_calibration_error
    from generator.ml.evaluate import record_speed
    from generator.ml.evaluate import evaluate_index, window_probabilities

    if args.threads:
        torch.set_num_threads(args.threads)
    config = AdaptConfig(method=args.method, **({"rounds": 1} if args.quick else {}))
    config.check()
    cwru = args.cwru or default_cwru()
    work = args.work or Path(tempfile.mkdtemp(prefix="predictions_cwru_"))
    work.mkdir(parents=True, exist_ok=True)
    rows = drive_end_rows(cwru, QUICK if args.quick else None)
    print(f"commit={commit()} date={time.strftime('%Y-%m-%d')} machine={platform.machine()} "
          f"model={args.model.name} records={len(rows)} method={args.method} cwru={cwru}")
    quiet = lambda m: None  # noqa: E731

    def evaluate(model, index, **kw):
        return evaluate_index(model, index, warn=quiet, **kw)

    targets = [("all", rows, rows)]
    for s in SPEEDS:
        mine = [r for r in rows if r.speed_rpm == s]
        targets.append((f"speed_{s:g}", mine, mine))
    for c in CLASS_NAMES:
        mine = [r for r in rows if r.label != c]
        targets.append((f"all_without_{c}", mine, mine))
    targets.append(("inductive_1797_to_1772_1750", [r for r in rows if r.speed_rpm == 1797.0],
                    [r for r in rows if r.speed_rpm != 1797.0]))
    gains = []
    for name, adapt_rows, eval_rows in targets:
        if not adapt_rows or not eval_rows:
            continue
        idx_a = write(adapt_rows, work / f"{name}_adapt.csv")
        idx_e = write(eval_rows, work / f"{name}_eval.csv")
        src = evaluate(args.model, idx_e)["macro_accuracy"]
        out = work / f"{name}.pt"
        lines = []
        doc = adapt(args.model, target_index(idx_a), config, out=out, log=quiet, say=lines.append)
        got = evaluate(out, idx_e)["macro_accuracy"]
        kept = (doc["adaptations"][-1].get("guard") or {}).get("kept", "adapted")
        gains.append(got - src)
        print(f"target={name} records={len(adapt_rows)}->{len(eval_rows)} source={src:.4f} adapted={got:.4f} "
              f"gain={got - src:+.4f} kept={kept}")
        print(f"  {lines[-1]}")
    print(f"adapt_gain_min={min(gains):.4f}")
    print(f"adapt_gain_mean={np.mean(gains):.4f}")

    idx_all = write(rows, work / "all.csv")
    res = evaluate(args.model, idx_all, signatures=True)
    raw = evaluate(args.model, idx_all, temperature=1.0)
    old = evaluate(args.model, idx_all, temperature=2.0)
    rest = {s for s in (1772, 1750)}
    ece_rest, ece_rest_w, cov_rest = subset(res, rest)
    cal = res["calibration"]
    print(f"temperature={cal['temperature']:g}")
    print(f"record_accuracy={res['record_accuracy']:.4f}")
    print(f"ece={cal['ece_records']:.4f}")
    print(f"ece_bins={cal['ece_records_bins']}")
    print(f"ece_1772_1750={ece_rest:.4f}" if ece_rest is not None else "ece_1772_1750=nan")
    print(f"ece_uncalibrated={raw['calibration']['ece_records']:.4f}")
    print(f"ece_temperature_2={old['calibration']['ece_records']:.4f}")
    print(f"ece_windows={cal['ece_windows']:.4f}")
    print(f"ece_if_calibrated_mean={ece_floor(res, lambda p, ok: ece_sweep(p, ok)[0]):.4f}")
    print(f"ece_equal_width_10={cal['ece_records_equal_width']:.4f}")
    print(f"ece_equal_width_10_1772_1750={ece_rest_w:.4f}" if ece_rest_w is not None else
          "ece_equal_width_10_1772_1750=nan")
    print(f"ece_equal_width_10_uncalibrated={raw['calibration']['ece_records_equal_width']:.4f}")
    print(f"ece_equal_width_10_temperature_2={old['calibration']['ece_records_equal_width']:.4f}")
    print(f"ece_equal_width_10_if_calibrated_mean={ece_floor(res, expected_calibration_error):.4f}")
    at = res["risk_coverage"]["record_accuracy_at_coverage"]
    for c, v in at.items():
        print(f"record_accuracy_at_coverage_{c}={v:.4f}")
    print(f"record_accuracy_at_coverage_0.7_1772_1750={cov_rest:.4f}" if cov_rest is not None else
          "record_accuracy_at_coverage_0.7_1772_1750=nan")
    print(f"record_accuracy_at_coverage_0.7_vote_share={vote_share_curve(res):.4f}")
    seen = [r for r in res["per_record"] if r["line_visible"]]
    print(f"coverage_line_visible={len(seen) / len(res['per_record']):.4f}")
    print(f"record_accuracy_line_visible={np.mean([r['correct'] for r in seen]):.4f}" if seen else
          "record_accuracy_line_visible=nan")

    if any(record_speed(r) == CHOOSE_SPEED for r in res["per_record"]):
        table = measure_variants(window_probabilities(args.model, idx_all), res)
        for key, row in table["probability"].items():
            for name, v in row.items():
                if name not in ("theta",):
                    print(f"probability_{key}_{name}={num(v)}")
            if row["theta"] is not None:
                print(f"probability_{key}_theta={','.join(f'{t:.4g}' for t in row['theta'])}")
        for key, row in table["confidence"].items():
            for name, v in row.items():
                print(f"confidence_{key}_{name}={num(v)}")
        print(f"chosen_probability={table['chosen_probability']}")
        print(f"chosen_confidence={table['chosen_confidence']}")
        default = ("mean_t1" if cal["record_probability"] == "mean" and cal["temperature"] == 1 else "other",
                   res["risk_coverage"]["confidence"].replace("-", "_"))
        print(f"default_is_chosen={int(default == (table['chosen_probability'], table['chosen_confidence']))}")
        if args.json:
            from generator.io.atomic import write_json

            write_json(table, args.json)
    return 0


def num(v) -> str:
    return "nan" if v is None else (str(v) if isinstance(v, (int, np.integer)) else f"{v:.4f}")


if __name__ == "__main__":
    from generator.errors import ConfigError, one_line

    try:
        sys.exit(main())
    except ConfigError as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        sys.exit(2)
