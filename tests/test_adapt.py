"""faultgen adapt (AdaBN, class-balanced self-training, Deep CORAL) and faultgen train --finetune, on toy data.

The model is a 2-member ensemble trained for two epochs on a toy corpus (envelope order spectra, so
it is small and fast); the target "rig" is toy records of another gain and seed, written as .npy
files with a record index.  Nothing here measures accuracy: each method is checked for what it does.
"""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

import fixtures as toy
from generator.cli import main
from generator.io.hashing import file_sha256
from generator.ml import CLASSES
from generator.ml.adapt import (UNLABELLED, AdaptConfig, adabn, adapt, batch_norms, cbst_select, choose_shots,
                                coral_loss, embedding, load_target, members, source_windows, target_index)
from generator.ml.train import Corpus, load_checkpoint
from generator.realdata.index import IndexRow, read_index

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """One torch thread: on a small shared machine two threads on these tiny batches run many times slower."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> Path:
    return toy.write_toy_corpus(tmp_path_factory.mktemp("corpus"), n_per_class=2, length=12000)


@pytest.fixture(scope="module")
def model(corpus, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("model") / "model.pt"
    assert main(["train", "--recipe", "plain", "--data", str(corpus), "--out", str(out), "--epochs", "2", "--quiet",
                 "--val-fraction", "0", "--batch-size", "16", "--members", "2", "--transform", "envorder"]) == 0
    return out


def write_rig(d: Path, seed: int = 11) -> Path:
    """Eight toy records (two per class, 1750 and 1797 rpm) at another gain, an index with labels, groups and a
    record column, and in the same folder the index with its labels and groups shuffled and one without them."""
    rng = np.random.default_rng(seed)
    d.mkdir(parents=True, exist_ok=True)
    rows = []
    for i, cls in enumerate(CLASSES * 2):
        rpm = (1750.0, 1797.0)[i // 4]
        np.save(d / f"r{i}_{cls}.npy", 3.0 * toy.toy_signal(cls, rpm, 12000, 12000.0, rng, snr=1.5))
        rows.append([f"r{i}_{cls}.npy", cls, "12000", f"{rpm:g}", f"g{i % 4}", str(i)])
    head = "path,label,fs_hz,speed_rpm,group,record"
    (d / "index.csv").write_text("\n".join([head] + [",".join(r) for r in rows]) + "\n")
    perm = np.random.default_rng(3).permutation(len(rows))
    shuffled = [[r[0], rows[p][1], r[2], r[3], rows[p][4], r[5]] for r, p in zip(rows, perm)]
    assert [r[1] for r in shuffled] != [r[1] for r in rows]
    (d / "shuffled.csv").write_text("\n".join([head] + [",".join(r) for r in shuffled]) + "\n")
    (d / "nolabel.csv").write_text("\n".join(["path,fs_hz,speed_rpm"] + [",".join(r[:1] + r[2:4]) for r in rows])
                                   + "\n")
    return d


@pytest.fixture()
def rig(tmp_path) -> Path:
    return write_rig(tmp_path / "rig")


def _one_line_error(capsys, rc, text):
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("faultgen: error: ") and text in err, err


def _adapt(model, index, out, *extra) -> int:
    return main(["adapt", "--model", str(model), "--index", str(index), "--out", str(out), "--quiet", *extra])


# --- the methods -----------------------------------------------------------------------------------------

def test_adabn_running_statistics_are_the_target_batch_statistics(model, rig):
    ckpt, net_all = load_checkpoint(model)
    target = load_target(target_index(rig / "index.csv"), ckpt)
    x = torch.from_numpy(target.x)
    for net in members(net_all):
        before = [bn.running_mean.clone() for bn in batch_norms(net)]
        adabn(net, target.x)
        # what every BN layer sees in a training-mode pass that normalises with batch statistics (the layers
        # before it too) but updates nothing: momentum 0 keeps the running statistics as they are
        seen = []
        hooks = [bn.register_forward_pre_hook(lambda m, i: seen.append(i[0].detach())) for bn in batch_norms(net)]
        saved = [bn.momentum for bn in batch_norms(net)]
        for bn in batch_norms(net):
            bn.momentum = 0.0
        net.train()
        for m in net.modules():
            if isinstance(m, torch.nn.Dropout):
                m.eval()
        with torch.no_grad():
            net(x)
        for h in hooks:
            h.remove()
        for bn, mo in zip(batch_norms(net), saved):
            bn.momentum = mo
        net.eval()
        assert len(seen) == len(batch_norms(net)) == 5
        for bn, inp, old in zip(batch_norms(net), seen, before):
            mean = inp.double().mean(dim=(0, 2))
            var = inp.double().var(dim=(0, 2), unbiased=True)
            np.testing.assert_allclose(bn.running_mean.double().numpy(), mean.numpy(), rtol=1e-4, atol=1e-6)
            np.testing.assert_allclose(bn.running_var.double().numpy(), var.numpy(), rtol=1e-4, atol=1e-6)
            assert not torch.allclose(bn.running_mean, old)  # the source's statistics are gone


def test_cbst_pseudo_labels_only_above_class_balanced_thresholds():
    rng = np.random.default_rng(0)
    k = 4
    # 20 records confidently outer race (0.90-0.99), 4 hesitantly inner race (0.50-0.65), none of the others
    conf = np.concatenate([np.linspace(0.90, 0.99, 20), np.linspace(0.50, 0.65, 4)])
    pred = np.array([1] * 20 + [2] * 4)
    prob = np.zeros((24, k))
    for i, (c, p) in enumerate(zip(conf, pred)):
        rest = rng.dirichlet(np.ones(k - 1)) * (1 - c)
        prob[i, [j for j in range(k) if j != p]] = rest
        prob[i, p] = c
    order = rng.permutation(24)
    prob, pred, conf = prob[order], pred[order], conf[order]
    for portion, n1, n2 in ((0.2, 4, 1), (0.5, 10, 2)):
        labels, lam = cbst_select(prob, portion)
        assert np.isinf(lam[0]) and np.isinf(lam[3])  # no record predicted normal or ball: none labelled so
        sel = labels >= 0
        assert (labels[sel] == pred[sel]).all()
        ratio = prob[np.arange(24), np.maximum(labels, 0)] / lam[np.maximum(labels, 0)]
        assert (ratio[sel] >= 1).all()
        assert ((prob / lam).max(1)[~sel] < 1).all()
        # class-balanced: the top `portion` of each predicted class, so the hesitant class gets its share
        assert (labels == 1).sum() == n1 and (labels == 2).sum() == n2
        top1 = np.sort(conf[pred == 1])[::-1][:n1]
        assert sorted(conf[labels == 1]) == sorted(top1)
        # a single global threshold at the same number of records would have labelled the confident class only
        assert (conf[np.argsort(-conf)[:n1 + n2]] >= 0.9).all()


def test_coral_loss_closed_form_and_alignment_lowers_it(model, rig, corpus):
    x = torch.randn(500, 6, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    cs = np.cov(x.numpy().T)
    assert float(coral_loss(x, 2 * x)) == pytest.approx(9 * (cs ** 2).sum() / (4 * 36), rel=1e-10)
    assert float(coral_loss(x, x + 5)) == pytest.approx(0.0, abs=1e-12)  # a shift is not a covariance change

    ckpt, _ = load_checkpoint(model)
    idx = target_index(rig / "index.csv")
    target = load_target(idx, ckpt)
    xs, _ = source_windows(ckpt, Corpus(corpus), 0, 5)

    def distance(net_all):
        with torch.no_grad():
            return np.mean([float(coral_loss(embedding(n, torch.from_numpy(xs))[1],
                                             embedding(n, torch.from_numpy(target.x))[1]))
                            for n in members(net_all)])

    def adapted(method, **kw):
        doc = adapt(model, idx, AdaptConfig(method=method, **kw), log=lambda m: None)
        return load_checkpoint_from(doc)

    d_adabn = distance(adapted("adabn"))
    d_coral = distance(adapted("coral", coral_lambda=50.0, coral_epochs=4, lr=1e-3))
    assert d_coral < 0.8 * d_adabn, (d_coral, d_adabn)


def load_checkpoint_from(doc):
    from generator.ml.train import model_from_checkpoint

    return model_from_checkpoint(doc)


# --- label blindness, provenance ----------------------------------------------------------------------------

@pytest.mark.parametrize("method", ["adabn", "cbst", "coral"])
def test_labels_are_never_read(model, rig, corpus, method):
    extra = ["--method", method, "--seed", "3"] + (["--data", str(corpus)] if method == "coral" else [])
    outs = []
    for name in ("index.csv", "shuffled.csv", "nolabel.csv"):
        out = rig / f"{name}.{method}.pt"
        assert _adapt(model, rig / name, out, *extra) == 0
        outs.append(out.read_bytes())
    assert outs[0] == outs[1] == outs[2]
    assert outs[0] != model.read_bytes()


def test_the_file_changes_with_the_signal_and_the_seed(model, rig):
    assert _adapt(model, rig / "index.csv", rig / "a.pt", "--method", "cbst") == 0
    assert _adapt(model, rig / "index.csv", rig / "b.pt", "--method", "cbst", "--seed", "1") == 0
    a, b = torch.load(rig / "a.pt", weights_only=True), torch.load(rig / "b.pt", weights_only=True)
    assert a["weights_sha256"] != b["weights_sha256"]
    x = np.load(rig / "r0_normal.npy")
    x[100] += 1.0
    np.save(rig / "r0_normal.npy", x)
    assert _adapt(model, rig / "index.csv", rig / "c.pt", "--method", "cbst") == 0
    c = torch.load(rig / "c.pt", weights_only=True)
    assert c["weights_sha256"] != a["weights_sha256"]
    ra, rc = a["adaptations"][-1]["records"], c["adaptations"][-1]["records"]
    assert ra[0]["sha256"] != rc[0]["sha256"] and [r["sha256"] for r in ra[1:]] == [r["sha256"] for r in rc[1:]]


def test_adapted_model_file_records_what_and_how_and_evaluates(model, rig, tmp_path, capsys):
    out = tmp_path / "adapted.pt"
    assert _adapt(model, rig / "index.csv", out, "--method", "cbst", "--seed", "2") == 0
    ckpt, _ = load_checkpoint(out)
    src, _ = load_checkpoint(model)
    entry = ckpt["adaptations"][-1]
    assert entry["method"] == "cbst" and "Zou" in entry["citation"] and entry["seed"] == 2
    assert entry["options"] == dataclasses.asdict(AdaptConfig(method="cbst", seed=2))
    assert entry["from"] == {"model_sha256": file_sha256(model), "config_sha256": src["config_sha256"]}
    assert ckpt["config_sha256"] != src["config_sha256"]
    names = sorted(p.name for p in rig.glob("*.npy"))
    assert sorted(r["path"] for r in entry["records"]) == names
    for r in entry["records"]:
        assert r["sha256"] == file_sha256(rig / r["path"]) and r["windows"] == 5 and r["fs_hz"] == 12000.0
        assert set(r) == {"path", "sha256", "fs_hz", "speed_rpm", "variable", "channel", "scale", "bearing",
                          "windows"}
    assert len(entry["history"]) == 3 and all("pseudo_labelled_records" in h for h in entry["history"])
    assert str(rig) not in json.dumps(entry) and str(tmp_path) not in json.dumps(entry)  # paths relative to the index
    # everything a model file carries is kept, so evaluate reads it as it reads any model file
    for key in ("classes", "window", "transform", "arch", "training_domain", "train_config", "data"):
        assert ckpt[key] == src[key]
    capsys.readouterr()
    js = tmp_path / "r.json"
    assert main(["evaluate", "--model", str(out), "--index", str(rig / "index.csv"), "--json", str(js)]) == 0
    assert json.loads(js.read_text())["classes"] == list(CLASSES)


def test_cwru_target_rows_lose_their_labels(cwru_dir, tmp_path):
    d = tmp_path / "cwru"
    d.mkdir()
    for name in ("1797_IR_7_DE12.npz", "1797_B_7_DE12.npz"):
        (d / name).symlink_to(cwru_dir / name)
    idx = target_index(cwru=d)
    assert len(idx.rows) == 2
    for r in idx.rows:
        assert r.label == UNLABELLED and r.group is None and dict(r.extra) == {}
        assert r.variable and r.channel == "DE" and r.bearing and r.fs_hz == 12000.0


def test_target_index_keeps_only_the_columns_it_reads(rig):
    idx = target_index(rig / "shuffled.csv")
    assert [r.path for r in idx.rows] == [r.path for r in target_index(rig / "index.csv").rows]
    assert all(r.label == UNLABELLED and r.group is None and dict(r.extra) == {} for r in idx.rows)
    assert idx.rows[2].where.startswith(f"{rig / 'shuffled.csv'} row 4 ")  # rows named as the file numbers them


def test_a_target_index_with_a_byte_order_mark_reads_as_without(rig):
    """Excel's "CSV UTF-8" puts a byte-order mark before the header: the label-stripping reader sees the
    header's names, not "\\ufeffpath"."""
    text = (rig / "index.csv").read_text()
    (rig / "bom.csv").write_text(text, encoding="utf-8-sig")
    assert (rig / "bom.csv").read_bytes()[:3] == b"\xef\xbb\xbf"
    plain, bom = target_index(rig / "index.csv"), target_index(rig / "bom.csv")
    assert [(r.path, r.label, r.speed_rpm) for r in bom.rows] == [(r.path, r.label, r.speed_rpm) for r in plain.rows]


