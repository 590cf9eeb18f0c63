"""The sim-to-real pipeline: band envelope order spectra, the sensor-agnostic augmentation, the ensemble, and a smoke
run of benchmarks/sim2real_cwru.py on a tiny corpus (real CWRU records from ../shared/cwru)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from generator.ml import CLASSES, transforms as T
from generator.ml import sim2real as S
from generator.ml.model import Ensemble, arch_for, build_model, ensemble_arch
from generator.ml.options import TrainConfig
from generator.ml.train import load_checkpoint


ROOT = Path(__file__).resolve().parents[1]
FS = 12000.0


def _am_noise(n, length, order, speed_rpm, band_hz, depth=0.8, seed=0, floor=0.05):
    """Gaussian noise in a band, amplitude-modulated at ``order`` x shaft frequency, over a white floor."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, length))
    spec = np.fft.rfft(x, axis=1)
    f = np.fft.rfftfreq(length, 1 / FS)
    spec[:, (f < band_hz[0]) | (f > band_hz[1])] = 0
    x = np.fft.irfft(spec, n=length, axis=1)
    t = np.arange(length) / FS
    x = x * (1 + depth * np.cos(2 * np.pi * order * speed_rpm / 60 * t))
    return x + floor * x.std() * rng.standard_normal((n, length))


@pytest.mark.parametrize("speed, band", [(1797.0, (2600, 3400)), (1730.0, (700, 1300)), (1750.0, (4600, 5600))])
def test_envorder_puts_a_modulation_line_at_its_order_in_any_band(speed, band):
    tr = T.from_spec([T.BandEnvelopeOrder().spec()])
    x = _am_noise(4, 4096, 3.5848, speed, band)
    out = tr(x[:, None, :].astype(np.float32), {"fs_hz": FS, "speed_rpm": np.full(4, speed)})
    assert out.shape == (4, 1, 256) and out.dtype == np.float32
    orders = np.linspace(0, 12, 256)
    peak = orders[out[:, 0].mean(0)[orders > 0.5].argmax() + np.count_nonzero(orders <= 0.5)]
    assert abs(peak - 3.5848) < 0.06
    assert out[:, 0].mean(0).max() > np.median(out[:, 0]) + 0.8  # the line stands out of the floor (log 2)


def test_envorder_is_gain_invariant_and_round_trips_its_spec():
    tr = T.BandEnvelopeOrder(bands=[(500, 2000), (2000, 5000)], n_bins=128, max_order=10)
    x = _am_noise(3, 2048, 5.4152, 1772.0, (1000, 4000))[:, None, :]
    ctx = {"fs_hz": FS, "speed_rpm": np.full(3, 1772.0)}
    np.testing.assert_allclose(tr(x, ctx), tr(9.81 * x, ctx), rtol=1e-5, atol=1e-5)
    again = T.from_spec(json.loads(json.dumps([tr.spec()])))
    np.testing.assert_array_equal(again(x, ctx), tr(x, ctx))
    assert again.needs_speed and again.spectral and tr.out_length(2048, FS) == 128


def test_augment_is_a_gain_and_a_sign_per_window_and_nothing_else():
    cfg = TrainConfig.preset("sim2real").group("augment")
    assert set(cfg) == {"kind", "gain", "polarity"}  # no physics left at training time (the machine is in the corpus)
    rng = np.random.default_rng(1)
    x = rng.standard_normal((400, 2, 512)).astype(np.float32)
    a = S.augment(x, np.random.default_rng(7), cfg)
    assert a.shape == x.shape and a.dtype == np.float32
    np.testing.assert_array_equal(a, S.augment(x, np.random.default_rng(7), cfg))  # seeded
    assert not np.array_equal(a, S.augment(x, np.random.default_rng(8), cfg))
    # one factor per window, shared by its channels and samples: the window's shape is untouched
    ratio = a / x
    factor = ratio[:, 0, :1]
    np.testing.assert_allclose(ratio, np.broadcast_to(factor[:, :, None], ratio.shape), rtol=1e-5)
    lo, hi = cfg["gain"]
    g = np.abs(factor[:, 0])
    assert g.min() >= lo * (1 - 1e-6) and g.max() <= hi * (1 + 1e-6)
    # log-uniform over [lo, hi]: log g uniform, mean log(lo hi) / 2, standard deviation log(hi / lo) / sqrt(12)
    assert abs(np.log(g).mean() - np.log(lo * hi) / 2) < 4 * np.log(hi / lo) / np.sqrt(12 * len(g))
    assert abs(np.log(g).std() - np.log(hi / lo) / np.sqrt(12)) < 0.05
    # the sign flips with probability polarity (binomial: 4 standard deviations)
    p = cfg["polarity"]
    assert abs((factor < 0).mean() - p) < 4 * np.sqrt(p * (1 - p) / len(g))
    # gain [1, 1] and polarity 0: the windows as they came; polarity 1 with gain [2, 2]: -2 x
    np.testing.assert_array_equal(S.augment(x, np.random.default_rng(7), dict(cfg, gain=(1.0, 1.0), polarity=0.0)), x)
    np.testing.assert_allclose(S.augment(x, np.random.default_rng(7), dict(cfg, gain=(2.0, 2.0), polarity=1.0)), -2 * x,
                               rtol=1e-6)


