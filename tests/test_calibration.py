"""Calibrated probabilities, ECE, reliability bins, risk-coverage and abstention (generator.ml.calibration and
what faultgen evaluate reports of them), on hand-made numbers and a toy model."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

import fixtures as toy
from generator.cli import main
from generator.ml import calibration as cal
from generator.ml.evaluate import metrics

ROOT = Path(__file__).resolve().parents[1]
CLASSES = ("normal", "outer_race", "inner_race", "ball")


def test_ece_is_the_bin_weighted_gap_between_confidence_and_accuracy():
    # bin [0.9, 1): 0.95, 0.95 both right -> gap 0.05; bin [0.6, 0.7): 0.6, 0.6, 0.6 with 1 of 3 right -> 0.2667
    conf = [0.95, 0.95, 0.6, 0.6, 0.6]
    ok = [True, True, True, False, False]
    assert cal.expected_calibration_error(conf, ok) == pytest.approx((2 * 0.05 + 3 * (0.6 - 1 / 3)) / 5)
    bins = cal.reliability(conf, ok)
    assert [b["n"] for b in bins] == [0, 0, 0, 0, 0, 0, 3, 0, 0, 2]
    assert bins[6]["accuracy"] == pytest.approx(1 / 3) and bins[9]["confidence"] == pytest.approx(0.95)
    assert cal.expected_calibration_error([1.0, 0.0], [True, False]) == 0.0  # the edges fall in the end bins
    assert cal.expected_calibration_error([], []) is None


def test_risk_coverage_calls_the_most_confident_first():
    curve = cal.risk_coverage([0.9, 0.2, 0.8, 0.5], [True, False, False, True])
    assert [p["coverage"] for p in curve] == [0.25, 0.5, 0.75, 1.0]
    assert [p["accuracy"] for p in curve] == pytest.approx([1.0, 0.5, 2 / 3, 0.5])
    assert cal.accuracy_at_coverage(curve, 0.7) == pytest.approx(2 / 3)  # 3 of 4 records make 70 %
    assert cal.area_under_curve(curve) == pytest.approx(np.mean([1.0, 0.5, 2 / 3, 0.5]))


def test_temperature_and_confidence():
    p = np.array([[0.7, 0.2, 0.1, 0.0], [0.25, 0.25, 0.25, 0.25]])
    assert cal.temper(p, 1.0) is p
    hot = cal.temper(p, 1e6)
    np.testing.assert_allclose(hot[0], [1 / 3, 1 / 3, 1 / 3, 0], atol=1e-5)  # a zero stays zero
    np.testing.assert_allclose(cal.temper(p, 0.5)[0, :3], np.array([0.49, 0.04, 0.01]) / 0.54)
    np.testing.assert_allclose(cal.record_confidence(np.array([[1.0, 0, 0, 0], [0.25] * 4])), [1.0, 0.0], atol=1e-9)
    ids, mean = cal.record_probabilities(np.array([[1.0, 0], [0.0, 1.0], [0.5, 0.5]]), np.array([3, 3, 7]))
    assert ids.tolist() == [3, 7] and mean.tolist() == [[0.5, 0.5], [0.5, 0.5]]


def test_metrics_report_probabilities_confidence_and_abstention():
    prob = np.array([[0.9, 0.05, 0.03, 0.02]] * 3 + [[0.3, 0.3, 0.2, 0.2]] * 2)
    y = np.array([0, 0, 0, 1, 1])
    rec = np.array([0, 0, 0, 1, 1])
    plain = metrics(y, prob, rec, CLASSES, temperature=1.0)
    m = metrics(y, prob, rec, CLASSES, temperature=2.0, abstain_below=0.5)
    assert {k: plain[k] for k in ("accuracy", "macro_accuracy", "record_accuracy", "confusion")} == {
        k: m[k] for k in ("accuracy", "macro_accuracy", "record_accuracy", "confusion")}  # the calls do not move
    first, second = m["per_record"]
    assert first["probability"] == pytest.approx(cal.temper(prob[:1], 2.0)[0, 0])
    assert plain["per_record"][0]["probability"] == pytest.approx(0.9)
    assert sum(first["probabilities"].values()) == pytest.approx(1.0)
    assert len(first["window_probabilities"]) == 3
    assert first["called"] and not second["called"] and second["confidence"] < 0.5
    assert m["risk_coverage"]["coverage"] == 0.5 and m["risk_coverage"]["record_accuracy_called"] == 1.0
    p_call, ok = [first["probability"], second["probability"]], [True, False]
    assert m["calibration"]["ece_records"] == pytest.approx(cal.ece_sweep(p_call, ok)[0])
    assert m["calibration"]["ece_records_equal_width"] == pytest.approx(cal.expected_calibration_error(p_call, ok))


def test_equal_mass_bins_split_by_confidence_as_evenly_as_can_be():
    conf = [0.9, 0.1, 0.5, 0.7, 0.3]
    ok = [True, False, True, True, False]
    bins = cal.equal_mass_bins(conf, ok, 2)  # sorted 0.1 0.3 0.5 | 0.7 0.9, the first bin one larger
    assert [b["n"] for b in bins] == [3, 2]
    assert bins[0]["confidence"] == pytest.approx(0.3) and bins[0]["accuracy"] == pytest.approx(1 / 3)
    assert bins[1]["confidence"] == pytest.approx(0.8) and bins[1]["accuracy"] == 1.0
    assert [b["n"] for b in cal.equal_mass_bins(conf, ok, 9)] == [1] * 5


def test_ece_sweep_takes_the_most_bins_with_monotone_accuracy():
    # sorted: 0.2 F, 0.4 T, 0.6 F, 0.8 T. 2 bins: acc 0.5, 0.5 (monotone); 3 bins (2,1,1): 0.5, 0, 1 (not)
    conf, ok = [0.8, 0.2, 0.6, 0.4], [True, False, False, True]
    ece, bins = cal.ece_sweep(conf, ok)
    assert bins == 2 and ece == pytest.approx((2 * abs(0.5 - 0.3) + 2 * abs(0.5 - 0.7)) / 4)
    # every call right: any binning is monotone, one item per bin
    ece, bins = cal.ece_sweep([0.9, 0.6, 0.8], [True] * 3)
    assert bins == 3 and ece == pytest.approx(np.mean([0.1, 0.4, 0.2]))
    assert cal.ece_sweep([], []) == (None, 0)
    # perfectly calibrated probabilities on 46 items: the sweep's figure is nearer 0 than 10 equal-width bins'
    rng = np.random.default_rng(0)
    p = rng.uniform(0.3, 1.0, (200, 46))
    hits = rng.random((200, 46)) < p
    sweep = np.mean([cal.ece_sweep(a, b)[0] for a, b in zip(p, hits)])
    width = np.mean([cal.expected_calibration_error(a, b) for a, b in zip(p, hits)])
    assert sweep < width


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> Path:
    corpus = toy.write_toy_corpus(tmp_path_factory.mktemp("corpus"), n_per_class=2, length=12000)
    out = tmp_path_factory.mktemp("model") / "model.pt"
    torch.set_num_threads(1)
    assert main(["train", "--recipe", "plain", "--data", str(corpus), "--out", str(out), "--epochs", "1", "--quiet",
                 "--val-fraction", "0", "--batch-size", "16", "--transform", "envorder"]) == 0
    return out


def _rig(d: Path, rpm: float = 1750.0) -> Path:
    rng = np.random.default_rng(5)
    d.mkdir(parents=True, exist_ok=True)
    lines = ["path,label,fs_hz,speed_rpm,bearing"]
    for i, c in enumerate(CLASSES):
        np.save(d / f"r{i}.npy", toy.toy_signal(c, rpm, 12000, 12000.0, rng))
        lines.append(f"r{i}.npy,{c},12000,{rpm:g},cwru-6205-2rs")
    (d / "index.csv").write_text("\n".join(lines) + "\n")
    return d


def test_evaluate_prints_and_writes_calibration_abstention_and_signatures(model, tmp_path, capsys):
    rig = _rig(tmp_path / "rig")
    js, png = tmp_path / "e.json", tmp_path / "e.png"
    assert main(["evaluate", "--model", str(model), "--index", str(rig / "index.csv"), "--json", str(js), "--plot",
                 str(png), "--abstain-below", "0.3", "--signatures"]) == 0
    out = capsys.readouterr().out
    res = json.loads(js.read_text())
    assert "ECE over records" in out and "risk-coverage" in out and "abstaining below confidence 0.3" in out
    assert res["calibration"]["temperature"] == cal.DEFAULT_TEMPERATURE and png.stat().st_size > 0
    for r in res["per_record"]:
        assert r["called"] == (r["confidence"] >= 0.3) and r["signature"] in CLASSES
        assert r["line_visible"] == (r["signature"] == r["predicted"])
        assert f"r{CLASSES.index(r['class'])}.npy" in out
    assert main(["evaluate", "--model", str(model), "--index", str(rig / "index.csv"), "--temperature", "1",
                 "--json", str(js)]) == 0
    assert json.loads(js.read_text())["calibration"]["temperature_from"] == "--temperature"
    assert main(["evaluate", "--model", str(model), "--index", str(rig / "index.csv"), "--confidence", "line-first",
                 "--record-probability", "product", "--abstain-below", "0.5", "--json", str(js)]) == 0
    res = json.loads(js.read_text())
    assert res["risk_coverage"]["confidence"] == "line-first" and res["calibration"]["record_probability"] == "product"
    for r in res["per_record"]:  # the line signal read the records' lines (as --signatures)
        assert r["confidence"] == r["signals"]["line-first"] == (r["line_visible"] + r["signals"]["entropy"]) / 2
        assert r["called"] == (r["confidence"] >= 0.5) and set(r["signals"]) == set(cal.CONFIDENCES)
    for flag, value, text in [("--abstain-below", "1.5", "--abstain-below 1.5: a confidence between 0 and 1"),
                              ("--temperature", "0", "--temperature 0: must be positive"),
                              ("--confidence", "loud", "--confidence loud: one of entropy, vote-share, margin"),
                              ("--record-probability", "median", "--record-probability median: one of mean, product")]:
        capsys.readouterr()
        assert main(["evaluate", "--model", str(model), "--index", str(rig / "index.csv"), flag, value]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and text in err, err


def test_a_domain_warning_shared_by_many_records_is_one_line_with_a_count(model, tmp_path, capsys):
    rig = _rig(tmp_path / "far", rpm=3600.0)
    capsys.readouterr()
    assert main(["evaluate", "--model", str(model), "--index", str(rig / "index.csv")]) == 0
    err = [ln for ln in capsys.readouterr().err.splitlines() if "outside the training range" in ln]
    assert len(err) == 1 and err[0].startswith("faultgen: warning: 4 records (") and "and 2 more" in err[0], err
    # records at several speeds outside the range: still one line, the speeds as a range
    text = (rig / "index.csv").read_text().splitlines()
    (rig / "mixed.csv").write_text("\n".join([text[0]] + [ln.replace("3600", str(3000 + 300 * i))
                                                          for i, ln in enumerate(text[1:])]) + "\n")
    assert main(["evaluate", "--model", str(model), "--index", str(rig / "mixed.csv")]) == 0
    err = [ln for ln in capsys.readouterr().err.splitlines() if "outside the training range" in ln]
    assert len(err) == 1 and "4 records (" in err[0] and ": speeds 3000-3900 rpm are outside the training range" \
        in err[0], err


@pytest.mark.slow
def test_benchmark_quick_prints_its_figures(model, cwru_dir, tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "predictions_cwru.py"), "--quick", "--model",
                          str(model), "--cwru", str(cwru_dir), "--work", str(tmp_path), "--threads", "1"],
                         capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-3000:]
    values = dict(line.split("=", 1) for line in res.stdout.splitlines() if "=" in line and " " not in line)
    gains = [float(v) for v in __import__("re").findall(r" gain=([-+]\d\.\d{4})", res.stdout)]
    assert len(gains) == 9 and float(values["adapt_gain_min"]) == pytest.approx(min(gains), abs=1e-4)
    assert res.stdout.count("  guard: ") == 9
    assert values["chosen_confidence"] in {k.split("confidence_")[1].rsplit("_acc70_1797", 1)[0]
                                           for k in values if k.endswith("_acc70_1797")}
    assert f"probability_{values['chosen_probability']}_loo_log_loss_1797" in values
    for key in ("ece", "ece_uncalibrated", "ece_temperature_2", "ece_if_calibrated_mean", "ece_equal_width_10",
                "ece_equal_width_10_if_calibrated_mean", "record_accuracy_at_coverage_0.7",
                "record_accuracy_at_coverage_0.7_vote_share", "coverage_line_visible"):
        assert 0.0 <= float(values[key]) <= 1.0, key