# --- few labelled records ----------------------------------------------------------------------------------

def _row(path, label):
    return IndexRow(path=path, label=label, fs_hz=12000.0, speed_rpm=1797.0)


def test_shots_choose_k_records_per_class_by_seed_whatever_the_row_order():
    rows = [_row(f"{c}_{i}.npy", c) for c in CLASSES for i in range(4)] + [_row("z_ball.npy", "ball")]
    one = choose_shots(rows, CLASSES, 1, seed=0)
    assert sorted(r.label for r in one) == sorted(CLASSES)
    assert [r.path for r in choose_shots(rows[::-1], CLASSES, 1, seed=0)] == [r.path for r in one]
    assert [r.path for r in one] == sorted(r.path for r in one)
    picks = {tuple(r.path for r in choose_shots(rows, CLASSES, 2, seed=s)) for s in range(6)}
    assert len(picks) > 1  # the seed chooses
    assert all(len([r for r in choose_shots(rows, CLASSES, 2, seed=s) if r.label == "ball"]) == 2 for s in range(6))
    assert len(choose_shots(rows, CLASSES, None, seed=0)) == len(rows)
    assert len(choose_shots(rows, CLASSES, 10, seed=0)) == len(rows)  # fewer than K: all of that class


def test_finetune_is_deterministic_and_records_its_shots(model, rig, tmp_path, capsys):
    def tune(out, *extra):
        return main(["train", "--finetune", str(model), "--index", str(rig / "index.csv"), "--out", str(out),
                     "--shots", "1", "--epochs", "2", "--quiet", *extra])

    assert tune(tmp_path / "a.pt") == 0 and tune(tmp_path / "b.pt") == 0 and tune(tmp_path / "c.pt", "--seed", "1") == 0
    assert (tmp_path / "a.pt").read_bytes() == (tmp_path / "b.pt").read_bytes()
    ckpt, _ = load_checkpoint(tmp_path / "a.pt")
    src, _ = load_checkpoint(model)
    entry = ckpt["finetunes"][-1]
    assert sorted(r["label"] for r in entry["records"]) == sorted(CLASSES)
    assert all(r["sha256"] == file_sha256(rig / r["path"]) for r in entry["records"])
    assert entry["shots"] == 1 and entry["train_config"]["epochs"] == 2
    assert entry["train_config"]["lr"] == pytest.approx(src["train_config"]["lr"] / 10)
    assert entry["train_config"]["augment.kind"] == "none" and entry["train_config"]["members"] == 2
    assert ckpt["weights_sha256"] != src["weights_sha256"]
    c, _ = load_checkpoint(tmp_path / "c.pt")
    assert c["weights_sha256"] != ckpt["weights_sha256"]
    capsys.readouterr()
    assert main(["evaluate", "--model", str(tmp_path / "a.pt"), "--index", str(rig / "index.csv")]) == 0