def test_ensemble_averages_member_probabilities():
    arch = dict(arch_for(1, 4, 256), coord=True)
    torch.manual_seed(0)
    net = build_model(ensemble_arch([arch, arch]))
    assert isinstance(net, Ensemble) and net.head[-1].out_features == 4
    net.eval()
    x = torch.randn(5, 1, 256)
    with torch.no_grad():
        p = torch.softmax(net(x), 1)
        q = torch.stack([torch.softmax(m(x), 1) for m in net.members]).mean(0)
    torch.testing.assert_close(p, q)


def _run_benchmark(args: list[str]) -> list[str]:
    """The benchmark script run as a user runs it (a subprocess); its stdout lines."""
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "sim2real_cwru.py"), *args],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout.strip().splitlines()


@pytest.mark.slow
def test_benchmark_pipeline_on_a_tiny_corpus(tmp_path, cwru_dir):  # cwru_dir: tests/conftest.py
    out_json, model = tmp_path / "res.json", tmp_path / "sim2real.pt"
    lines = _run_benchmark(["--quick", "--cwru", str(cwru_dir), "--work", str(tmp_path / "work"), "--jobs", "1",
                            "--json", str(out_json), "--model", str(model)])
    assert lines[-2].startswith("sim2real_macro_accuracy=") and lines[-1].startswith("real2real_macro_accuracy=")
    for line in lines[-2:]:
        assert 0.0 <= float(line.split("=")[1]) <= 1.0
    res = json.loads(out_json.read_text())
    speeds = {round(r["speed_rpm"]) for r in res["sim2real"]["per_record"]}
    assert speeds == {1797, 1772, 1750} and "1797/normal" in res["tables"] and "all/macro" in res["tables"]
    assert res["real2real"]["per_class"]["normal"]["windows"] == 0  # 1750 rpm has no normal record
    ckpt, net = load_checkpoint(model)
    assert ckpt["channels"] == ["sensor"] and ckpt["transform"][0]["name"] == "envorder"
    assert ckpt["arch"]["name"] == "ensemble" and ckpt["classes"] == list(CLASSES)
    assert (tmp_path / "work" / "corpus" / "manifest.json").is_file()


@pytest.mark.slow
def test_benchmark_over_several_seeds_reports_each_and_the_mean(tmp_path, cwru_dir):
    out_json, model = tmp_path / "res.json", tmp_path / "m.pt"
    lines = _run_benchmark(["--quick", "--tune", "--seeds", "0,1", "--cwru", str(cwru_dir), "--work", str(tmp_path / "w"),
                            "--jobs", "1", "--json", str(out_json), "--model", str(model)])
    per_seed = [float(v) for v in lines[-3].removeprefix("tuning_1797_macro_accuracy_per_seed=").split(",")]
    res = json.loads(out_json.read_text())
    assert res["seeds"] == [0, 1] and [r["seed"] for r in res["runs"]] == [0, 1]
    assert per_seed == [round(r["sim2real"]["macro_accuracy"], 4) for r in res["runs"]]
    assert lines[-1] == f"tuning_1797_macro_accuracy={np.mean([r['sim2real']['macro_accuracy'] for r in res['runs']]):.4f}"
    assert {round(r["speed_rpm"]) for r in res["runs"][1]["sim2real"]["per_record"]} == {1797}
    for seed in (0, 1):
        ckpt, _ = load_checkpoint(tmp_path / f"m-seed{seed}.pt")
        assert ckpt["train_config"]["seed"] == seed and ckpt["recipe"] == "sim2real"
    assert not model.exists()
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "sim2real_cwru.py"), "--seeds", "0,x"],
                         capture_output=True, text=True)
    assert res.returncode == 2 and "expected comma-separated integers" in res.stderr


@pytest.fixture(scope="module")
def tiny_corpus(tmp_path_factory) -> Path:
    """A tiny corpus of configs/cwru_sim2real.toml (8 records per class, 3 per outer-race position, half a
    second each: the benchmark's --quick corpus), made through the sweep API."""
    from generator.config import read_toml
    from generator.corpus import parse_spec, run_sweep

    doc = read_toml(ROOT / "configs" / "cwru_sim2real.toml")
    for case in doc["sweep"]["cases"]:
        case["records"] = 8 if "records" in case and case["fault"]["type"] != "outer_race" else 3
    doc["static"]["signal"]["duration_s"] = 0.5
    out = tmp_path_factory.mktemp("sim") / "corpus"
    assert run_sweep(parse_spec(doc, default_name="sim2real-quick"), out, jobs=1, progress=False).complete
    return out


