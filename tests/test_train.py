"""The baseline classifier: training on a toy shard, the model file, evaluation on real CWRU records."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from generator.cli import main
from generator.errors import ConfigError
from generator.ml import CLASSES, toy
from generator.ml.evaluate import metrics
from generator.ml.train import TrainConfig, load_checkpoint, train_on_corpora

from test_cwru import write_mat  # the real-records fixture cwru_dir is in tests/conftest.py

JSON_KEYS = {"accuracy", "macro_accuracy", "record_accuracy", "per_class", "classes", "confusion", "per_record"}


@pytest.fixture(scope="module")
def shard(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("toy")
    f = toy.write_toy_shard(d / "shard-00000.h5", n_per_class=2, length=12000)
    toy.write_manifest(d, [f])
    return d


@pytest.fixture(scope="module")
def model(shard, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("model") / "model.pt"
    assert main(["train", "--data", str(shard), "--out", str(out), "--epochs", "1", "--quiet",
                 "--val-fraction", "0.3", "--batch-size", "16"]) == 0
    return out


@pytest.fixture()
def cwru_subset(tmp_path, cwru_dir) -> Path:
    """Two real records (the 48 kHz normal baseline, one 12 kHz inner-race record) and a .mat fixture."""
    d = tmp_path / "cwru"
    d.mkdir()
    for name in ("1797_Normal.npz", "1772_IR_14_DE12.npz"):
        (d / name).symlink_to(cwru_dir / name)
    write_mat(d / "130.mat", 130, n=30000)
    return d


def test_model_file_carries_what_applying_it_needs(model):
    ckpt, net = load_checkpoint(model)
    assert ckpt["format"] == "faultgen-model" and ckpt["classes"] == list(CLASSES)
    assert ckpt["window"] == 2048 and ckpt["fs_hz"] == 12000.0 and ckpt["channels"] == ["y"]
    assert ckpt["transform"] == [{"name": "normalize", "eps": 1e-8}] and ckpt["input_length"] == 2048
    assert ckpt["bearing"]["presets"] == ["cwru-6205-2rs"]
    assert ckpt["bearing"]["geometry"]["cwru-6205-2rs"]["n_balls"] == 9
    assert len(ckpt["config_sha256"]) == 64 and ckpt["train_config"]["epochs"] == 1
    assert ckpt["split"]["train_records"] + ckpt["split"]["val_records"] == 8 and ckpt["split"]["val_records"] > 0
    assert len(ckpt["history"]) == 1 and "val_accuracy" in ckpt["history"][0]
    assert net(torch.zeros(3, 1, 2048)).shape == (3, 4)
    torch.load(model, weights_only=True)  # plain types only


def test_training_is_deterministic_from_the_seed(shard, tmp_path):
    cfg = dict(epochs=2, batch_size=16, val_fraction=0.0)
    state = torch.random.get_rng_state()
    a = train_on_corpora([shard], tmp_path / "a.pt", TrainConfig(seed=3, **cfg), progress=False, log=lambda m: None)
    assert torch.equal(torch.random.get_rng_state(), state)  # the caller's RNG is left alone
    b = train_on_corpora([shard], tmp_path / "b.pt", TrainConfig(seed=3, **cfg), progress=False, log=lambda m: None)
    c = train_on_corpora([shard], tmp_path / "c.pt", TrainConfig(seed=4, **cfg), progress=False, log=lambda m: None)
    assert a["config_sha256"] == b["config_sha256"] != c["config_sha256"]
    for k in a["state_dict"]:
        assert torch.equal(a["state_dict"][k], b["state_dict"][k]), k
    assert any(not torch.equal(a["state_dict"][k], c["state_dict"][k]) for k in a["state_dict"])
    # regression: worker processes (persistent, so one DataLoader iterator for all epochs) once
    # changed the dropout stream from the second epoch on
    d = train_on_corpora([shard], tmp_path / "d.pt", TrainConfig(seed=3, num_workers=2, **cfg), progress=False,
                         log=lambda m: None)
    assert d["config_sha256"] == a["config_sha256"]
    for k in a["state_dict"]:
        assert torch.equal(a["state_dict"][k], d["state_dict"][k]), k


def test_evaluate_on_real_records_and_a_mat_fixture(model, cwru_subset, tmp_path, capsys):
    js, png = tmp_path / "r.json", tmp_path / "c.png"
    assert main(["evaluate", "--model", str(model), "--cwru", str(cwru_subset), "--json", str(js),
                 "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "records: 3, windows: 102" in out and "confusion matrix" in out
    r = json.loads(js.read_text())
    assert set(r) == JSON_KEYS and r["classes"] == list(CLASSES)
    conf = np.array(r["confusion"])
    windows = {"1797_Normal.npz": 60985 // 2048, "1772_IR_14_DE12.npz": 121846 // 2048, "130.mat": 30000 // 2048}
    assert conf.shape == (4, 4) and conf.sum() == sum(windows.values()) == 102
    assert {p["file"]: p["windows"] for p in r["per_record"]} == windows
    assert [p["record"] for p in r["per_record"]] == [97, 130, 170]
    assert conf.sum(1).tolist() == [r["per_class"][c]["windows"] for c in CLASSES] == [29, 14, 59, 0]
    assert r["accuracy"] == pytest.approx(np.trace(conf) / conf.sum())
    recall = [conf[i, i] / conf[i].sum() for i in range(3)]
    assert r["macro_accuracy"] == pytest.approx(np.mean(recall))  # ball has no windows: left out
    assert r["per_class"]["ball"]["recall"] is None and r["per_class"]["ball"]["records"] == 0
    assert r["record_accuracy"] == pytest.approx(np.mean([p["correct"] for p in r["per_record"]]))
    for p in r["per_record"]:
        assert sum(p["votes"].values()) == p["windows"]
        assert p["predicted"] == max(p["votes"], key=p["votes"].get) or p["votes"][p["predicted"]] == max(
            p["votes"].values())
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the fan-end channel of the same records
    assert main(["evaluate", "--model", str(model), "--cwru", str(cwru_subset), "--channel", "fe",
                 "--json", str(js)]) == 0
    assert json.loads(js.read_text())["per_record"][0]["channel"] == "FE"


def test_spectral_model_applies_to_cwru(shard, cwru_subset, tmp_path, capsys):
    out = tmp_path / "order.pt"
    assert main(["train", "--data", str(shard), "--out", str(out), "--epochs", "1", "--quiet",
                 "--transform", "order,normalize", "--val-fraction", "0"]) == 0
    ckpt, _ = load_checkpoint(out)
    assert ckpt["input_length"] == 512 and ckpt["transform"][0]["name"] == "order"
    assert main(["evaluate", "--model", str(out), "--cwru", str(cwru_subset), "--records", "97", "170"]) == 0
    assert "records: 2, windows: 88" in capsys.readouterr().out


def test_metrics_majority_vote_and_ties():
    classes = ("a", "b", "c")
    y = np.array([0, 0, 0, 1, 1, 1, 1])
    rec = np.array([0, 0, 0, 1, 1, 1, 1])
    p = np.array([[.9, .1, 0], [.2, .8, 0], [.6, .4, 0],  # record 0: votes a, b, a -> a
                  [.1, .9, 0], [.6, .4, 0], [.1, .9, 0], [.9, .1, 0]])  # record 1: 2-2 tie, b has more mass
    m = metrics(y, p, rec, classes, {0: {"file": "r0"}, 1: {"file": "r1"}})
    assert m["confusion"] == [[2, 1, 0], [2, 2, 0], [0, 0, 0]]
    assert m["accuracy"] == pytest.approx(4 / 7) and m["macro_accuracy"] == pytest.approx((2 / 3 + 1 / 2) / 2)
    assert [r["predicted"] for r in m["per_record"]] == ["a", "b"] and m["record_accuracy"] == 1.0
    assert m["per_class"]["c"] == {"recall": None, "precision": None, "windows": 0, "records": 0,
                                   "record_recall": None}
    assert m["per_class"]["a"]["precision"] == pytest.approx(0.5)


def _one_line_error(capsys, rc, text):
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("faultgen: error: ") and text in err, err


def test_bad_inputs_are_one_line_errors(model, cwru_subset, shard, tmp_path, capsys):
    ev = ["evaluate", "--model", str(model), "--cwru"]
    _one_line_error(capsys, main(ev + [str(tmp_path / "nowhere")]), "CWRU folder not found")
    _one_line_error(capsys, main(ev + [str(cwru_subset), "--channel", "XY"]), "unknown CWRU channel")
    empty = tmp_path / "empty"
    empty.mkdir()
    _one_line_error(capsys, main(ev + [str(empty)]), "no CWRU records with a DE channel")
    text = tmp_path / "notes.pt"
    text.write_text("hello\n")
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, other)
    for bad in (text, other):
        _one_line_error(capsys, main(["evaluate", "--model", str(bad), "--cwru", str(cwru_subset)]),
                        "not a faultgen model")
    _one_line_error(capsys, main(["evaluate", "--model", str(tmp_path / "none.pt")]), "model file not found")
    tr = ["train", "--out", str(tmp_path / "m.pt"), "--quiet", "--data"]
    _one_line_error(capsys, main(tr + [str(tmp_path / "nowhere")]), "no such file or folder")
    _one_line_error(capsys, main(tr + [str(shard), "--transform", "wavelet"]), "transform 'wavelet': unknown")
    _one_line_error(capsys, main(tr + [str(shard), "--channel", "z"]), "no channel 'z'")
    _one_line_error(capsys, main(tr + [str(shard), "--epochs", "0"]), "--epochs 0: must be at least 1")
    _one_line_error(capsys, main(tr + [str(shard), "--window", "50000"]), "no training windows")
    assert not (tmp_path / "m.pt").exists()
    with pytest.raises(ConfigError):
        TrainConfig(val_fraction=1.0).check()