def test_finetune_says_when_a_class_has_fewer_records_than_shots(model, rig, tmp_path, capsys):
    index = rig / "index.csv"
    counts = {c: sum(1 for r in read_index(index).rows if r.label == c) for c in CLASSES}
    capsys.readouterr()
    assert main(["train", "--finetune", str(model), "--index", str(index), "--out", str(tmp_path / "t.pt"),
                 "--shots", "99", "--epochs", "1", "--quiet"]) == 0
    err = capsys.readouterr().err
    listed = ", ".join(f"{c} ({counts[c]})" for c in CLASSES if counts[c])
    assert err == (f"faultgen: warning: {index}: fewer records than --shots 99 for {listed}: all of them are used "
                   "(the model file lists them)\n"), err
    assert len(load_checkpoint(tmp_path / "t.pt")[0]["finetunes"][-1]["records"]) == sum(counts.values())


def test_adapt_and_finetune_warn_as_evaluate_does(model, rig, tmp_path, capsys):
    """A record at half the model's rate is resampled up (one warning line, as `evaluate` prints it) when
    adapting and fine-tuning; a fine-tune whose index lacks some of the model's classes says which."""
    rng = np.random.default_rng(4)
    np.save(rig / "slow.npy", toy.toy_signal("inner_race", 1750.0, 12000, 6000.0, rng))
    (rig / "slow.csv").write_text("path,label,fs_hz,speed_rpm\nslow.npy,inner_race,6000,1750\n")
    note = ("faultgen: warning: the model runs at 12000 Hz: records at 6000 Hz are resampled up to it (they hold "
            "nothing above 3000 Hz)\n")
    capsys.readouterr()
    assert main(["evaluate", "--model", str(model), "--index", str(rig / "slow.csv")]) == 0
    assert capsys.readouterr().err == note
    assert _adapt(model, rig / "slow.csv", tmp_path / "a.pt", "--method", "adabn") == 0
    assert capsys.readouterr().err == note
    assert main(["train", "--finetune", str(model), "--index", str(rig / "slow.csv"), "--out", str(tmp_path / "f.pt"),
                 "--epochs", "1", "--quiet"]) == 0
    assert capsys.readouterr().err == (
        f"faultgen: warning: {rig / 'slow.csv'}: no record of normal, outer_race, ball: the fine-tune shows the model "
        "none of these classes (what it knows of them may fade)\n" + note)


