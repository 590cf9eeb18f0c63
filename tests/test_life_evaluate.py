"""Scoring a RUL predictor on truncated runs (the oracle scores 1, a constant scores what the baselines
say), the truth file's refusals, and ``faultgen evaluate`` on a RUL model: a tiny model trained here on a
few short synthetic lives, scored on synthetic runs with and without a truth file, its JSON, its
figures, and the dispatch between a RUL model and a fault classifier."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from generator.cli import main
from generator.errors import ConfigError
from generator.life import baselines, evaluate, metrics, model
from generator.life import trajectory as tj
from generator.life.runs import ENV_DIR, Run, read_runs

ROOT = Path(__file__).resolve().parent.parent
PNG = b"\x89PNG\r\n\x1a\n"


def _runs():
    rng = np.random.default_rng(0)
    out = []
    for name, n in (("a", 50), ("b", 80), ("c", 120)):
        growth = 1 + np.linspace(0, 1, n) ** 4
        acc = (rng.standard_normal((n, 2, 64)) * growth[:, None, None]).astype(np.float32)
        out.append(Run(name, np.arange(n) * 10.0, acc, 25600.0, ("horizontal", "vertical")))
    return out


def test_oracle_and_constant():
    runs = _runs()
    runs_by_id = {r.run_id: r for r in runs}
    oracle = evaluate.evaluate(runs, lambda r: (runs_by_id[r.run_id].life_s - r.t_s))
    assert oracle["phm2012_score"] == pytest.approx(1.0) and oracle["mape"] == pytest.approx(0.0)
    assert oracle["alpha_lambda_accuracy"] == 1.0 and oracle["alpha_accuracy"] == 1.0
    assert len(oracle["runs"]) == 3 * len(baselines.CUT_FRACTIONS)
    assert all(row["percent_error"] == pytest.approx(0.0, abs=1e-9) for row in oracle["runs"])
    const = evaluate.evaluate(runs, lambda r: np.full(r.n_snapshots, 400.0))
    assert const["phm2012_score"] == pytest.approx(baselines.score_cuts(baselines.all_cuts(runs), [400.0] * 27))
    # a constant 400 s is inside the 20 % cone of the true RUL only where 333 <= RUL <= 500
    assert 0 < const["alpha_lambda_accuracy"] < 1
    assert 0 <= const["hi_monotonicity"] <= 1


def test_per_run_rows_and_series_are_the_run_s_own():
    runs = _runs()
    res = evaluate.evaluate(runs, lambda r: np.full(r.n_snapshots, 400.0))
    c = runs[2]  # life 1200 s: true RUL 1200 - t; 333 <= RUL <= 500 at t in [700, 860]: 17 of 120 snapshots
    pr = res["per_run"][2]
    assert pr["run"] == "c" and pr["snapshots"] == 120 and pr["cuts"] == 9 and pr["t_eol_s"] == 1200.0
    assert pr["alpha_accuracy"] == pytest.approx(17 / 120)
    # lambda 0.25, 0.5, 0.75 of [0, 1200]: t 300, 600, 900, true RUL 900, 600, 300: none within 20 % of 400
    assert pr["alpha_lambda_passed"] == [False, False, False] and pr["t_lambda_s"] == [300.0, 600.0, 900.0]
    act = np.array([row["actual_rul_s"] for row in res["runs"] if row["run"] == "c"])
    assert pr["phm2012_score"] == pytest.approx(metrics.phm2012_score(act, np.full(9, 400.0)))
    assert pr["mape"] == pytest.approx(metrics.mape(act, np.full(9, 400.0)))
    s = res["series"]["c"]
    assert s["t_s"] == c.t_s.tolist() and s["true_rul_s"] == c.rul_s().tolist()
    assert s["predicted_rul_s"] == [400.0] * 120
    assert s["health_indicator"] == pytest.approx(evaluate.rms_indicator(c).tolist())
    assert pr["hi_monotonicity"] == pytest.approx(metrics.monotonicity(evaluate.rms_indicator(c)))
    assert res["hi_trendability"] == pytest.approx(metrics.trendability([evaluate.rms_indicator(r) for r in runs]))
    none = evaluate.evaluate(runs, lambda r: np.full(r.n_snapshots, 400.0), health_indicator=None)
    assert none["hi_monotonicity"] is None and none["hi_trendability"] is None
    assert none["series"]["a"]["health_indicator"] is None


def test_truth_file(tmp_path):
    runs = _runs()
    f = tmp_path / "truth.csv"
    f.write_text("run,actual_rul_s\na,100\nb,200\nc,50\n")
    truth = evaluate.read_truth(f)
    assert truth == {"a": 100.0, "b": 200.0, "c": 50.0}
    # predicting exactly the truth at the last snapshot, and truth + elapsed before it
    res = evaluate.evaluate(runs, lambda r: truth[r.run_id] + r.t_s[-1] - r.t_s, truth=truth)
    assert res["phm2012_score"] == pytest.approx(1.0) and res["alpha_lambda_accuracy"] == 1.0
    assert res["hi_trendability"] is None and res["cut_fractions"] is None  # the runs end at different fractions
    late = evaluate.evaluate(runs, lambda r: np.full(r.n_snapshots, truth[r.run_id] * 1.05), truth=truth)
    assert late["phm2012_score"] == pytest.approx(0.5)
    assert [row["percent_error"] for row in late["runs"]] == pytest.approx([-5.0] * 3)
    # cut at a third of its life: the lambdas 0.5 and 0.75 come after its last snapshot and are not scored
    far = evaluate.evaluate(runs[:1], lambda r: 1000.0 + r.t_s[-1] - r.t_s, truth={"a": 1000.0})
    assert far["per_run"][0]["t_lambda_s"] == pytest.approx([372.5, 745.0, 1117.5])
    assert far["per_run"][0]["alpha_lambda_passed"] == [True, None, None] and far["alpha_lambda_accuracy"] == 1.0
    early = evaluate.evaluate(runs[:1], lambda r: np.full(r.n_snapshots, 10.0), truth={"a": 1000.0})
    assert early["per_run"][0]["alpha_lambda_passed"] == [False, None, None] and early["alpha_lambda_accuracy"] == 0.0
    (tmp_path / "swapped.csv").write_text("actual_rul_s,run\n100,a\n")  # columns in any order, spaces around
    assert evaluate.read_truth(tmp_path / "swapped.csv") == {"a": 100.0}


@pytest.mark.parametrize("text, message", [
    ("name,rul\na,1\n", "column 'name' is not one of run, actual_rul_s"),
    ("run\na\n", "no column 'actual_rul_s'"),
    ("run,actual_rul_s,rul\na,1,2\n", "column 'rul' is not one of run, actual_rul_s"),
    ("", "empty; expected a header 'run,actual_rul_s'"),
    ("run,actual_rul_s\n", "no row"),
    ("run,actual_rul_s\na,x\n", "line 2: actual_rul_s 'x' is not a number"),
    ("run,actual_rul_s\na,\n", "line 2: actual_rul_s '' is not a number"),
    ("run,actual_rul_s\na,1\nb,-5\n", "line 3: actual_rul_s -5 of run b must be a finite number of seconds > 0"),
    ("run,actual_rul_s\na,0\n", "line 2: actual_rul_s 0 of run a must be"),
    ("run,actual_rul_s\na,inf\n", "line 2: actual_rul_s inf of run a must be"),
    ("run,actual_rul_s\na,nan\n", "line 2: actual_rul_s nan of run a must be"),
    ("run,actual_rul_s\n,5\n", "line 2: no run name"),
    ("run,actual_rul_s\na,1,3\n", "line 2: more fields than the header's two"),
    ("run,actual_rul_s\na,1\na,2\n", "line 3: run a listed twice"),
])
def test_truth_file_refusals_name_the_file_and_line(tmp_path, text, message):
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=message) as e:
        evaluate.read_truth(bad)
    assert str(e.value).startswith(f"--truth {bad}: ") and "\n" not in str(e.value)


def test_refusals():
    runs = _runs()
    with pytest.raises(ConfigError, match="truth file has no actual_rul_s for run b"):
        evaluate.evaluate(runs, lambda r: np.ones(r.n_snapshots), truth={"a": 1.0})
    with pytest.raises(ConfigError, match="one finite RUL per snapshot"):
        evaluate.evaluate(runs, lambda r: np.ones(3))
    with pytest.raises(ConfigError, match="no run to evaluate"):
        evaluate.evaluate([], lambda r: np.ones(r.n_snapshots))
    one = Run("z", np.array([0.0]), np.zeros((1, 2, 64), np.float32), 25600.0, ("horizontal", "vertical"))
    with pytest.raises(ConfigError, match="run z: one snapshot; a complete run needs two or more"):
        evaluate.evaluate([one], lambda r: np.ones(r.n_snapshots))
    # cut at its first snapshot, with a truth file: scored, its health indicator left out of the means
    res = evaluate.evaluate([one, runs[0]], lambda r: np.full(r.n_snapshots, 5.0), truth={"z": 5.0, "a": 5.0})
    assert res["phm2012_score"] == pytest.approx(1.0) and res["per_run"][0]["hi_monotonicity"] is None
    assert res["hi_monotonicity"] == pytest.approx(res["per_run"][1]["hi_monotonicity"])


# ---------------------------------------------------------------------------------------------------------
# faultgen evaluate on a RUL model

N_SAMPLES = 1024  # per snapshot: the model's features need only the rate, not PRONOSTIA's 2560 samples


def _acc(rng, n: int, rise: float) -> np.ndarray:
    g = 1 + rise * (np.arange(n) / n) ** 3
    return (0.3 * rng.standard_normal((n, 2, N_SAMPLES)) * g[:, None, None]).astype(np.float32)


@pytest.fixture(scope="module")
def rul_model(tmp_path_factory) -> Path:
    """A RUL model file of a few short synthetic lives (RMS rising toward the end), 40 training steps."""
    rng = np.random.default_rng(5)
    lives = []
    for i in range(4):
        n = int(rng.integers(40, 90))
        z = np.zeros(n)
        lives.append(tj.Life(index=i, t_s=np.arange(n) * 10.0, acc=_acc(rng, n, 3.0), fs_hz=25600.0,
                             speed_rpm=1650.0, load_n=4200.0, spall_mm=z, depth_mm=z, floor_rms_g=z,
                             debris_rate_hz=z, clearance_um=z, stage=np.zeros(n, np.int8),
                             seeds=np.arange(n, dtype=np.uint64), initiation_s=0.0, failed_by="peak",
                             interval_s=10.0))
    d = tmp_path_factory.mktemp("rul_model")
    tj.write_lives(d / "lives.h5", tj.load_spec(ROOT / "configs" / "pronostia.toml"), lives=lives)
    torch.set_num_threads(1)
    model.train([d / "lives.h5"], d / "rul.pt", model.RulOptions(steps=40, vibration=True, window=5,
                                                                baseline_snapshots=5))
    return d / "rul.pt"


@pytest.fixture(scope="module")
def runs_dir(tmp_path_factory) -> Path:
    """Three complete runs named as PRONOSTIA's (their names give the condition): two .npz files and one
    folder of acc_NNNNN.csv files."""
    rng = np.random.default_rng(11)
    d = tmp_path_factory.mktemp("runs")
    for name, n in (("Bearing1_1", 70), ("Bearing2_1", 55)):
        np.savez(d / f"{name}.npz", acc=_acc(rng, n, 4.0), t_s=np.arange(n) * 10.0, fs_hz=25600.0)
    folder = d / "Bearing3_1"
    folder.mkdir()
    acc = _acc(rng, 30, 4.0)
    for k in range(30):
        rows = np.column_stack([np.full((N_SAMPLES, 4), [9, 0, k * 10 % 60, 0]), acc[k].T])
        np.savetxt(folder / f"acc_{k + 1:05d}.csv", rows, delimiter=",", fmt="%.6g")
    return d


def _one_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("faultgen: error: "), err
    return err


def test_evaluate_a_rul_model_on_complete_runs(rul_model, runs_dir, tmp_path, capsys):
    out_json, out_png = tmp_path / "res.json", tmp_path / "rul.png"
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(runs_dir), "--json", str(out_json),
                 "--plot", str(out_png)]) == 0
    text = capsys.readouterr().out
    res = json.loads(out_json.read_text())
    for key in ("model", "model_sha256", "model_lives", "runs_dir", "truth", "runs", "cuts", "cut_fractions",
                "alpha", "lambdas", "phm2012_score", "mape", "alpha_lambda_accuracy", "alpha_accuracy",
                "hi_monotonicity", "hi_trendability", "best_constant_rul_s", "best_constant_phm2012_score",
                "best_constant_mape", "best_constant_alpha_lambda_accuracy", "best_proportional_k",
                "best_proportional_phm2012_score", "best_proportional_mape",
                "best_proportional_alpha_lambda_accuracy", "beats_best_constant", "beats_best_proportional",
                "rows", "per_run", "series"):
        assert key in res, key
    assert res["runs"] == 3 and res["cuts"] == 27 and res["model_lives"] == 4 and res["truth"] is None
    assert [p["run"] for p in res["per_run"]] == ["Bearing1_1", "Bearing2_1", "Bearing3_1"]
    # recomputed here: the model is causal, so its prediction at a cut is that of the complete run there
    m = model.RulModel.load(rul_model)
    runs = read_runs(runs_dir)
    cut_list = baselines.all_cuts(runs)
    full = {r.run_id: m.predict(r) for r in runs}
    pred = np.array([full[c.run_id][c.index] for c in cut_list])
    act = np.array([c.actual_rul_s for c in cut_list])
    assert [row["predicted_rul_s"] for row in res["rows"]] == pytest.approx(pred.tolist(), rel=1e-5)
    assert res["phm2012_score"] == pytest.approx(metrics.phm2012_score(act, pred), rel=1e-5)
    assert res["mape"] == pytest.approx(metrics.mape(act, pred), rel=1e-5)
    for r in runs:
        s = res["series"][r.run_id]
        assert s["predicted_rul_s"] == pytest.approx(full[r.run_id].tolist(), rel=1e-6)
        assert s["true_rul_s"] == pytest.approx(r.rul_s().tolist())
        assert s["health_indicator"] == pytest.approx(m.health_indicator(r).tolist())
    hi = [m.health_indicator(r) for r in runs]
    assert res["hi_monotonicity"] == pytest.approx(metrics.monotonicity(hi))
    assert res["hi_trendability"] == pytest.approx(metrics.trendability(hi))
    # the bars of the same cuts
    c, c_score = baselines.best_constant(cut_list)
    k, k_score = baselines.best_proportional(cut_list)
    assert (res["best_constant_rul_s"], res["best_constant_phm2012_score"]) == pytest.approx((c, c_score))
    assert (res["best_proportional_k"], res["best_proportional_phm2012_score"]) == pytest.approx((k, k_score))
    assert res["best_constant_mape"] == pytest.approx(metrics.mape(act, np.full_like(act, c)))
    assert res["best_proportional_mape"] == pytest.approx(metrics.mape(act, k * np.array([x.t_cut_s for x in cut_list])))
    assert res["beats_best_constant"] == (res["phm2012_score"] > c_score)
    # printed: the three rows of scores and one line per run; the cuts only with --per-run
    lines = text.splitlines()
    assert next(ln for ln in lines if ln.startswith("model ")).split()[1:3] == [f"{res['phm2012_score']:.4f}",
                                                                               f"{res['mape']:.2f}"]
    assert next(ln for ln in lines if ln.startswith(f"best constant {c:.0f} s ")).split()[4] == f"{c_score:.4f}"
    assert "health indicator: monotonicity" in text and "Bearing3_1" in text and "Er (%)" not in text
    assert out_png.read_bytes()[:8] == PNG


def test_evaluate_a_rul_model_on_cut_runs_with_a_truth_file(rul_model, runs_dir, tmp_path, capsys):
    cut_dir = tmp_path / "cut"
    cut_dir.mkdir()
    lines, expected = ["run,actual_rul_s"], {}
    for run, frac in zip(read_runs(runs_dir), (0.3, 0.6, 0.8)):
        c = baselines.cuts(run, [frac])[0]
        np.savez(cut_dir / f"{run.run_id}.npz", acc=run.acc[:c.index + 1], t_s=run.t_s[:c.index + 1], fs_hz=run.fs_hz)
        lines.append(f"{run.run_id},{c.actual_rul_s:g}")
        expected[run.run_id] = c.actual_rul_s
    truth = tmp_path / "truth.csv"
    truth.write_text("\n".join(lines) + "\n")
    out_json, figs = tmp_path / "res.json", tmp_path / "figs"
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(cut_dir), "--truth", str(truth),
                 "--json", str(out_json), "--plot", str(figs), "--per-run"]) == 0
    text = capsys.readouterr().out
    res = json.loads(out_json.read_text())
    assert res["truth"] == str(truth) and res["cuts"] == 3 and res["cut_fractions"] is None
    assert res["hi_trendability"] is None
    m = model.RulModel.load(rul_model)
    for row, run in zip(res["rows"], read_runs(cut_dir)):
        assert row["run"] == run.run_id and row["cut_fraction"] is None
        assert row["actual_rul_s"] == expected[run.run_id]
        assert row["predicted_rul_s"] == pytest.approx(float(m.predict(run)[-1]), rel=1e-6)
        # the true RUL before the cut: the file's plus the time to the last snapshot
        assert res["series"][run.run_id]["true_rul_s"][0] == pytest.approx(expected[run.run_id] + run.t_s[-1])
    # the first run cut at 0.3 of its life: lambda 0.25 scored, 0.5 and 0.75 after the cut; the last at 0.8: all
    assert [x is None for x in res["per_run"][0]["alpha_lambda_passed"]] == [False, True, True]
    assert None not in res["per_run"][2]["alpha_lambda_passed"]
    assert sorted(p.name for p in figs.iterdir()) == ["Bearing1_1.png", "Bearing2_1.png", "Bearing3_1.png"]
    assert all(p.read_bytes()[:8] == PNG for p in figs.iterdir())
    assert "Er (%)" in text and "t_lambda (s)" in text and "(complete runs only)" in text
    assert sum(line.split()[:2] == [r, "-"] for r in expected for line in text.splitlines()) == 3


def test_the_benchmark_prints_the_command_s_evaluation(rul_model, runs_dir, tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("rul_pronostia", ROOT / "benchmarks" / "rul_pronostia.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    assert bench.main(["--model", str(rul_model), "--runs", str(runs_dir), "--json", str(tmp_path / "b.json")]) == 0
    text = capsys.readouterr().out
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(runs_dir), "--json", str(tmp_path / "c.json")]) == 0
    capsys.readouterr()
    b, c = (json.loads((tmp_path / f).read_text()) for f in ("b.json", "c.json"))
    assert b.pop("evaluate_wall_s") >= 0 and b == c
    for name in ("phm2012_score", "mape", "alpha_lambda_accuracy", "hi_monotonicity"):
        assert f"{name}={c[name]:.4f}" in text or f"{name}={c[name]:.2f}" in text
    assert "| run | cut | t_cut (s) | actual RUL (s) | predicted RUL (s) | A |" in text
    assert f"Bearing2_1.phm2012_score={c['per_run'][1]['phm2012_score']:.4f}" in text


def test_rul_figure_draws_the_true_rul_its_cone_and_the_predictions(rul_model, runs_dir):
    from generator.life import plots

    res = evaluate.evaluate_model(evaluate.load_inputs(rul_model, runs_dir))
    fig = plots.run_figure(res, "Bearing2_1")
    ax_hi, ax_rul = fig.axes
    lines = {ln.get_label(): ln for ln in ax_rul.get_lines()}
    s, p = res["series"]["Bearing2_1"], res["per_run"][1]
    eol_h = p["t_eol_s"] / 3600
    assert lines["true RUL"].get_xydata().ravel() == pytest.approx([0, eol_h, eol_h, 0])
    assert lines["predicted RUL"].get_ydata() == pytest.approx(np.array(s["predicted_rul_s"]) / 3600)
    assert len(lines["scored estimate"].get_xdata()) == 9
    cone = ax_rul.collections[0].get_paths()[0].vertices  # (1 - alpha) and (1 + alpha) x the true RUL at t = 0
    assert cone[:, 1].max() == pytest.approx(1.2 * p["t_eol_s"] / 3600)
    assert ax_hi.get_lines()[0].get_ydata() == pytest.approx(s["health_indicator"])
    import matplotlib.pyplot as plt

    plt.close(fig)


@pytest.fixture(scope="module")
def classifier(tmp_path_factory) -> Path:
    """A fault classifier of one epoch on a toy corpus."""
    import fixtures as toy

    d = toy.write_toy_corpus(tmp_path_factory.mktemp("toy"), n_per_class=1, length=12000)
    torch.set_num_threads(1)
    assert main(["train", "--recipe", "plain", "--data", str(d), "--out", str(d / "model.pt"), "--epochs", "1",
                 "--quiet", "--val-fraction", "0", "--batch-size", "16"]) == 0
    return d / "model.pt"


def test_dispatch_refusals_are_one_line_naming_the_option(rul_model, classifier, runs_dir, tmp_path, capsys,
                                                         monkeypatch):
    m = str(rul_model)
    for extra, flag in ((["--cwru", str(tmp_path)], "--cwru"), (["--index", str(tmp_path / "i.csv")], "--index"),
                        (["--runs", str(runs_dir), "--stride", "5"], "--stride"),
                        (["--runs", str(runs_dir), "--by-speed"], "--by-speed")):
        assert main(["evaluate", "--model", m, *extra]) == 2
        err = _one_error(capsys)
        assert f"error: {flag}: " in err and "is a RUL model" in err
    # a fault classifier given --runs, --truth or --per-run
    for extra, flag in ((["--runs", str(runs_dir)], "--runs"), (["--truth", "t.csv"], "--truth"),
                        (["--per-run"], "--per-run")):
        assert main(["evaluate", "--model", str(classifier), "--index", str(tmp_path / "i.csv"), *extra]) == 2
        assert f"error: {flag}: an option of a RUL model's evaluation" in _one_error(capsys)
    # without --runs nor the environment's folder
    monkeypatch.delenv(ENV_DIR, raising=False)
    assert main(["evaluate", "--model", m]) == 2
    assert "error: --runs DIR: " in _one_error(capsys)


def test_truth_and_output_refusals_write_nothing(rul_model, runs_dir, tmp_path, capsys):
    m, out_json = str(rul_model), tmp_path / "res.json"
    cases = [("run,actual_rul_s\nBearing1_1,100\nBearing2_1,50\n", "no actual_rul_s for run Bearing3_1"),
             ("run,rul_s\nBearing1_1,100\n", "column 'rul_s' is not one of run, actual_rul_s"),
             ("run,actual_rul_s\nBearing1_1,100\nBearing2_1,-50\nBearing3_1,10\n",
              "line 3: actual_rul_s -50 of run Bearing2_1 must be a finite number of seconds > 0")]
    for text, message in cases:
        (tmp_path / "t.csv").write_text(text)
        assert main(["evaluate", "--model", m, "--runs", str(runs_dir), "--truth", str(tmp_path / "t.csv"),
                     "--json", str(out_json)]) == 2
        assert message in _one_error(capsys)
        assert not out_json.exists()
    assert main(["evaluate", "--model", m, "--runs", str(runs_dir), "--truth", str(tmp_path / "none.csv")]) == 2
    assert "--truth" in _one_error(capsys)
    assert main(["evaluate", "--model", m, "--runs", str(runs_dir), "--json", str(runs_dir / "Bearing1_1.npz")]) == 2
    assert "which this command reads" in _one_error(capsys)
    (tmp_path / "plain").write_text("x")
    assert main(["evaluate", "--model", m, "--runs", str(runs_dir), "--plot", str(tmp_path / "plain")]) == 2
    assert "a file without a suffix" in _one_error(capsys)
    assert main(["evaluate", "--model", m, "--runs", str(tmp_path / "nowhere")]) == 2
    assert "no such file or folder" in _one_error(capsys)


def test_plot_into_an_existing_folder_writes_one_figure_per_run(rul_model, runs_dir, tmp_path, capsys):
    figs = tmp_path / "figs"
    figs.mkdir()
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(runs_dir), "--plot", str(figs)]) == 0
    capsys.readouterr()
    assert sorted(p.name for p in figs.iterdir()) == sorted(f"{r.run_id}.png" for r in read_runs(runs_dir))


def test_the_python_face_scores_a_rul_model_as_the_command(rul_model, classifier, runs_dir, tmp_path, capsys):
    import generator
    from generator.errors import ConfigError

    out_json = tmp_path / "res.json"
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(runs_dir), "--json", str(out_json)]) == 0
    capsys.readouterr()
    res = generator.evaluate(rul_model, runs=runs_dir)
    assert json.loads(json.dumps(res)) == json.loads(out_json.read_text())
    with pytest.raises(ConfigError, match="not a RUL model"):
        generator.evaluate(classifier, runs=runs_dir)
    with pytest.raises(ConfigError, match="index= and cwru="):
        generator.evaluate(rul_model, runs=runs_dir, cwru=runs_dir)


# ---------------------------------------------------------------------------------------------------------
# runs of any condition: --speed-rpm / --load-n, a run-to-failure index, simulated lives


@pytest.fixture(scope="module")
def pump_dir(tmp_path_factory) -> Path:
    """One complete run whose name gives no condition."""
    d = tmp_path_factory.mktemp("pump")
    np.savez(d / "pumpA.npz", acc=_acc(np.random.default_rng(3), 60, 4.0), t_s=np.arange(60) * 10.0, fs_hz=25600.0)
    return d


def test_a_run_of_another_name_is_scored_under_the_condition_given(rul_model, pump_dir, tmp_path, capsys):
    import generator
    from generator.realdata.runfolders import index_runs

    m = str(rul_model)
    assert main(["evaluate", "--model", m, "--runs", str(pump_dir)]) == 2
    err = _one_error(capsys)
    assert "run pumpA of" in err and "needs the run's speed and load" in err and "--speed-rpm" in err
    assert main(["evaluate", "--model", m, "--runs", str(pump_dir), "--speed-rpm", "1650"]) == 2
    assert "needs the run's load" in _one_error(capsys)
    out_json = tmp_path / "opt.json"
    assert main(["evaluate", "--model", m, "--runs", str(pump_dir), "--speed-rpm", "1650", "--load-n", "4200",
                 "--json", str(out_json)]) == 0
    capsys.readouterr()
    by_option = json.loads(out_json.read_text())
    assert by_option["runs_source"] == "runs"
    assert (by_option["per_run"][0]["speed_rpm"], by_option["per_run"][0]["load_n"]) == (1650.0, 4200.0)
    # another condition, another L10 input: other predictions
    other = generator.evaluate(rul_model, runs=pump_dir, speed_rpm=1500.0, load_n=5000.0)
    assert other["series"]["pumpA"]["predicted_rul_s"] != by_option["series"]["pumpA"]["predicted_rul_s"]
    # the same condition from an index (faultgen index DIR --runs --speed-rpm --load-n), and from the Python face
    index_runs(pump_dir, speed_rpm=1650.0, load_n=4200.0, out=tmp_path / "idx.csv")
    assert main(["evaluate", "--model", m, "--runs", str(tmp_path / "idx.csv"), "--json", str(tmp_path / "i.json")]) == 0
    capsys.readouterr()
    by_index = json.loads((tmp_path / "i.json").read_text())
    assert by_index["runs_source"] == "index"
    assert by_index["series"] == by_option["series"] and by_index["phm2012_score"] == by_option["phm2012_score"]
    py = generator.evaluate(rul_model, runs=pump_dir, speed_rpm=1650.0, load_n=4200.0)
    assert py["series"] == by_option["series"]
    # an index with the speed only: the load from the option
    index_runs(pump_dir, speed_rpm=1650.0, out=tmp_path / "speed_only.csv")
    assert main(["evaluate", "--model", m, "--runs", str(tmp_path / "speed_only.csv")]) == 2
    assert "needs the run's load" in _one_error(capsys)
    res = generator.evaluate(rul_model, runs=tmp_path / "speed_only.csv", load_n=4200.0)
    assert res["series"] == by_option["series"]


def test_a_condition_far_from_the_run_s_own_is_refused(rul_model, runs_dir, capsys):
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(runs_dir), "--speed-rpm", "1000",
                 "--load-n", "4000"]) == 2
    err = _one_error(capsys)
    assert "--speed-rpm 1000: run Bearing1_1" in err and "1800 rpm" in err
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(runs_dir), "--load-n", "-3"]) == 2
    assert "--load-n -3: must be a number > 0" in _one_error(capsys)
    classifier_opts = ["--stride", "10"]
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(runs_dir), *classifier_opts]) == 2
    assert "--speed-rpm, --load-n" in _one_error(capsys)


def test_runs_too_sparse_for_the_cuts_are_warned_per_run(rul_model, runs_dir, tmp_path, capsys):
    d = tmp_path / "sparse"
    d.mkdir()
    rng = np.random.default_rng(4)
    np.savez(d / "Bearing1_1.npz", acc=_acc(rng, 4, 4.0), t_s=np.array([0.0, 10.0, 20.0, 28020.0]), fs_hz=25600.0)
    np.savez(d / "Bearing2_1.npz", acc=_acc(rng, 50, 4.0), t_s=np.arange(50) * 10.0, fs_hz=25600.0)
    out_json = tmp_path / "s.json"
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(d), "--json", str(out_json)]) == 0
    err = capsys.readouterr().err
    warned = [line for line in err.splitlines() if line.startswith("faultgen: warning: ")]
    assert len(warned) == 1, err
    assert ("run Bearing1_1: 4 snapshots, unevenly spaced (intervals 10 to 28000 s, median 10 s); its 9 cuts fall "
            "on 1 distinct snapshot(s) (snapshot 2 takes 9 of them)") in warned[0]
    res = json.loads(out_json.read_text())
    assert res["warnings"] == [warned[0].removeprefix("faultgen: warning: ")]
    note = {p["run"]: p["sampling"] for p in res["per_run"]}
    assert note["Bearing1_1"]["even"] is False and note["Bearing1_1"]["distinct_cut_snapshots"] == 1
    assert note["Bearing2_1"]["even"] is True and note["Bearing2_1"]["distinct_cut_snapshots"] == 9
    assert note["Bearing2_1"]["warning"] is None
    # evenly spaced but too few snapshots for nine cuts
    run = Run("short", np.arange(5) * 10.0, _acc(rng, 5, 1.0), 25600.0, ("horizontal", "vertical"))
    n = evaluate.sampling_note(run, baselines.CUT_FRACTIONS)
    assert n["even"] and n["distinct_cut_snapshots"] < 9 and "cuts fall on" in n["warning"]
    assert evaluate.sampling_note(run, None)["warning"] is None  # a cut run (truth file): spacing only
    # the evenly spaced runs of the fixture: no warning
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(runs_dir)]) == 0
    assert "warning" not in capsys.readouterr().err


def test_simulated_lives_are_scored_as_runs_with_their_condition(rul_model, tmp_path, capsys):
    import shutil

    lives_file = rul_model.parent / "lives.h5"
    out_json = tmp_path / "l.json"
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(lives_file), "--json", str(out_json)]) == 0
    capsys.readouterr()
    res = json.loads(out_json.read_text())
    labels = tj.read_lives(lives_file, signals=False)["labels"]
    assert res["runs_source"] == "lives" and res["runs"] == 4
    assert [p["run"] for p in res["per_run"]] == [f"life{i:05d}" for i in range(4)]
    assert {(p["speed_rpm"], p["load_n"]) for p in res["per_run"]} == {(1650.0, 4200.0)}
    for i, p in enumerate(res["per_run"]):
        sel = labels["trajectory"] == i
        assert res["series"][p["run"]]["true_rul_s"] == labels["rul_s"][sel].tolist()  # the lives' own labels
    folder = tmp_path / "lives"
    folder.mkdir()
    shutil.copy(lives_file, folder / "a.h5")  # a folder of lives files (no manifest)
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(folder), "--json", str(tmp_path / "f.json")]) == 0
    capsys.readouterr()
    assert json.loads((tmp_path / "f.json").read_text())["series"] == res["series"]
    assert main(["evaluate", "--model", str(rul_model), "--runs", str(folder), "--json", str(folder / "a.h5")]) == 2
    assert "which this command reads" in _one_error(capsys)


def test_the_raw_sample_is_warned_as_too_sparse_for_the_cuts(rul_model, capsys):
    import os

    raw = Path(os.environ.get(ENV_DIR, ROOT.parent / "shared" / "pronostia")) / "raw_sample"
    if not raw.is_dir():
        pytest.skip(f"no PRONOSTIA raw sample at {raw} (set ${ENV_DIR})")
    res = evaluate.evaluate_model(evaluate.load_inputs(rul_model, raw), warn=lambda line: None)
    (note,) = [p["sampling"] for p in res["per_run"]]
    assert res["runs"] == 1 and note["even"] is False and note["distinct_cut_snapshots"] == 1
    assert res["warnings"] == [note["warning"]] and "4 snapshots" in note["warning"]
    assert res["best_constant_phm2012_score"] == pytest.approx(1.0)  # why the warning: every cut is one snapshot
