"""benchmarks/rul_lobo.py on a few tiny synthetic lives and three tiny runs: it prints every figure, the score
of a held-out run is the one recomputed here from the equations (the median propagation, the law fitted on
the other runs, each life's recovered normal draw, the log-normal prior's law), the relabelling to the
corpus's own law gives back the lives and the snapshots the model's training draws, and vibration=true is
refused in one line.  The prior's quadrature (generator.life.model.PRIOR_*) is made coarse for speed: the
benchmark and the recomputation here call the same prior_rul."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from generator.life import model
from generator.life import trajectory as tj

ROOT = Path(__file__).resolve().parent.parent
C_N = 2000.0  # a load rating that makes L10, and so the lives, a few hundred snapshots
CONDITIONS = {1: (1800.0, 4000.0), 2: (1650.0, 4200.0), 3: (1500.0, 5000.0)}
RUNS = {"Bearing1_1": 190, "Bearing2_1": 120, "Bearing3_1": 150}  # snapshots, 10 s apart
SAMPLES = 16


def _bench():
    spec = importlib.util.spec_from_file_location("rul_lobo", ROOT / "benchmarks" / "rul_lobo.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(autouse=True)
def coarse_prior(monkeypatch):
    monkeypatch.setattr(model, "PRIOR_NODES", 60)
    monkeypatch.setattr(model, "PRIOR_AGES", 24)
    monkeypatch.setattr(model, "PRIOR_CANDIDATES", 200)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """Two lives files (8 lives: healthy, then a spall from a drawn snapshot to the failed one) and a folder
    of three complete runs named as PRONOSTIA's; the lives' (initiation, life) in s, condition by condition."""
    rng = np.random.default_rng(3)
    lives, truth = [], []
    for j in range(8):
        speed, load = CONDITIONS[1 + j % 3]
        k_init, n_prop = int(rng.integers(60, 160)), int(rng.integers(15, 45))
        n = k_init + n_prop
        spall = np.r_[np.zeros(k_init), np.linspace(0.1, 3.3, n_prop)]
        stage = np.r_[np.zeros(k_init), np.ones(n_prop)].astype(np.int8)
        stage[-1] = 3
        z = np.zeros(n)
        acc = (0.3 * rng.standard_normal((n, 2, SAMPLES))).astype(np.float32)
        lives.append(tj.Life(index=j, t_s=np.arange(n) * 10.0, acc=acc, fs_hz=25600.0, speed_rpm=speed, load_n=load,
                             spall_mm=spall, depth_mm=0.1 * spall, floor_rms_g=z + 0.3, debris_rate_hz=z,
                             clearance_um=z, stage=stage, seeds=np.arange(n, dtype=np.uint64),
                             initiation_s=10.0 * k_init, failed_by="spall", interval_s=10.0))
        truth.append((speed, load, 10.0 * k_init, 10.0 * n))
    d = tmp_path_factory.mktemp("lobo")
    spec = tj.load_spec(ROOT / "configs" / "pronostia.toml", {"degradation.dynamic_load_rating_n": C_N})
    tj.write_lives(d / "lives_a.h5", spec, lives=lives[:5])
    tj.write_lives(d / "lives_b.h5", spec, lives=lives[5:])
    runs = d / "runs"
    runs.mkdir()
    for name, n in RUNS.items():
        np.savez(runs / f"{name}.npz", acc=(0.3 * rng.standard_normal((n, 2, SAMPLES))).astype(np.float32),
                 t_s=np.arange(n) * 10.0, fs_hz=25600.0)
    return {"files": [d / "lives_a.h5", d / "lives_b.h5"], "runs": runs, "truth": truth, "spec": spec}


def _figures(text: str) -> dict:
    return dict(line.split("=", 1) for line in text.splitlines() if "=" in line)


def test_the_benchmark_prints_every_figure_and_scores_a_held_out_run_as_recomputed(data, tmp_path, capsys):
    out = tmp_path / "lobo.json"
    assert _bench().main(["--data", str(data["files"][0]), "--data", str(data["files"][1]),
                          "--runs", str(data["runs"]), "--json", str(out)]) == 0
    fig = _figures(capsys.readouterr().out)
    names = ["relabelled_all_six_phm2012_score", "lobo_phm2012_score", "lobo_mape", "best_constant_lobo_phm2012_score",
             "best_proportional_lobo_phm2012_score", "propagation_median_s", "corpus_lives", "cuts"]
    names += [f"{r}.{k}" for r in RUNS for k in ("lobo_phm2012_score", "relabelled_all_six_phm2012_score",
                                                  "lobo_law_median_l10", "lobo_law_sigma")]
    missing = [n for n in names if n not in fig]
    assert not missing, missing
    assert fig["corpus_lives"] == "8" and fig["cuts"] == "27"
    record = json.loads(out.read_text())
    assert record["figures"]["lobo_phm2012_score"] == float(fig["lobo_phm2012_score"])
    assert record["commit"] and record["date"] and record["machine"]["cpus"]

    # the equations, for Bearing2_1 left out
    prop = float(np.median([life - init for _, _, init, life in data["truth"]]))
    assert float(fig["propagation_median_s"]) == pytest.approx(prop, abs=0.5)

    def l10(speed, load):  # ISO 281: (C / P)^3 10^6 revolutions
        return (C_N / load) ** 3 * 1e6 / (speed / 60.0)

    others = [n for n in RUNS if n != "Bearing2_1"]
    x = [math.log((10.0 * RUNS[n] - prop) / l10(*CONDITIONS[int(n[7])])) for n in others]
    med, sig = math.exp(np.mean(x)), float(np.std(x))
    assert float(fig["Bearing2_1.lobo_law_median_l10"]) == pytest.approx(med, abs=1e-4)
    a1_half = 0.95 * (math.log(2.0) / math.log(1 / 0.9)) ** (2 / 3) + 0.05
    deg = data["spec"].degradation
    med0, sig0 = deg.initiation_life_factor * a1_half, deg.initiation_log_sigma
    ln_life = []
    for speed, load, init, life in data["truth"]:
        z = (math.log(init / l10(speed, load)) - math.log(med0)) / sig0
        new = round((med * math.exp(sig * z) * l10(speed, load) + life - init) / 10.0) * 10.0
        ln_life.append(math.log(new / l10(speed, load)))
    mu, sd = float(np.mean(ln_life)), float(np.std(ln_life))
    n = RUNS["Bearing2_1"]
    t, life_run = np.arange(n) * 10.0, 10.0 * n
    accuracy = []
    for f in np.arange(1, 10) / 10:
        i = int(np.flatnonzero(t <= f * life_run + 1e-9)[-1])
        pred = float(model.prior_rul(t[:i + 1], mu + math.log(l10(*CONDITIONS[2])), sd, 10.0)[-1])
        act = life_run - t[i]
        er = 100.0 * (act - pred) / act
        accuracy.append(math.exp(-math.log(0.5) * er / 5) if er <= 0 else math.exp(math.log(0.5) * er / 20))
    rows = [r for r in record["cut_rows"] if r["run"] == "Bearing2_1"]
    assert [r["accuracy"] for r in rows] == pytest.approx(accuracy, abs=1e-9)
    assert float(fig["Bearing2_1.lobo_phm2012_score"]) == pytest.approx(np.mean(accuracy), abs=6e-5)


def test_relabelling_to_the_corpus_s_own_law_gives_back_the_lives_and_the_model_s_training_snapshots(data):
    bench = _bench()
    lives = bench.read_lives(data["files"])
    assert lives.life_s.tolist() == [life for *_, life in data["truth"]]
    same = bench.relabel(lives, lives.law_median_l10, lives.law_sigma)
    assert same == pytest.approx(lives.life_s, abs=1e-6)
    opts = model.RulOptions(samples_per_life=50)
    mine, theirs = bench.training_set(lives, same, opts), model.training_inputs(data["files"], opts)
    for key in ("x", "y", "w", "life_s", "l10_s"):
        assert mine[key] == pytest.approx(theirs[key], rel=1e-12), key


def test_the_perceptron_is_scored_too(data, capsys):
    assert _bench().main(["--data", str(data["files"][0]), "--data", str(data["files"][1]), "--runs",
                          str(data["runs"]), "--set", "regressor=mlp", "--set", "steps=5"]) == 0
    fig = _figures(capsys.readouterr().out)
    assert fig["regressor"] == "mlp" and 0.0 <= float(fig["lobo_phm2012_score"]) <= 1.0


def test_vibration_is_refused_in_one_line(data, tmp_path, capsys):
    out = tmp_path / "lobo.json"
    assert _bench().main(["--data", str(data["files"][0]), "--runs", str(data["runs"]), "--set", "vibration=true",
                          "--json", str(out)]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.count("\n") == 1
    assert cap.err.startswith("rul_lobo: error: --set vibration=true: relabelling moves the lives' ages"), cap.err
    assert not out.exists()