def test_a_model_file_with_retired_training_options_still_adapts_and_fine_tunes(model, rig, tmp_path, capsys):
    """A model file of a version that imitated the machine at training time names the training-time physics options: they are left out
    (one warning line naming them), and the result is what the same model without them gives."""
    from generator.ml.options import RETIRED, TrainConfig

    ckpt = torch.load(model, map_location="cpu", weights_only=True)
    old = dict(ckpt, train_config={**ckpt["train_config"], "augment.mix_directions": True, "augment.weak": 0.5})
    old_path = tmp_path / "old.pt"
    torch.save(old, old_path)
    assert {"augment.mix_directions", "augment.weak"} <= RETIRED
    assert TrainConfig.from_dict(old["train_config"]) == TrainConfig.from_dict(ckpt["train_config"])
    for path, out in ((model, tmp_path / "new_tuned.pt"), (old_path, tmp_path / "old_tuned.pt")):
        assert main(["train", "--finetune", str(path), "--index", str(rig / "index.csv"), "--out", str(out),
                     "--shots", "1", "--epochs", "1", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert err.count("faultgen: warning:") == 1 and "augment.mix_directions, augment.weak" in err, err
    assert f"{old_path}: trained with augmentation options" in err
    a, _ = load_checkpoint(tmp_path / "new_tuned.pt")
    b, _ = load_checkpoint(tmp_path / "old_tuned.pt")
    assert a["weights_sha256"] == b["weights_sha256"]
    assert _adapt(old_path, rig / "index.csv", tmp_path / "adapted.pt", "--method", "adabn") == 0
    assert "trained with augmentation options" in capsys.readouterr().err


# --- faults ------------------------------------------------------------------------------------------------

def test_bad_inputs_are_one_line_errors(model, rig, tmp_path, capsys):
    out = tmp_path / "o.pt"
    _one_line_error(capsys, _adapt(model, tmp_path / "missing.csv", out), "missing.csv: index file not found")
    (tmp_path / "empty.csv").write_text("path,label,fs_hz,speed_rpm\n")
    _one_line_error(capsys, _adapt(model, tmp_path / "empty.csv", out), "empty.csv: no records")
    _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--method", "nope"),
                    "--method nope: must be one of 'adabn', 'cbst', 'coral'")
    (tmp_path / "nopath.csv").write_text("file,fs_hz,speed_rpm\nr0.npy,12000,1797\n")
    _one_line_error(capsys, _adapt(model, tmp_path / "nopath.csv", out), "no 'path' column")
    (tmp_path / "gone.csv").write_text("path,fs_hz,speed_rpm\nnot_there.npy,12000,1797\n")
    _one_line_error(capsys, _adapt(model, tmp_path / "gone.csv", out), "gone.csv row 2 (not_there.npy)")
    _one_line_error(capsys, _adapt(tmp_path / "no.pt", rig / "index.csv", out), "no.pt: model file not found")
    _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--method", "coral", "--data",
                                   str(tmp_path / "nocorpus")), "nocorpus: not found")
    _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--data", str(rig)), "only --method coral")
    _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--seed", "-1"), "--seed -1")
    tune = ["train", "--finetune", str(model), "--out", str(out), "--quiet"]
    _one_line_error(capsys, main(tune), "--finetune needs --index")
    _one_line_error(capsys, main(tune + ["--index", str(rig / "index.csv"), "--shots", "0"]), "--shots 0")
    (tmp_path / "crack.csv").write_text(f"path,label,fs_hz,speed_rpm\n{rig / 'r0_normal.npy'},crack,12000,1797\n")
    _one_line_error(capsys, main(tune + ["--index", str(tmp_path / "crack.csv")]), "class 'crack' is not one of")
    _one_line_error(capsys, main(tune + ["--index", str(rig / "index.csv"), "--recipe", "plain"]), "--recipe")
    _one_line_error(capsys, main(["train", "--out", str(out)]), "--data DIR is required")
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))


