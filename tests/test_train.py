"""The classifier: the one training loop on a toy shard (plain recipe), the training options, the model file
(schema, training domain, damaged files), evaluation on real CWRU records."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from generator.cli import main
from generator.errors import ConfigError
from generator.ml import CLASSES, transforms as T
from generator.ml.evaluate import by_speed, format_by_speed, metrics
from generator.ml.options import FIELDS, RECIPES, TrainConfig, resolve
from generator.ml.train import (MODEL_FORMAT_VERSION, GridWindows, fit, load_checkpoint, outside_training_domain,
                                save_checkpoint, train)

import fixtures as toy

from test_cwru import write_mat  # the real-records fixture cwru_dir is in tests/conftest.py

JSON_KEYS = {"accuracy", "macro_accuracy", "record_accuracy", "per_class", "classes", "confusion", "per_record",
             "by_speed", "calibration", "risk_coverage"}


@pytest.fixture(scope="module")
def shard(tmp_path_factory) -> Path:
    return toy.write_toy_corpus(tmp_path_factory.mktemp("toy"), n_per_class=2, length=12000)


@pytest.fixture(scope="module")
def model(shard, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("model") / "model.pt"
    assert main(["train", "--recipe", "plain", "--data", str(shard), "--out", str(out), "--epochs", "1", "--quiet",
                 "--val-fraction", "0.3", "--batch-size", "16"]) == 0
    return out


def _plain(**kw) -> TrainConfig:
    return TrainConfig.preset("plain", **kw)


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
    assert ckpt["format_version"] == MODEL_FORMAT_VERSION == 2 and ckpt["recipe"] == "plain"
    assert TrainConfig.from_dict(ckpt["train_config"]) == _plain(epochs=1, val_fraction=0.3, batch_size=16,
                                                                 channels=["y"])
    assert ckpt["split"]["train_records"] + ckpt["split"]["val_records"] == 8 and ckpt["split"]["val_records"] > 0
    assert len(ckpt["history"]) == 1 and "val_accuracy" in ckpt["history"][0]
    assert net(torch.zeros(3, 1, 2048)).shape == (3, 4)
    torch.load(model, weights_only=True)  # plain types only


@pytest.mark.slow
def test_training_is_deterministic_from_the_seed(shard, tmp_path):
    cfg = dict(epochs=2, batch_size=16, val_fraction=0.0)
    quiet = lambda m: None  # noqa: E731
    state = torch.random.get_rng_state()
    a = train([shard], tmp_path / "a.pt", _plain(seed=3, **cfg), progress=False, log=quiet)
    assert torch.equal(torch.random.get_rng_state(), state)  # the caller's RNG is left alone
    b = train([shard], tmp_path / "b.pt", _plain(seed=3, **cfg), progress=False, log=quiet)
    c = train([shard], tmp_path / "c.pt", _plain(seed=4, **cfg), progress=False, log=quiet)
    assert a["config_sha256"] == b["config_sha256"] != c["config_sha256"]
    for k in a["state_dict"]:
        assert torch.equal(a["state_dict"][k], b["state_dict"][k]), k
    assert any(not torch.equal(a["state_dict"][k], c["state_dict"][k]) for k in a["state_dict"])
    # regression: worker processes (persistent, so one DataLoader iterator for all epochs) once
    # changed the dropout stream from the second epoch on
    d = train([shard], tmp_path / "d.pt", _plain(seed=3, num_workers=2, **cfg), progress=False, log=quiet)
    assert d["config_sha256"] == a["config_sha256"]
    for k in a["state_dict"]:
        assert torch.equal(a["state_dict"][k], d["state_dict"][k]), k
    # same config and seed, whatever the workers and the file's name: the same bytes
    assert (tmp_path / "a.pt").read_bytes() == (tmp_path / "b.pt").read_bytes() == (tmp_path / "d.pt").read_bytes()


def _reference_loop(ds, idx, cfg: TrainConfig, arch: dict, weights, seed: int, reseed=None):
    """The textbook loop, written out: seed, model, AdamW, seeded shuffled batches, one-cycle schedule."""
    from generator.ml.loader import make_loader
    from generator.ml.model import build_model

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        net = build_model(arch)
        opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        loader = make_loader(ds, idx, batch_size=cfg.batch_size, shuffle=True, seed=seed)
        sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=cfg.epochs * len(loader))
        loss_fn = torch.nn.CrossEntropyLoss(weight=weights)
        for epoch in range(cfg.epochs):
            if reseed is not None:
                torch.manual_seed(reseed(epoch))
            net.train()
            for batch in loader:
                loss = loss_fn(net(batch["x"]), batch["y"])
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                sched.step()
    return net.state_dict()


@pytest.mark.slow
def test_the_loop_is_the_textbook_loop_and_ensemble_members_train_independently(shard):
    """One model through :func:`fit` = the loop written out; an ensemble's members (trained in turn within each
    epoch) = each member trained alone from its documented seeds (seed * 1000 + j, dropout reseeded per epoch)."""
    from generator.ml.dataset import WindowDataset
    from generator.ml.model import arch_for
    from generator.ml.train import class_weight_tensor

    ds = WindowDataset([shard], window=2048, channels=["y"], transform="normalize")
    idx = np.arange(len(ds))
    arch = dict(arch_for(1, 4, 2048), coord=False)
    weights = class_weight_tensor(ds.targets(idx), 4, "balanced")
    quiet = lambda m: None  # noqa: E731
    one = _plain(epochs=2, batch_size=16, seed=5)
    net, _ = fit(GridWindows(ds, idx, one), one, arch, weights, progress=False, log=quiet)
    ref = _reference_loop(ds, idx, one, arch, weights, 5)
    assert net.state_dict().keys() == ref.keys()
    for k in ref:
        assert torch.equal(net.state_dict()[k], ref[k]), k
    three = _plain(epochs=2, batch_size=16, seed=5, members=3)
    ens, _ = fit(GridWindows(ds, idx, three), three, arch, weights, progress=False, log=quiet)
    assert ens.arch["name"] == "ensemble" and len(ens.members) == 3
    for j, member in enumerate(ens.members):
        s = 5 * 1000 + j
        ref = _reference_loop(ds, idx, three, arch, weights, s, reseed=lambda e, s=s: s + 7919 * (e + 1))
        for k in ref:
            assert torch.equal(member.state_dict()[k], ref[k]), (j, k)
    ds.close()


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
    assert r["by_speed"]["all/macro"]["window_recall"] == pytest.approx(r["macro_accuracy"])
    assert main(["evaluate", "--model", str(model), "--cwru", str(cwru_subset), "--by-speed"]) == 0
    out = capsys.readouterr().out
    assert "per speed and class" in out and "  1797 normal" in out and "   all macro" in out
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
    assert main(["train", "--recipe", "plain", "--data", str(shard), "--out", str(out), "--epochs", "1", "--quiet",
                 "--transform", "order,normalize", "--val-fraction", "0"]) == 0
    ckpt, _ = load_checkpoint(out)
    assert ckpt["input_length"] == 512 and ckpt["transform"][0]["name"] == "order"
    assert main(["evaluate", "--model", str(out), "--cwru", str(cwru_subset), "--records", "97", "170"]) == 0
    assert "records: 2, windows: 88" in capsys.readouterr().out


def test_evaluate_cwru_records_take_ranges_and_name_what_is_not_there(model, cwru_subset, tmp_path, capsys):
    """--records takes numbers and ranges as `faultgen cwru index` does; a number the registry does not know, or
    whose file the folder lacks, is named (an error when none is there, else a warning)."""
    ev = ["evaluate", "--model", str(model), "--cwru", str(cwru_subset), "--records"]
    _one_line_error(capsys, main(ev + ["9999"]), "--records 9999: not in the CWRU registry")
    _one_line_error(capsys, main(ev + ["109", "110"]), f"{cwru_subset}: no file of CWRU records 109, 110")
    assert main(ev + ["169-171", "130"]) == 0
    captured = capsys.readouterr()
    assert "records: 2," in captured.out
    assert f"faultgen: warning: {cwru_subset}: no file of CWRU records 169, 171, left out" in captured.err
    idx = tmp_path / "index.csv"
    assert main(["cwru", "index", str(cwru_subset), "--out", str(idx)]) == 0
    capsys.readouterr()
    ev_idx = ["evaluate", "--model", str(model), "--index", str(idx), "--records"]
    assert main(ev_idx + ["169-171", "130"]) == 0  # the index of the same folder: the same two records
    assert "records: 2," in capsys.readouterr().out
    assert main(ev_idx + ["130,"]) == 0 and "records: 1," in capsys.readouterr().out  # one parser: a trailing comma
    assert main(ev_idx + ["all"]) == 0  # and "all", as for --cwru
    all_rows = capsys.readouterr().out
    assert main(ev_idx[:-1]) == 0 and capsys.readouterr().out == all_rows
    _one_line_error(capsys, main(ev_idx + ["97-x"]), "--records 97-x: not a record number or range")
    _one_line_error(capsys, main(ev_idx + ["171-169"]), f"{idx}: no records with those record numbers")


def test_by_speed_counts_windows_and_votes_per_speed_and_class():
    """Hand-counted: at 1797 rpm a normal record (10 of 10 windows right) and two ball records (3 of 4 right:
    correct; 1 of 4: wrong); at 1750 rpm one ball record (2 of 4, called wrong).  The table's speed is the
    nominal one where the index has it (1796.8 rpm -> 1797)."""
    recs = [{"class": "normal", "windows": 10, "window_accuracy": 1.0, "correct": True, "speed_rpm": 1796.8,
             "speed_rpm_nominal": 1797.0},
            {"class": "ball", "windows": 4, "window_accuracy": 0.75, "correct": True, "speed_rpm": 1797.0},
            {"class": "ball", "windows": 4, "window_accuracy": 0.25, "correct": False, "speed_rpm": 1797.0},
            {"class": "ball", "windows": 4, "window_accuracy": 0.5, "correct": False, "speed_rpm": 1750.0}]
    tab = by_speed({"classes": list(CLASSES), "per_record": recs})
    assert list(tab) == ["1797/normal", "1797/ball", "1797/macro", "1750/ball", "1750/macro", "all/normal", "all/ball",
                         "all/macro"]
    assert tab["1797/ball"] == {"records": 2, "windows": 8, "window_recall": 0.5, "record_recall": 0.5}
    assert tab["1797/macro"] == {"window_recall": 0.75, "record_recall": 0.75}
    assert tab["1750/macro"] == {"window_recall": 0.5, "record_recall": 0.0}
    assert tab["all/ball"] == {"records": 3, "windows": 12, "window_recall": 0.5, "record_recall": pytest.approx(1 / 3)}
    text = format_by_speed(tab)
    import re

    assert re.search(r"^ +1797 ball +2 +8 +0\.500 +1/2 *$", text, re.M), text
    assert re.search(r"^ +all macro +0\.750 +0\.667$", text, re.M), text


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
    tr = ["train", "--recipe", "plain", "--out", str(tmp_path / "m.pt"), "--quiet", "--data"]
    _one_line_error(capsys, main(tr + [str(tmp_path / "nowhere")]), "no such file or folder")
    _one_line_error(capsys, main(tr + [str(shard), "--transform", "wavelet"]), "transform 'wavelet': unknown")
    _one_line_error(capsys, main(tr + [str(shard), "--channel", "z"]), "no channel 'z'")
    _one_line_error(capsys, main(tr + [str(shard), "--epochs", "0"]), "--epochs 0: must be an integer >= 1")
    _one_line_error(capsys, main(tr + [str(shard), "--window", "50000"]),
                    "records of 12000 samples are shorter than the 50000-sample window")
    assert not (tmp_path / "m.pt").exists()
    with pytest.raises(ConfigError):
        TrainConfig(val_fraction=1.0).check()


# --- the training options ------------------------------------------------------------------------------
def test_recipes_are_presets_of_one_config():
    assert TrainConfig() == TrainConfig.preset("sim2real")  # the default recipe is the field defaults
    s, p = TrainConfig.preset("sim2real"), TrainConfig.preset("plain")
    assert (s.windows, s.members, s.coord, s.augment_kind, s.window, s.epochs) == ("random", 6, True, "sim2real", 4096, 12)
    assert s.transform == [T.BandEnvelopeOrder().spec()] and s.val_fraction == 0.0
    assert (p.windows, p.members, p.coord, p.augment_kind, p.window, p.epochs) == ("grid", 1, False, "none", 2048, 10)
    assert p.transform == "normalize" and p.val_fraction == 0.2
    assert set(RECIPES) == {"sim2real", "plain"}
    # every option is declared, and round-trips through the model file's dict
    for key, f in FIELDS.items():
        assert f.metadata["help"] and f.metadata["kind"] in ("int", "float", "bool", "str", "strs", "pair", "transform")
    assert set(s.group("augment")) == {k.split(".", 1)[1] for k in FIELDS if k.startswith("augment.")}
    assert TrainConfig.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    assert "num_workers" not in s.identity() and "augment.gain" in s.identity()


def test_toml_table_then_set_then_flags(tmp_path):
    f = tmp_path / "train.toml"
    f.write_text('[train]\nrecipe = "plain"\nepochs = 3\nlr = 0.002\nchannels = ["x"]\n'
                 '[train.augment]\npolarity = 0.25\ngain = [1.0, 4.0]\n[other]\nignored = 1\n')
    cfg = resolve(None, f)
    assert (cfg.recipe, cfg.epochs, cfg.lr, cfg.channels, cfg.window) == ("plain", 3, 0.002, ["x"], 2048)
    assert cfg.augment_polarity == 0.25 and cfg.augment_gain == (1.0, 4.0)
    cfg = resolve(None, f, ["epochs=5", "augment.polarity=0.5"], {"epochs": (7, "--epochs 7")})
    assert cfg.epochs == 7 and cfg.augment_polarity == 0.5  # flags over --set over the file
    f.write_text(f.read_text().replace('channels = ["x"]\n', ""))
    cfg = resolve("sim2real", f)  # --recipe over the file's recipe; the file's values still apply
    assert cfg.recipe == "sim2real" and cfg.members == 6 and cfg.epochs == 3 and cfg.window == 4096


@pytest.mark.parametrize("text, expected", [
    ("[train]\nepochs = 0\n", "train.toml: train.epochs = 0: must be an integer >= 1"),
    ("[train]\nlr = -1\n", "train.toml: train.lr = -1: must be a number > 0 and <= 3.40282e+38"),
    ("[train]\nepoch = 3\n", "train.toml: train.epoch = 3: unknown training option (did you mean 'epochs'?)"),
    ("[train]\nwindows = \"sliding\"\n", "train.windows = 'sliding': must be one of 'grid', 'random'"),
    ("[train]\nrecipe = \"fancy\"\n", "train.recipe = 'fancy': must be one of 'sim2real', 'plain'"),
    ("[train.augment]\npolarity = 2.0\n", "train.augment.polarity = 2.0: must be a number >= 0 and <= 1"),
    ("[train]\nval_fraction = 1.0\n", "train.val_fraction = 1.0: must be a number >= 0 and < 1"),
    ("[train]\ncoord = 1\n", "train.coord = 1: must be true or false"),
    ("[train]\ntransform = \"wavelet\"\n", "train.transform = 'wavelet': must be a transform chain or a list of transform specs (transform 'wavelet': unknown"),
    ("[sweep]\n", "train.toml: no [train] table"),
    ("[train\n", "train.toml: invalid TOML"),
])
def test_bad_training_options_name_the_option_in_one_line(tmp_path, shard, capsys, text, expected):
    (tmp_path / "train.toml").write_text(text)
    rc = main(["train", "--data", str(shard), "--out", str(tmp_path / "m.pt"), "--config", str(tmp_path / "train.toml")])
    _one_line_error(capsys, rc, expected)
    assert not (tmp_path / "m.pt").exists()


def test_bad_flags_and_sets_are_one_line_errors(tmp_path, shard, capsys):
    tr = ["train", "--data", str(shard), "--out", str(tmp_path / "m.pt"), "--quiet"]
    _one_line_error(capsys, main(tr + ["--lr", "0"]), "--lr 0.0: must be a number > 0 and <= 3.40282e+38")
    _one_line_error(capsys, main(tr + ["--members", "0"]), "--members 0: must be an integer >= 1")
    _one_line_error(capsys, main(tr + ["--set", "augment.gain=[3]"]),
                    "--set augment.gain=[3]: must be two numbers [low, high], each > 0")
    _one_line_error(capsys, main(tr + ["--set", "augment.gain=[5, 1]"]), "augment.gain = [5.0, 1.0]: must be [low, high] with low <= high")
    _one_line_error(capsys, main(tr + ["--set", "augment.gain=[0, 1]"]), "--set augment.gain=[0, 1]: must be two numbers [low, high], each > 0")
    _one_line_error(capsys, main(tr + ["--set", "augment.polarty=0.3"]), "--set augment.polarty=0.3: unknown training "
                    "option (did you mean 'augment.polarity'?)")
    _one_line_error(capsys, main(tr + ["--set", "augment.kind=physics"]), "--set augment.kind=physics: must be one of 'sim2real', 'none'")
    _one_line_error(capsys, main(tr + ["--set", "epochs"]), "--set 'epochs': expected KEY=VALUE")
    assert not (tmp_path / "m.pt").exists()


# --- the model file -------------------------------------------------------------------------------------
def test_model_file_records_its_training_domain(shard, tmp_path):
    from generator.bearing import PRESETS

    ckpt = train([shard], None, _plain(epochs=1, val_fraction=0.0), progress=False, log=lambda m: None)
    dom = ckpt["training_domain"]
    assert dom["records"] == 8 and dom["speed_rpm"] == [1750.0, 1797.0]  # the toy shard's two speeds
    b = PRESETS["cwru-6205-2rs"]
    assert dom["bearings"] == [{"preset": "cwru-6205-2rs", "n_balls": 9, "ball_diameter_mm": 7.94,
                                "pitch_diameter_mm": 39.04, "contact_angle_deg": 0.0}]
    gamma = 7.94 / 39.04  # standard kinematics, written out: FTF = (1 - gamma) / 2, BPFO = N FTF, ...
    assert dom["fault_orders"]["ftf"] == pytest.approx([(1 - gamma) / 2] * 2, rel=1e-12)
    assert dom["fault_orders"]["bpfo"] == pytest.approx([9 * (1 - gamma) / 2] * 2, rel=1e-12)
    assert dom["fault_orders"]["bpfi"] == pytest.approx([9 * (1 + gamma) / 2] * 2, rel=1e-12)
    assert dom["fault_orders"]["bsf"] == pytest.approx([39.04 / (2 * 7.94) * (1 - gamma ** 2)] * 2, rel=1e-12)
    assert outside_training_domain(ckpt, 1772.0, b) == []
    assert outside_training_domain(ckpt, 1797.0 * 1.009, b) == []  # within the 1 % slack
    assert outside_training_domain(ckpt, 1500.0, b) == ["speed 1500 rpm is outside the training range 1750-1797 rpm"]
    far = outside_training_domain(ckpt, 1772.0, PRESETS["cwru-6203-2rs"])
    assert len(far) == 1 and far[0].startswith("bearing cwru-6203-2rs: fault orders FTF 0.382, BPFO 3.05")
    assert "(cwru-6205-2rs)" in far[0]
    import dataclasses

    custom = dataclasses.replace(b, n_balls=10)  # a bearing given by its dimensions keeps the preset's name
    far = outside_training_domain(ckpt, 1772.0, custom)
    assert len(far) == 1 and far[0].startswith("bearing 10 balls of 7.94 mm on a 39.04 mm pitch circle, contact "
                                               "angle 0 deg: fault orders"), far
    dom["bearings"][0]["n_balls"] = 10  # a model trained on that bearing: named by its dimensions too
    far = outside_training_domain(ckpt, 1772.0, PRESETS["cwru-6203-2rs"])
    assert far and far[0].endswith("(10 balls of 7.94 mm on a 39.04 mm pitch circle, contact angle 0 deg)"), far


def test_damaged_or_other_version_model_files_are_one_line_errors(model, cwru_subset, tmp_path, capsys):
    good = torch.load(model, weights_only=True)

    def refused(path, text):
        _one_line_error(capsys, main(["evaluate", "--model", str(path), "--cwru", str(cwru_subset)]), text)

    for version in (1, 3):
        f = tmp_path / f"v{version}.pt"
        torch.save(dict(good, format_version=version), f)
        refused(f, f"{f}: model file format version {version}, this faultgen reads version 2 only")
    data = model.read_bytes()
    for cut in (len(data) // 2, 100):
        f = tmp_path / f"cut{cut}.pt"
        f.write_bytes(data[:cut])
        refused(f, f"{f}: not a faultgen model file, or a truncated or damaged one")
    # a changed weight that torch.load cannot notice: the checksum does
    bad = dict(good, state_dict=dict(good["state_dict"]))
    name = next(k for k in bad["state_dict"] if k.endswith("weight"))
    bad["state_dict"][name] = bad["state_dict"][name].clone()
    bad["state_dict"][name].view(-1)[0] += 1.0
    f = tmp_path / "flipped.pt"
    torch.save(bad, f)
    refused(f, f"{f}: damaged faultgen model (its weights do not match their checksum)")
    f = tmp_path / "nokey.pt"
    torch.save({k: v for k, v in good.items() if k != "training_domain"}, f)
    refused(f, f"{f}: damaged faultgen model (no 'training_domain')")
    # every byte of the weights is covered: flipping one in the file is caught one way or the other
    ref = good["state_dict"][name].numpy().tobytes()
    at = data.find(ref[:64])
    assert at > 0
    f = tmp_path / "byte.pt"
    f.write_bytes(data[:at + 5] + bytes([data[at + 5] ^ 0x40]) + data[at + 6:])
    refused(f, f"{f}: ")
    save_checkpoint(tmp_path / "again.pt", good)  # the intact dict still loads
    load_checkpoint(tmp_path / "again.pt")


METADATA_FAULTS = [
    ("fs_hz", "abc", "fs_hz 'abc' is not a positive number"),
    ("fs_hz", 0, "fs_hz 0 is not a positive number"),
    ("fs_hz", float("inf"), "fs_hz inf is not a positive number"),
    ("window", 0, "window 0 is not a positive integer"),
    ("window", 1024.5, "window 1024.5 is not a positive integer"),
    ("classes", ["normal", "outer_race", "inner_race"],
     "classes ['normal', 'outer_race', 'inner_race']: 3 names, the network has 4 outputs"),
    ("classes", ["normal", "ball", "ball", "x"], "classes ['normal', 'ball', 'ball', 'x']: 'ball' is listed twice"),
    ("classes", [], "classes [] is not a non-empty list of class names"),
    ("channels", [], "channels [] is not a non-empty list of channel names"),
    ("channels", [7], "channels [7] is not a non-empty list of channel names"),
    ("channels", ["x", "y"], "channels ['x', 'y']: 2 names, the network reads 1 channels"),
    ("transform", 3, "transform 3 is not a transform spec"),
    ("transform", [{"name": "wavelet"}], "transform [{'name': 'wavelet'}] is not a transform spec"),
    ("transform", [{"name": "envelope", "max_hz": "abc"}],
     "transform [{'name': 'envelope', 'max_hz': 'abc'}] is not a transform spec (transform 'envelope': bad"),
    ("transform", [{"name": "envelope"}], "input_length 2048 does not match the transform's 171 values"),
    ("input_length", 7, "input_length 7 does not match the transform's 2048 values from a 2048-sample window"),
    ("train_config", "abc", "train_config 'abc' is not a table"),
]


@pytest.mark.parametrize("key,value,text", METADATA_FAULTS, ids=[f"{k}={v!r}" for k, v, _ in METADATA_FAULTS])
def test_model_metadata_the_checksum_does_not_cover_is_checked_naming_the_file_and_field(
        model, tmp_path, capsys, key, value, text):
    """The weights checksum leaves the metadata out: load_checkpoint checks what every user of a model file
    reads (evaluate, adapt, train --finetune all load through it) and names the file and the field."""
    good = torch.load(model, weights_only=True)
    assert good["window"] == 2048 and good["input_length"] == 2048
    f = tmp_path / "m.pt"
    torch.save(dict(good, **{key: value}), f)
    with pytest.raises(ConfigError) as exc:
        load_checkpoint(f)
    assert str(exc.value).startswith(f"{f}: {text}"), exc.value
    index = tmp_path / "index.csv"
    index.write_text("path,label,fs_hz,speed_rpm\nr.npy,normal,12000,1797\n")
    np.save(tmp_path / "r.npy", np.zeros(4096))
    _one_line_error(capsys, main(["evaluate", "--model", str(f), "--index", str(index)]), f"{f}: {text}")


def test_a_folder_as_model_file_says_so(tmp_path, capsys):
    _one_line_error(capsys, main(["evaluate", "--model", str(tmp_path), "--cwru", str(tmp_path)]),
                    f"{tmp_path}: is a folder, not a model file")
    with pytest.raises(ConfigError, match="is a folder, not a model file"):
        load_checkpoint(tmp_path)


def _corrupt_shard(path: Path, label: int | None = None, drop: str | None = None) -> None:
    import h5py

    with h5py.File(path, "r+") as f:
        if label is not None:
            labels = f["label"][()]
            labels[1] = label
            f["label"][...] = labels
        if drop is not None:
            del f[f"params/{drop}"]


def test_train_on_a_shard_with_a_label_outside_its_classes_is_one_line(tmp_path, capsys):
    d = toy.write_toy_corpus(tmp_path / "c", n_per_class=1, length=4096)
    _corrupt_shard(d / "shard-00000.h5", label=17)
    out = tmp_path / "m.pt"
    # --no-verify: past the manifest's sha256 (which refuses the changed shard first), to the label check itself
    _one_line_error(capsys, main(["train", "--recipe", "plain", "--data", str(d), "--out", str(out), "--quiet",
                                  "--window", "1024", "--epochs", "1", "--no-verify"]),
                    f"{d / 'shard-00000.h5'}: record 1: label 17 is not an index of the file's 5 classes")
    assert not out.exists()


def test_sim2real_training_on_a_shard_without_speed_names_it(tmp_path, capsys):
    d = toy.write_toy_corpus(tmp_path / "c", n_per_class=1, length=4096)
    _corrupt_shard(d / "shard-00000.h5", drop="speed_rpm")
    out = tmp_path / "m.pt"
    _one_line_error(capsys, main(["train", "--recipe", "sim2real", "--data", str(d), "--out", str(out), "--quiet",
                                  "--channel", "y", "--window", "1024", "--epochs", "1", "--members", "1",
                                  "--no-verify"]),
                    f"{d / 'shard-00000.h5'}: no speed_rpm column; the order-spectrum transform (envorder) needs")
    assert not out.exists()


def test_train_help_lists_every_option_with_both_recipes_defaults(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["train", "--help"])
    assert exc.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "--epochs EPOCHS passes over the training windows (default: sim2real 12, plain 10)" in out
    assert "20 % validation" in out and "--set KEY=VALUE" in out and "--coord, --no-coord" in out


def test_a_diverging_training_is_one_line_and_writes_no_model(shard, tmp_path, capsys):
    """--lr 1e30 drove the loss to NaN and wrote a model of NaN weights (exit 0; evaluate then called every
    window normal); --lr 1e300 ended in a torch overflow traceback.  Now: one line naming the options, exit 1,
    no model file; a rate beyond float32 (what the optimiser steps in) is refused as a bad value."""
    out = tmp_path / "m.pt"
    base = ["train", "--recipe", "plain", "--data", str(shard), "--out", str(out), "--epochs", "2", "--quiet",
            "--val-fraction", "0", "--batch-size", "16"]
    assert main(base + ["--lr", "1e30"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("faultgen: error: training diverged: ") and \
        err.endswith("(--lr 1e+30, --weight-decay 0.0001: lower them); no model written\n"), err
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))
    assert main(base + ["--lr", "1e300"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "1e+300" in err and "3.40282e+38" in err, err


def test_the_same_records_given_twice_are_refused(shard, tmp_path, capsys):
    """`--data C --data C` (or a corpus and one of its shards) put each record on both sides of the
    validation split ('validating on 4 records' of 4) without a word: refused in one line."""
    first = sorted(shard.glob("shard-*.h5"))[0]
    for data in ([shard, shard], [shard, first]):
        args = ["train", "--recipe", "plain", "--out", str(tmp_path / "m.pt"), "--epochs", "1", "--quiet"]
        for d in data:
            args += ["--data", str(d)]
        _one_line_error(capsys, main(args), f"{first}: given twice (")
        assert not (tmp_path / "m.pt").exists()


def test_the_model_records_the_corpus_it_was_trained_on_not_the_folder_after(shard, tmp_path):
    """Provenance is the snapshot trained on: a manifest rewritten while the training ran (a sweep in the same
    folder) does not change the model file's data.manifest_sha256, shard list or config_sha256."""
    import shutil

    from generator.io.hashing import file_sha256
    from generator.ml.train import Corpus

    c = tmp_path / "c"
    shutil.copytree(shard, c)
    sha = file_sha256(c / "manifest.json")
    corpus = Corpus(c)
    reference = train(Corpus(c), None, _plain(epochs=1), progress=False, log=lambda s: None)
    toy.write_manifest(c, [c / "shard-00000.h5"], complete=False, records_planned=99)  # rewritten after the open
    ckpt = train(corpus, None, _plain(epochs=1), progress=False, log=lambda s: None)
    assert ckpt["data"] == [{"path": str(c), "shards": ["shard-00000.h5"], "manifest_sha256": sha}]
    assert ckpt["config_sha256"] == reference["config_sha256"]


def test_training_shows_one_progress_bar_for_the_whole_training(shard, monkeypatch):
    """One bar over every member and epoch (with its estimate), not one per member and epoch."""
    import tqdm

    bars = []
    real = tqdm.tqdm

    class Counting(real):
        def __init__(self, *args, **kwargs):
            bars.append(kwargs.get("total"))
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(tqdm, "tqdm", Counting)
    cfg = _plain(epochs=3, members=2, batch_size=16)
    ckpt = train(shard, None, cfg, progress=True, log=lambda s: None)
    steps = -(-ckpt["split"]["train_windows"] // 16)
    assert bars == [3 * 2 * steps]
