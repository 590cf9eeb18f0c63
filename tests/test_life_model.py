"""The RUL model: causal features that cancel a machine's own scale, a model file that records its data,
training that learns an RUL the signal shows, and its command line."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
import torch

from generator import cli
from generator.errors import ConfigError
from generator.life import baselines, evaluate, model
from generator.life import trajectory as tj
from generator.life.runs import Run

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "pronostia.toml"
FS = 25600.0


def _synthetic_life(index: int, n: int, rng) -> tj.Life:
    """A life whose vibration grows over its last half: RMS x (1 + 4 (age / life)^4), 256 samples."""
    u = np.arange(n) / n
    growth = 1.0 + 4.0 * np.clip(2 * u - 1, 0, 1) ** 2
    acc = (0.3 * rng.standard_normal((n, 2, 256)) * growth[:, None, None]).astype(np.float32)
    z = np.zeros(n)
    return tj.Life(index=index, t_s=np.arange(n) * 10.0, acc=acc, fs_hz=FS, speed_rpm=1800.0, load_n=4000.0,
                   spall_mm=z, depth_mm=z, floor_rms_g=z, debris_rate_hz=z, clearance_um=z,
                   stage=np.zeros(n, np.int8), seeds=np.arange(n, dtype=np.uint64), initiation_s=0.0,
                   failed_by="peak", interval_s=10.0)


@pytest.fixture(scope="module")
def lives_file(tmp_path_factory):
    rng = np.random.default_rng(1)
    lives = [_synthetic_life(i, int(n), rng) for i, n in enumerate(rng.integers(60, 240, size=10))]
    path = tmp_path_factory.mktemp("lives") / "lives.h5"
    tj.write_lives(path, tj.load_spec(CONFIG), lives=lives)
    return path


@pytest.fixture(scope="module")
def trained(lives_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("model") / "rul.pt"
    torch.set_num_threads(1)
    ckpt = model.train([lives_file], out, model.RulOptions(steps=400, baseline_snapshots=10, window=5, vibration=True))
    return out, ckpt


def test_running_median_and_baseline_against_loops():
    x = np.random.default_rng(0).standard_normal((17, 3))
    med = model._running_median(x, 4)
    base = model._expanding_baseline(x, 5)
    for k in range(17):
        assert np.allclose(med[k], np.median(x[max(0, k - 3):k + 1], axis=0))
        assert np.allclose(base[k], np.median(x[:min(k + 1, 5)], axis=0))


def test_own_scale_cancels():
    rng = np.random.default_rng(2)
    acc = rng.standard_normal((50, 2, 256)).astype(np.float64)
    opts = model.RulOptions(baseline_snapshots=10, window=5)
    a = model.health_features(acc, FS, opts)
    b = model.health_features(3.7 * acc, FS, opts)
    assert np.allclose(a, b, atol=1e-9)
    assert np.allclose(a[0], 0.0)  # the first snapshot is its own baseline


def test_model_file_records_its_data(trained, lives_file):
    out = trained[0]
    loaded = torch.load(out, weights_only=True)
    assert loaded["task"] == "rul" and loaded["lives"] == 10
    assert loaded["data"][0]["sha256"] == hashlib.sha256(Path(lives_file).read_bytes()).hexdigest()
    assert loaded["data"][0]["bytes"] == Path(lives_file).stat().st_size
    assert loaded["lives_config"] == tj.load_spec(CONFIG).to_json()
    assert loaded["data"][0]["lives_config_sha256"] == hashlib.sha256(loaded["lives_config"].encode()).hexdigest()
    assert loaded["history"][-1]["loss"] < loaded["history"][0]["loss"]


def test_predictions_are_causal_and_scale_free(trained, lives_file):
    m = model.RulModel.load(trained[0])
    run = tj.runs_from_file(lives_file)[3]
    run = Run("Bearing1_9", run.t_s, run.acc, run.fs_hz, run.channels)
    full = m.predict(run)
    assert full.shape == (run.n_snapshots,) and np.all(full > 0)
    for k in (0, 7, 40, run.n_snapshots - 1):
        part = evaluate._prefix(run, k)
        assert m.predict(part)[-1] == pytest.approx(full[k], rel=1e-5)
    louder = Run(run.run_id, run.t_s, run.acc * 5.0, run.fs_hz, run.channels)
    assert np.allclose(m.predict(louder), full, rtol=1e-5)
    with pytest.raises(ConfigError, match="needs the run's speed and load"):
        m.predict(Run("x", run.t_s, run.acc, run.fs_hz, run.channels))


def test_learns_what_the_signal_shows(trained, lives_file):
    """On lives whose vibration rises over their last half, the trained model beats the best constant and
    the best proportional-to-age predictor tuned on the answers (the cuts of those lives)."""
    m = model.RulModel.load(trained[0])
    runs = [Run(f"Bearing1_{r.run_id[-2:]}", r.t_s, r.acc, r.fs_hz, r.channels) for r in tj.runs_from_file(lives_file)]
    res = evaluate.evaluate(runs, m.predict, health_indicator=m.health_indicator)
    cut_list = baselines.all_cuts(runs)
    assert res["phm2012_score"] > baselines.best_constant(cut_list)[1]
    assert res["phm2012_score"] > baselines.best_proportional(cut_list)[1]


def test_refusals(tmp_path, lives_file):
    with pytest.raises(ConfigError, match=r"^nope: unknown RUL option \("):
        model.RulOptions.from_mapping({"nope": 1})
    with pytest.raises(ConfigError, match="^window = 0: must be an integer >= 1$"):
        model.RulOptions(window=0)
    bad = tmp_path / "x.h5"
    bad.write_bytes(b"not hdf5")
    with pytest.raises(ConfigError, match="not a readable HDF5 file"):
        model.train([bad], tmp_path / "m.pt")
    with pytest.raises(ConfigError, match="no such file"):
        model.train([tmp_path / "none.h5"], tmp_path / "m.pt")
    assert not (tmp_path / "m.pt").exists()
    with pytest.raises(ConfigError, match="not a RUL model"):
        torch.save({"task": "fault"}, tmp_path / "f.pt")
        model.RulModel.load(tmp_path / "f.pt")


def _cli(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_train_command(tmp_path, capsys, lives_file):
    out = tmp_path / "m.pt"
    code, text, err = _cli(capsys, "train", "--task", "rul", "--data", str(lives_file), "--out", str(out),
                           "--set", "steps=20", "--seed", "3", "--quiet", "--threads", "1")
    assert code == 0 and "RUL model on 10 simulated lives" in text, err
    assert torch.load(out, weights_only=True)["options"]["seed"] == 3
    for argv, message in ((("--data", str(tmp_path / "none.h5")), "no such file"),
                          (("--data", str(lives_file), "--epochs", "3"), "--epochs: an option of the fault classifier"),
                          (("--data", str(lives_file), "--set", "nope=1"), "--set nope=1: unknown RUL option ("),
                          ((), "--data LIVES.h5 is required")):
        code, text, err = _cli(capsys, "train", "--task", "rul", "--out", str(tmp_path / "n.pt"), *argv)
        assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "n.pt").exists()


FAST = ("--set", "signal.duration_s=0.02", "--set", "degradation.initiation_life_factor=0.0005",
        "--set", "degradation.growth_coefficient=2.5e-3", "--set", "life.max_snapshots=400")


def test_life_commands(tmp_path, capsys):
    out = tmp_path / "lives.h5"
    code, text, err = _cli(capsys, "life", "simulate", str(CONFIG), "--lives", "1", "--first", "2", "--out", str(out),
                           *FAST)
    assert code == 0 and "1 lives (indices 2..2" in text, err
    spec = tj.load_spec(CONFIG, {"signal.duration_s": 0.02, "degradation.initiation_life_factor": 0.0005,
                                 "degradation.growth_coefficient": 2.5e-3, "life.max_snapshots": 400})
    direct = tj.simulate_life(spec, 2)
    data = tj.read_lives(out)
    assert np.array_equal(data["signal"], direct.acc) and np.all(data["labels"]["trajectory"] == 2)
    # a real-run folder for the likeness: the simulated life itself, as a .npz
    runs_dir = tmp_path / "runs"
    runs_dir.mkdir()
    np.savez(runs_dir / "Bearing1_1.npz", acc=direct.acc, t_s=direct.t_s, fs_hz=direct.fs_hz)
    code, text, err = _cli(capsys, "life", "likeness", "--sim", str(out), "--runs", str(runs_dir))
    assert code == 0 and "likeness.Bearing1_1.rms_mean_abs_log_ratio=0.000" in text, err
    for argv, message in ((("simulate", str(CONFIG), "--lives", "0", "--out", str(tmp_path / "a.h5")), "--lives 0"),
                          (("simulate", str(tmp_path / "no.toml"), "--lives", "1", "--out", str(tmp_path / "a.h5")),
                           "no such config file"),
                          (("simulate", str(CONFIG), "--lives", "1", "--out", str(tmp_path / "a.h5"), "--set",
                            "life.nope=1"), "--set life.nope=1: unknown [life] key"),
                          (("likeness", "--sim", str(tmp_path / "none.h5"), "--runs", str(runs_dir)), "no such file"),
                          (("likeness", "--sim", str(out), "--runs", str(tmp_path / "empty")), "not a folder of runs")):
        code, text, err = _cli(capsys, "life", *argv)
        assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "a.h5").exists()


def test_age_regressor_learns_the_residual_life_of_a_known_law():
    # lives all of one length L: the residual life at age t is L - t exactly, and the PHM 2012 loss is
    # at its optimum there (the last 25 % of the life, where ln RUL falls steeply in ln age, is left out:
    # the small perceptron rounds it off)
    opts = model.RulOptions(condition=False, steps=1500)
    rng = np.random.default_rng(0)
    life = 2000.0
    t = rng.uniform(0.0, life - 10.0, 2000)
    fit = model.fit_arrays(np.log(t + 10.0)[:, None], np.log(life - t), np.full(t.size, 1.0 / t.size), opts)
    net = model._net(1, opts.hidden)
    net.load_state_dict(fit["state_dict"])
    ages = np.array([100.0, 500.0, 1000.0, 1250.0, 1500.0])
    x = ((np.log(ages + 10.0) - fit["x_mean"][0]) / fit["x_std"][0])[:, None].astype(np.float32)
    with torch.no_grad():
        pred = np.exp(net(torch.from_numpy(x))[:, 0].numpy() * fit["y_std"] + fit["y_mean"])
    np.testing.assert_allclose(pred, life - ages, rtol=0.06)


def test_prior_rul_of_one_life_length_is_the_residual_life():
    ages = np.array([0.0, 100.0, 700.0, 1500.0, 1900.0])
    pred = model.prior_rul(ages, np.log(2000.0), 1e-4, 10.0)
    np.testing.assert_allclose(pred, 2000.0 - ages, rtol=0.02)
    assert model.prior_rul(np.array([5000.0]), np.log(2000.0), 1e-4, 10.0)[0] == 10.0  # past every life


def test_prior_rul_maximises_the_expected_accuracy():
    # a naive oracle: lives drawn from the law, those longer than the age weighted by 1 / life, the
    # expected PHM 2012 accuracy on a fine grid of RULs
    from generator.life.metrics import phm2012_accuracy

    mu, sigma = np.log(10000.0), 0.5
    lives = np.exp(mu + sigma * np.random.default_rng(4).standard_normal(200000))
    grid = np.exp(np.linspace(np.log(50.0), np.log(40000.0), 3000))
    for age in (500.0, 6000.0, 15000.0):
        alive = lives[lives > age]
        w = (1.0 / alive) / np.sum(1.0 / alive)
        expected = np.array([np.sum(w * phm2012_accuracy(alive - age, np.full(alive.size, r))) for r in grid])
        pred = model.prior_rul(np.array([age]), mu, sigma, 10.0)[0]
        at_pred = np.sum(w * phm2012_accuracy(alive - age, np.full(alive.size, pred)))
        assert at_pred >= expected.max() - 0.005, (age, pred, grid[np.argmax(expected)])


def test_default_model_is_the_lognormal_prior_of_its_lives(tmp_path, lives_file, trained):
    ckpt = model.train([lives_file], tmp_path / "p.pt", model.RulOptions())
    data = tj.read_lives(lives_file, signals=False)["labels"]
    first = np.unique(data["trajectory"], return_index=True)[1]
    ratio = data["life_s"][first] / model.dg.l10_seconds(4000.0, 4000.0, 1800.0)
    assert ckpt["prior"]["mu"] == pytest.approx(np.mean(np.log(ratio)))
    assert ckpt["prior"]["sigma"] == pytest.approx(np.std(np.log(ratio)))
    assert ckpt["state_dict"] is None and trained[1]["prior"] is None  # vibration on: the perceptron
    run = tj.runs_from_file(lives_file)[0]
    run = Run("Bearing1_9", run.t_s, run.acc, run.fs_hz, run.channels)
    l10 = model.dg.l10_seconds(4000.0, 4000.0, 1800.0)
    np.testing.assert_allclose(model.RulModel.load(tmp_path / "p.pt").predict(run),
                               model.prior_rul(run.t_s, ckpt["prior"]["mu"] + np.log(l10), ckpt["prior"]["sigma"],
                                               10.0))
    with pytest.raises(ConfigError, match="regressor = 'nope': must be one of 'lognormal', 'mlp'"):
        model.train([lives_file], tmp_path / "n.pt", model.RulOptions(regressor="nope"))
    # a model file written before the prior (no regressor in its options) is the perceptron
    old = torch.load(trained[0], weights_only=True)
    old["options"].pop("regressor")
    torch.save(old, tmp_path / "old.pt")
    np.testing.assert_allclose(model.RulModel.load(tmp_path / "old.pt").predict(run),
                               model.RulModel.load(trained[0]).predict(run))