def test_coral_refuses_a_source_corpus_unlike_the_models(model, rig, tmp_path, capsys):
    """The source windows must be the model's input: a corpus at another rate, without the model's channel or
    with records shorter than its window is one line naming the shard."""
    out = tmp_path / "o.pt"
    ckpt, _ = load_checkpoint(model)
    cases = [(dict(fs_hz=24000.0), "source corpus at fs_hz 24000, the model's is 12000"),
             (dict(channels=("x", "z")), "source corpus has no channel 'y' (has x, z), the model reads y"),
             (dict(length=1500), f"source records of 1500 samples, shorter than the model's {ckpt['window']}-sample")]
    assert ckpt["channels"] == ["y"] and ckpt["fs_hz"] == 12000.0
    for i, (options, text) in enumerate(cases):
        d = toy.write_toy_corpus(tmp_path / f"c{i}", n_per_class=1, **{"length": 6000, **options})
        _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--method", "coral", "--data", str(d)),
                        f"{d / 'shard-00000.h5'}: {text}")
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))


def test_finetune_refuses_what_it_has_no_use_for_and_names_a_short_row(model, rig, tmp_path, capsys):
    """A fine-tune draws random windows from every given record: a validation split, grid windows, their stride
    or a grouping would be recorded but not done, so they are refused; a record shorter than one window names
    its index row as evaluate and adapt do."""
    out = tmp_path / "o.pt"
    tune = ["train", "--finetune", str(model), "--out", str(out), "--quiet", "--index", str(rig / "index.csv")]
    for extra in (["--val-fraction", "0.2"], ["--windows", "grid"], ["--stride", "512"], ["--group-by", "group"],
                  ["--set", "val_fraction=0.5"]):
        _one_line_error(capsys, main(tune + extra), f"{' '.join(extra)}: a fine-tune draws random windows from "
                        "every given record")
    np.save(rig / "short.npy", np.zeros(1000))
    (rig / "short.csv").write_text((rig / "index.csv").read_text() + "short.npy,ball,12000,1797,g9,9\n")
    _one_line_error(capsys, main(tune[:-1] + [str(rig / "short.csv")]),
                    f"{rig / 'short.csv'} row 10 (short.npy): 1000 samples at 12000 Hz, shorter than one")
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))


def test_coral_refuses_a_damaged_source_shard_naming_it(model, rig, tmp_path, capsys):
    """A source shard whose label is not an index of its classes, or that has no speed_rpm for the model's
    order-domain transform (envorder): one line naming the shard, no model file."""
    import h5py

    out = tmp_path / "o.pt"
    bad = toy.write_toy_corpus(tmp_path / "label", n_per_class=1, length=6000)
    with h5py.File(bad / "shard-00000.h5", "r+") as f:
        labels = f["label"][()]
        labels[0] = 17
        f["label"][...] = labels
    _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--method", "coral", "--data", str(bad)),
                    f"{bad / 'shard-00000.h5'}: its bytes differ from the sha256 {bad / 'manifest.json'} lists")
    _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--method", "coral", "--data", str(bad),
                                   "--no-verify"),  # the label check behind the hash check
                    f"{bad / 'shard-00000.h5'}: record 0: label 17 is not an index of the file's 5 classes")
    nospeed = toy.write_toy_corpus(tmp_path / "speed", n_per_class=1, length=6000)
    with h5py.File(nospeed / "shard-00000.h5", "r+") as f:
        del f["params/speed_rpm"]
    _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--method", "coral", "--data", str(nospeed),
                                   "--no-verify"),
                    f"{nospeed / 'shard-00000.h5'}: no speed_rpm column; the order-spectrum transform (envorder)")
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))