def test_faultgen_train_runs_the_sim2real_recipe_by_default(tiny_corpus, tmp_path, capsys):
    from generator.cli import main
    from generator.ml.dataset import WindowDataset
    from generator.ml.train import train

    toml = tmp_path / "train.toml"
    toml.write_text("[train]\nepochs = 1\nmembers = 2\nwindow = 2048\nwindows_per_record = 1\n"
                    "[train.augment]\npolarity = 0.3\n")
    out = tmp_path / "m.pt"
    assert main(["train", "--data", str(tiny_corpus), "--out", str(out), "--quiet", "--config", str(toml)]) == 0
    assert "wrote " in capsys.readouterr().out
    ckpt, net = load_checkpoint(out)
    assert ckpt["recipe"] == "sim2real" and ckpt["arch"]["name"] == "ensemble" and len(net.members) == 2
    assert ckpt["channels"] == ["sensor"] and ckpt["transform"] == [T.BandEnvelopeOrder().spec()]
    assert ckpt["train_config"]["augment.polarity"] == 0.3 and ckpt["train_config"]["augment.kind"] == "sim2real"
    # the command is the library function: the same config gives the same weights
    cfg = TrainConfig.preset("sim2real", epochs=1, members=2, window=2048, windows_per_record=1, augment_polarity=0.3)
    again = train([tiny_corpus], None, cfg, progress=False, log=lambda m: None)
    for k in ckpt["state_dict"]:
        assert torch.equal(ckpt["state_dict"][k], again["state_dict"][k]), k
    assert again["config_sha256"] == ckpt["config_sha256"]
    ds = WindowDataset([tiny_corpus], window=2048, channels=["sensor"])
    speeds = ds.records["speed_rpm"]
    assert ckpt["training_domain"]["speed_rpm"] == [float(speeds.min()), float(speeds.max())]
    assert ckpt["training_domain"]["records"] == ds.n_records == ckpt["split"]["train_records"] == 33
    ds.close()
    # half-second records (6000 samples) cannot hold an 8192-sample window: one line, nothing written
    bad = tmp_path / "bad.pt"
    assert main(["train", "--data", str(tiny_corpus), "--out", str(bad), "--quiet", "--window", "8192"]) == 2
    err = capsys.readouterr().err
    assert err == (f"faultgen: error: {tiny_corpus / 'shard-00000.h5'}: records of 6000 samples are shorter than the "
                   "8192-sample window (window 8192: give at most 6000, or a corpus of longer records)\n")
    assert not bad.exists()


def test_sim2real_recipe_with_validation_and_without_augmentation(tiny_corpus):
    from generator.ml.train import train

    quiet = lambda m: None  # noqa: E731
    small = dict(epochs=1, members=2, window=2048, windows_per_record=1)
    a = train([tiny_corpus], None, TrainConfig.preset("sim2real", val_fraction=0.25, **small), progress=False, log=quiet)
    assert a["split"]["val_records"] > 0 and a["split"]["train_records"] + a["split"]["val_records"] == 33
    assert a["training_domain"]["records"] == a["split"]["train_records"]
    assert 0 <= a["history"][0]["val_accuracy"] <= 1 and a["split"]["val_windows"] > 0
    b = train([tiny_corpus], None, TrainConfig.preset("sim2real", augment_kind="none", **small), progress=False,
              log=quiet)
    assert b["train_config"]["augment.kind"] == "none" and b["channels"] == ["sensor"]