def test_adapt_and_finetune_name_a_model_file_with_bad_metadata_or_a_folder(model, rig, tmp_path, capsys):
    out = tmp_path / "o.pt"
    good = torch.load(model, weights_only=True)
    for key, value, text in [("fs_hz", "abc", "fs_hz 'abc' is not a positive number"),
                             ("window", 0, "window 0 is not a positive integer"),
                             ("classes", good["classes"][:3], "3 names, the network has 4 outputs")]:
        f = tmp_path / f"{key}.pt"
        torch.save(dict(good, **{key: value}), f)
        for run in (lambda: _adapt(f, rig / "index.csv", out),
                    lambda: main(["train", "--finetune", str(f), "--index", str(rig / "index.csv"), "--out", str(out),
                                  "--quiet"])):
            rc = run()
            err = capsys.readouterr().err
            assert rc == 2 and err.count("\n") == 1 and err.startswith(f"faultgen: error: {f}: {key} "), err
            assert text in err, err
    _one_line_error(capsys, _adapt(tmp_path, rig / "index.csv", out), f"{tmp_path}: is a folder, not a model file")
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))


# --- the benchmark ------------------------------------------------------------------------------------------

@pytest.mark.slow
def test_benchmark_quick_prints_each_figure_beside_source_only(corpus, cwru_dir, tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "adapt_cwru.py"), "--quick", "--data", str(corpus),
                          "--cwru", str(cwru_dir), "--work", str(tmp_path), "--threads", "1"],
                         capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-3000:]
    values = dict(line.split("=", 1) for line in res.stdout.splitlines() if "=" in line and " " not in line)
    for name in ("uda_transductive_macro_accuracy", "uda_inductive_macro_accuracy", "fewshot1_macro_accuracy"):
        for key in (name, name.replace("uda_", "source_only_").replace("fewshot1_", "source_only_fewshot1_")):
            v = float(values[key])
            assert 0.0 <= v <= 1.0, (key, v)
    assert float(values["adapt_seconds_max"]) > 0
    gains = [float(u) - float(s) for line in res.stdout.splitlines() if line.startswith("model ")
             for s, u in re.findall(r"(?:transductive|inductive) (\d\.\d{4}) -> (\d\.\d{4})", line)]
    assert len(gains) == 4 and float(values["adapt_gain_min"]) == pytest.approx(min(gains), abs=2e-4)
    # two seeds: each figure is the mean of its per-model lines, with their min and max; the shots are named
    shots = re.search(r"^SHOTS = \((.*)\)", (ROOT / "benchmarks" / "adapt_cwru.py").read_text(), re.M).group(1)
    assert "shots: " + ", ".join(n.strip(' "') for n in shots.split(",") if n.strip()) + ";" in res.stdout
    runs = [line for line in res.stdout.splitlines() if line.startswith("model ")]
    assert len(runs) == 2 and all("adapt_seconds" in line and "evaluate_seconds" in line for line in runs)
    per_model = [[float(v) for v in re.findall(r"-> (\d\.\d{4})", line)] for line in runs]
    for j, name in enumerate(("uda_transductive_macro_accuracy", "uda_inductive_macro_accuracy",
                              "fewshot1_macro_accuracy")):
        vals = [m[j] for m in per_model]
        assert float(values[f"{name}_min"]) == min(vals) and float(values[f"{name}_max"]) == max(vals)
        assert float(values[name]) == pytest.approx(np.mean(vals), abs=1e-4)


def test_benchmark_refuses_a_bad_method_in_one_line(cwru_dir, tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "adapt_cwru.py"), "--model", "m.pt", "--cwru",
                          str(cwru_dir), "--work", str(tmp_path), "--method", "nope"],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "--method nope" in res.stderr, res.stderr


# --- label shift, absent classes, the guard ------------------------------------------------------------------

def _posteriors(prior_t, n, rng):
    """Windows of two 1-D Gaussian classes (means -1, +1, sd 1) drawn with priors ``prior_t``, and their exact
    posteriors under equal source priors: what a calibrated source model would output."""
    y = rng.choice(2, size=n, p=prior_t)
    x = rng.normal(np.where(y == 0, -1.0, 1.0), 1.0)
    like = np.stack([np.exp(-(x + 1) ** 2 / 2), np.exp(-(x - 1) ** 2 / 2)], 1)
    return like / like.sum(1, keepdims=True), y


def test_em_priors_recover_the_target_priors_of_calibrated_posteriors():
    """Saerens et al. (2002): with exact source posteriors, EM's fixed point is the maximum-likelihood prior,
    within sampling error of the true 0.85 / 0.15 (20000 windows: standard error about 0.005)."""
    from generator.ml.adapt import em_priors

    prob, y = _posteriors([0.85, 0.15], 20000, np.random.default_rng(0))
    prior, it = em_priors(prob)
    assert abs(prior[0] - 0.85) < 0.02 and it > 1
    assert abs(prob.mean(0)[0] - 0.85) > 0.1  # the unadjusted mean posterior is far off: EM does the work
    same, _ = em_priors(_posteriors([0.5, 0.5], 20000, np.random.default_rng(1))[0])
    assert abs(same[0] - 0.5) < 0.02


def test_bbse_inverts_the_source_confusion():
    """Lipton et al. (2018): mu_t = C (pi_t / pi_s) solved exactly for a known confusion and target prior."""
    from generator.ml.adapt import bbse_priors

    cond = np.array([[0.8, 0.1, 0.2], [0.15, 0.7, 0.1], [0.05, 0.2, 0.7]])  # P(yhat = i | y = j), columns sum to 1
    ps = np.full(3, 1 / 3)
    pt = np.array([0.6, 0.4, 0.0])
    np.testing.assert_allclose(bbse_priors(cond * ps[None, :], cond @ pt), pt, atol=1e-12)


def test_a_class_with_less_than_half_a_record_drops_out_and_is_masked():
    from generator.ml.adapt import mask_probabilities, present_classes

    classes = ("normal", "outer_race", "inner_race", "ball")
    keep = present_classes(np.array([0.01, 0.5, 0.45, 0.04]), 20, classes)  # half a record of 20: 0.025
    assert keep.tolist() == [False, True, True, True]
    assert present_classes(np.array([0.01, 0.5, 0.45, 0.04]), 20, classes, given=("ball",)).tolist() == [
        False, False, False, True]
    p = np.array([[0.7, 0.1, 0.1, 0.1], [1.0, 0.0, 0.0, 0.0]])
    m = mask_probabilities(p, keep)
    np.testing.assert_allclose(m[0], [0, 1 / 3, 1 / 3, 1 / 3])
    np.testing.assert_allclose(m[1], [0, 1 / 3, 1 / 3, 1 / 3])  # no mass left on the kept classes: uniform over them
    assert mask_probabilities(p, None) is p


def test_guard_judges_by_the_confident_source_calls():
    from generator.ml.adapt import judge

    src = np.array([[0.95, 0.05], [0.9, 0.1], [0.6, 0.4], [0.1, 0.9]])
    rec = np.array([0, 0, 1, 1])
    kept = judge(src, np.array([[0.9, 0.1], [0.8, 0.2], [0.4, 0.6], [0.2, 0.8]]), rec, 0.85, 0.95)
    assert kept.agreement == 1.0 and kept.confident_windows == 3 and kept.keep_adapted  # an unsure call may change
    flipped = judge(src, np.array([[0.9, 0.1], [0.3, 0.7], [0.6, 0.4], [0.2, 0.8]]), rec, 0.85, 0.95)
    assert flipped.agreement == pytest.approx(2 / 3) and not flipped.keep_adapted
    assert judge(src, src, rec, 0.99, 0.5).agreement is None and not judge(src, src, rec, 0.99, 0.5).keep_adapted


def test_guard_keeps_the_source_model_when_a_record_call_changes():
    from generator.ml.adapt import judge

    src = np.array([[0.95, 0.05], [0.6, 0.4], [0.55, 0.45], [0.1, 0.9]])
    rec = np.array([0, 1, 1, 2])
    moved = np.array([[0.95, 0.05], [0.3, 0.7], [0.4, 0.6], [0.1, 0.9]])  # record 1 now called class 1
    strict = judge(src, moved, rec, 0.85, 0.95)
    assert strict.agreement == 1.0 and strict.changed_records == 1 and not strict.keep_adapted
    assert strict.as_dict()["max_changed_records"] == 0 and strict.as_dict()["kept"] == "source"
    assert judge(src, moved, rec, 0.85, 0.95, changes=1).keep_adapted
    assert judge(src, moved, rec, 0.85, 0.95, changes=None).keep_adapted
    shifted = np.array([[0.9, 0.1], [0.52, 0.48], [0.51, 0.49], [0.2, 0.8]])  # probabilities move, calls do not
    assert judge(src, shifted, rec, 0.85, 0.95).keep_adapted


def test_guard_line_says_how_many_record_calls_may_change():
    from generator.ml.adapt import guard_line, judge

    src = np.array([[0.95, 0.05], [0.6, 0.4]])
    verdict = judge(src, np.array([[0.95, 0.05], [0.4, 0.6]]), np.array([0, 1]), 0.85, 0.95)
    shift = {"prior": {"a": 0.5, "b": 0.5}, "estimator": "em", "dropped": []}
    line = guard_line("cbst", shift, verdict, ("a", "b"))
    assert line.endswith("changes 1 of 2 record calls (at most 0): kept the source model's weights"), line


def test_guard_line_says_what_the_mask_of_dropped_classes_does_on_its_own():
    """Dropped classes stay masked out of the calls whichever weights the guard keeps: the line says so,
    with the number of the source model's record calls the mask alone changes."""
    from generator.ml.adapt import guard_line, judge

    src = np.array([[0.95, 0.05], [0.6, 0.4]])
    verdict = judge(src, np.array([[0.95, 0.05], [0.4, 0.6]]), np.array([0, 1]), 0.85, 0.95)
    shift = {"prior": {"a": 0.99, "b": 0.01}, "estimator": "em", "dropped": ["b"]}
    line = guard_line("cbst", shift, verdict, ("a", "b"), drop_changes=(1, 2))
    assert "dropped: b (masked out of every call: that alone changes 1 of 2 of the source model's record calls" in line
    assert line.endswith(": kept the source model's weights, b masked out"), line
    kept = guard_line("cbst", {**shift, "dropped": []}, verdict, ("a", "b"), drop_changes=(0, 2))
    assert "masked" not in kept and kept.endswith(": kept the source model's weights"), kept