def test_the_sampler_applies_the_augmentation_to_the_raw_windows_and_none_means_none(tiny_corpus):
    from generator.ml.train import Corpus, RandomWindows, augmentation

    corpus = Corpus([tiny_corpus])
    mem = corpus.in_memory(["sensor"], list(CLASSES))
    rows = np.arange(len(mem))

    def features(**values):
        cfg = TrainConfig.preset("sim2real", window=1024, windows_per_record=2, transform="none", **values)
        return RandomWindows(mem, rows, cfg, T.from_spec(cfg.transform), augmentation(cfg)).features(3)

    raw, labels = features(augment_kind="none")
    aug, labels2 = features()
    np.testing.assert_array_equal(labels, labels2)
    # the same windows (the offsets do not depend on the augmentation), each times its gain and sign
    factor = (aug * raw).sum(-1) / (raw * raw).sum(-1)
    np.testing.assert_allclose(aug, factor[..., None] * raw, rtol=1e-4, atol=1e-6 * np.abs(raw).max())
    assert 0.5 <= np.abs(factor).min() and np.abs(factor).max() <= 2.0 and (factor < 0).any() and (factor > 0).any()
    # none is none: the windows exactly as the corpus holds them
    rec = np.repeat(rows, 2)
    for i in range(len(rec)):
        s = mem.signal[rec[i], 0]
        assert any(np.array_equal(s[k:k + 1024], raw[i, 0]) for k in np.flatnonzero(s[:len(s) - 1023] == raw[i, 0, 0])), i
    # the default transform does not see gain and sign (normalised band envelopes): the step is for raw transforms
    cfg = TrainConfig.preset("sim2real", window=2048, windows_per_record=1)
    off = TrainConfig.preset("sim2real", window=2048, windows_per_record=1, augment_kind="none")
    f_on = RandomWindows(mem, rows, cfg, T.from_spec(cfg.transform), augmentation(cfg)).features(0)[0]
    f_off = RandomWindows(mem, rows, off, T.from_spec(off.transform), augmentation(off)).features(0)[0]
    np.testing.assert_allclose(f_on, f_off, atol=1e-4)


def _write_fan_end_folder(folder: Path) -> None:
    """A fixture folder in the npz naming: fan-end fault records (keys DE, FE, BA at 12 kHz) at three loads,
    the normal baselines at 48 kHz (keys DE, FE), and one drive-end fault record that a fan-end run must leave
    out.  The signals are noise with a tone on FE (a fixture, not data: the figures it gives mean nothing)."""
    rng = np.random.default_rng(11)
    folder.mkdir()
    for rpm in (1797, 1772, 1750):
        for name in ("IR_7", "B_7", "OR@6_7"):
            n = 30000
            fe = 0.1 * rng.standard_normal((n, 1)) + np.sin(2 * np.pi * 3000 * np.arange(n) / FS)[:, None]
            np.savez(folder / f"{rpm}_{name}_FE.npz", DE=0.1 * rng.standard_normal((n, 1)), FE=fe,
                     BA=0.1 * rng.standard_normal((n, 1)))
    for rpm in (1797, 1772):
        n = 120000
        np.savez(folder / f"{rpm}_Normal.npz", DE=0.1 * rng.standard_normal((n, 1)), FE=0.1 * rng.standard_normal((n, 1)))
    np.savez(folder / "1797_IR_7_DE12.npz", DE=rng.standard_normal((30000, 1)), FE=rng.standard_normal((30000, 1)))


@pytest.mark.slow
def test_benchmark_fan_end_run_reads_the_fan_end_records_on_fe_with_the_6203(tmp_path):
    """``--end FE``: the corpus of the sim-to-real config with the 6203's kinematics, evaluation on the fan-end
    fault records and the normal baselines, every record on FE (the drive-end fault record left out); a folder
    without fan-end fault records, and --tune with --end FE, end in one line."""
    cwru = tmp_path / "cwru"
    _write_fan_end_folder(cwru)
    out_json, model = tmp_path / "res.json", tmp_path / "fe.pt"
    lines = _run_benchmark(["--quick", "--end", "FE", "--cwru", str(cwru), "--work", str(tmp_path / "work"),
                            "--jobs", "1", "--json", str(out_json), "--model", str(model)])
    assert lines[-2].startswith("fan_end_sim2real_macro_accuracy=")
    assert lines[-1].startswith("fan_end_real2real_macro_accuracy=")
    res = json.loads(out_json.read_text())
    recs = res["sim2real"]["per_record"]
    assert sorted(r["file"] for r in recs) == sorted(p.name for p in cwru.iterdir() if not p.name.endswith("DE12.npz"))
    assert {r["channel"] for r in recs} == {"FE"} and {r["bearing"] for r in recs} == {"cwru-6203-2rs"}
    assert {round(r["speed_rpm"]) for r in recs} == {1797, 1772, 1750} and "1750/ball" in res["tables"]
    ckpt, _ = load_checkpoint(model)
    assert [b["preset"] for b in ckpt["training_domain"]["bearings"]] == ["cwru-6203-2rs"], ckpt["training_domain"]
    # no fan-end fault records: one line, exit 1 (the drive-end folder of the fixture minus its FE files)
    for p in cwru.glob("*_FE.npz"):
        p.unlink()
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "sim2real_cwru.py"), "--end", "FE", "--cwru",
                          str(cwru)], capture_output=True, text=True)
    assert res.returncode != 0 and res.stderr.strip().splitlines()[-1].endswith(
        "no CWRU fan-end fault records at 12 kHz (RPM_FAULT_SIZE_FE.npz, or the .mat files of the 12k fan-end table)")
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "sim2real_cwru.py"), "--end", "FE", "--tune"],
                         capture_output=True, text=True)
    assert res.returncode != 0 and "--tune --end FE" in res.stderr