def test_classes_the_user_names_are_the_only_ones_pseudo_labelled_and_called(model, rig, tmp_path, capsys):
    out = tmp_path / "two.pt"
    capsys.readouterr()
    assert _adapt(model, rig / "index.csv", out, "--classes", "inner_race,ball", "--no-guard") == 0
    said = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("guard:")]
    assert len(said) == 1 and "(--classes)" in said[0] and "dropped: normal, outer_race" in said[0], said
    entry = load_checkpoint(out)[0]["adaptations"][-1]
    assert entry["decision"]["classes"] == ["inner_race", "ball"]
    for h in entry["history"]:
        assert h["pseudo_labelled_records"]["normal"] == h["pseudo_labelled_records"]["outer_race"] == 0
    js = tmp_path / "two.json"
    assert main(["evaluate", "--model", str(out), "--index", str(rig / "index.csv"), "--json", str(js)]) == 0
    res = json.loads(js.read_text())
    conf = np.array(res["confusion"])
    assert conf[:, :2].sum() == 0 and conf.sum() > 0  # no window is called a dropped class
    assert res["decision"]["dropped"] == ["normal", "outer_race"]
    for r in res["per_record"]:
        assert r["probabilities"]["normal"] == r["probabilities"]["outer_race"] == 0.0
    _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--classes", "crack"),
                    "--classes crack: 'crack' is not one of the model's classes")


def test_the_guard_keeps_the_source_weights_when_it_has_nothing_to_check_against(model, rig, tmp_path, capsys):
    """No source window reaches a probability of 1 (the guard's confidence here; every class kept, so none is
    masked to certainty): nothing to compare, so the source model's weights are written, and the line says so."""
    out = tmp_path / "guarded.pt"
    capsys.readouterr()
    assert _adapt(model, rig / "index.csv", out, "--guard-confidence", "1", "--classes", ",".join(CLASSES)) == 0
    said = capsys.readouterr().out
    assert said.count("guard:") == 1 and "kept the source model" in said and "source weights (guard)" in said
    src, doc = load_checkpoint(model)[0], load_checkpoint(out)[0]
    assert doc["weights_sha256"] == src["weights_sha256"]
    assert doc["adaptations"][-1]["guard"]["kept"] == "source"
    _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--guard-agreement", "0"),
                    "--guard-agreement 0: must be a number > 0 and <= 1")
    _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--guard-changes", "-1"),
                    "--guard-changes -1: must be an integer >= 0")


def test_bbse_reads_the_source_corpus_and_is_recorded(model, rig, corpus, tmp_path, capsys):
    out = tmp_path / "bbse.pt"
    capsys.readouterr()
    assert _adapt(model, rig / "index.csv", out, "--prior", "bbse", "--data", str(corpus), "--method", "adabn") == 0
    assert "class shares (bbse)" in capsys.readouterr().out
    decision = load_checkpoint(out)[0]["adaptations"][-1]["decision"]
    assert decision["estimator"] == "bbse" and sum(decision["prior"].values()) == pytest.approx(1.0)
    _one_line_error(capsys, _adapt(model, rig / "index.csv", out, "--data", str(corpus)),
                    "--data: only --method coral and --prior bbse read source data")


def test_coral_refuses_another_corpus_at_the_model_files_recorded_path(rig, tmp_path, monkeypatch, capsys):
    """Without --data, coral reads the corpus at the path the model file recorded (relative to the folder the
    command runs in, or to the model file's folder; the recorded manifest chooses between the two): another
    corpus found there alone is refused, naming both manifests' sha256."""
    monkeypatch.chdir(tmp_path)
    toy.write_toy_corpus(Path("c"), n_per_class=2, length=6000)
    out = tmp_path / "m.pt"
    assert main(["train", "--recipe", "plain", "--data", "c", "--out", str(out), "--epochs", "1", "--quiet",
                 "--val-fraction", "0", "--transform", "envorder"]) == 0
    capsys.readouterr()
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    toy.write_toy_corpus(Path("c"), n_per_class=2, length=6000, seed=5)  # another corpus under the same name
    assert _adapt(out, rig / "index.csv", tmp_path / "a.pt", "--method", "coral") == 0  # the one beside the model
    (tmp_path / "a.pt").unlink()
    capsys.readouterr()
    (tmp_path / "c").rename(tmp_path / "c_moved")  # only the other one left
    _one_line_error(capsys, _adapt(out, rig / "index.csv", tmp_path / "a.pt", "--method", "coral"),
                    "c: its manifest sha256 ")
    assert not (tmp_path / "a.pt").exists()
    (tmp_path / "c_moved").rename(tmp_path / "c")
    monkeypatch.chdir(tmp_path)  # the corpus it was trained on: adapts
    assert _adapt(out, rig / "index.csv", tmp_path / "a.pt", "--method", "coral") == 0
