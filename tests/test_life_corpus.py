"""Lives as a corpus folder: shards of whole lives and a manifest, the same bytes on one or two workers and
after an interrupted run resumed, damaged shards refused by the readers and simulated again by --resume."""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from lives_data import CONFIG, FAST, ROOT, SETS, damage_chunk, fast_spec

from generator.errors import ConfigError, DiskFullError
from generator.io.atomic import temp_files
from generator.io.hashing import file_sha256
from generator.life import corpus
from generator.life import trajectory as tj

LIVES, PER_SHARD = 5, 2


@pytest.fixture(scope="module")
def spec():
    return fast_spec()


@pytest.fixture(scope="module")
def reference(spec, tmp_path_factory):
    """A corpus of 5 lives in shards of 2, written serially in one uninterrupted run."""
    out = tmp_path_factory.mktemp("lives") / "ref"
    res = corpus.simulate_corpus(spec, out, LIVES, lives_per_shard=PER_SHARD, jobs=1)
    assert res.complete and res.shards_done == 3 and res.lives == LIVES
    return out


def _bytes(folder: Path) -> dict[str, str]:
    return {p.name: file_sha256(p) for p in sorted(folder.iterdir())}


def _cli(*args, env=None, wait=True):
    e = dict(os.environ, PYTHONPATH=str(ROOT), **(env or {}))
    cmd = [sys.executable, "-m", "generator", *args]
    if not wait:
        return subprocess.Popen(cmd, env=e, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return subprocess.run(cmd, env=e, cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_manifest_lists_every_shard_with_its_bytes(reference, spec):
    doc = json.loads((reference / "manifest.json").read_text())
    assert doc["complete"] is True and doc["records"] == LIVES and doc["shards_planned"] == 3
    assert doc["config"]["kind"] == "lives"
    assert doc["config"]["plan"] == {"first": 0, "lives": LIVES, "lives_per_shard": PER_SHARD}
    assert doc["config"]["spec"] == json.loads(spec.to_json())
    assert doc["fs_hz"] == 12800.0 and doc["length"] == 128
    assert [(e["record_start"], e["record_stop"], e["records"]) for e in doc["shards"]] == [(0, 2, 2), (2, 4, 2),
                                                                                            (4, 5, 1)]
    for e in doc["shards"]:
        path = reference / e["file"]
        assert e["bytes"] == path.stat().st_size and e["sha256"] == file_sha256(path)
    assert sorted(p.name for p in reference.iterdir()) == ["manifest.json", "shard-00000.h5", "shard-00001.h5",
                                                           "shard-00002.h5"]


def test_shards_hold_whole_lives_as_simulated(reference, spec):
    life = tj.simulate_life(spec, 3)
    data = tj.read_lives(reference / "shard-00001.h5")
    lab = data["labels"]
    assert sorted(np.unique(lab["trajectory"])) == [2, 3]
    sel = lab["trajectory"] == 3
    assert np.array_equal(data["signal"][sel], life.acc)
    assert np.array_equal(lab["t_s"][sel], life.t_s) and np.array_equal(lab["rul_s"][sel], life.rul_s)
    assert np.array_equal(lab["stage"][sel], life.stage) and np.array_equal(lab["spall_mm"][sel], life.spall_mm)
    assert lab["stage"][sel][-1] == 3 and lab["rul_s"][sel][-1] == spec.interval_s
    runs = corpus.read_runs(reference)  # the folder read as runs, in life order
    assert [r.run_id for r in runs] == [f"life{i:05d}" for i in range(LIVES)]


def test_two_workers_write_the_same_bytes(reference, spec, tmp_path):
    out = tmp_path / "two"
    res = corpus.simulate_corpus(spec, out, LIVES, lives_per_shard=PER_SHARD, jobs=2)
    assert res.complete
    assert _bytes(out) == _bytes(reference)


def test_killed_run_resumes_into_the_same_bytes(reference, tmp_path):
    out = tmp_path / "killed"
    held = tmp_path / "held"
    proc = _cli("life", "simulate", str(CONFIG), "--out", str(out), "--lives", str(LIVES), "--lives-per-shard",
                str(PER_SHARD), "--quiet", *SETS, env={"FAULTGEN_TEST_HOOK": f"published=shard-00001.h5:wait={held}"},
                wait=False)
    deadline = time.monotonic() + 240
    while not held.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert held.exists(), proc.communicate()
    proc.send_signal(signal.SIGKILL)  # no clean-up at all: shard 1 published, not listed
    proc.wait()
    doc = json.loads((out / "manifest.json").read_text())
    assert doc["complete"] is False and [e["file"] for e in doc["shards"]] == ["shard-00000.h5"]
    again = _cli("life", "simulate", str(CONFIG), "--out", str(out), "--lives", str(LIVES), "--lives-per-shard",
                 str(PER_SHARD), "--quiet", "--resume", *SETS)
    assert again.returncode == 0, again.stderr
    assert "2 this run, 1 kept" in again.stdout
    assert _bytes(out) == _bytes(reference)


def test_interrupted_run_lists_what_it_wrote_and_resumes(reference, tmp_path):
    out = tmp_path / "stopped"
    args = ["life", "simulate", str(CONFIG), "--out", str(out), "--lives", str(LIVES), "--lives-per-shard",
            str(PER_SHARD), "--quiet", *SETS]
    stopped = _cli(*args, env={"FAULTGEN_TEST_HOOK": "published=shard-00001.h5:SIGINT"})
    assert stopped.returncode == 130 and stopped.stderr.strip() == "faultgen: interrupted"
    listed = [e["file"] for e in json.loads((out / "manifest.json").read_text())["shards"]]
    assert sorted(p.name for p in out.iterdir()) == sorted(listed + ["manifest.json"])  # nothing outside it
    assert not temp_files(out)
    refused = _cli(*args)
    assert refused.returncode == 2 and "--resume to finish" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1
    done = _cli(*args, "--resume")
    assert done.returncode == 0, done.stderr
    assert _bytes(out) == _bytes(reference)
    rerun = _cli(*args, "--resume")
    assert rerun.returncode == 0 and "complete already, nothing to do" in rerun.stdout
    assert _bytes(out) == _bytes(reference)


def test_damaged_shard_refused_by_readers_and_simulated_again(reference, spec, tmp_path):
    out = tmp_path / "damaged"
    shutil.copytree(reference, out)
    shard = out / "shard-00001.h5"
    raw = bytearray(shard.read_bytes())
    raw[len(raw) // 2] ^= 0xFF  # same size, other bytes
    shard.write_bytes(bytes(raw))
    with pytest.raises(ConfigError, match=r"shard-00001\.h5: its bytes differ from the sha256 .*manifest.json lists "
                                          r"\(changed after the sweep wrote it\); rerun the same faultgen life "
                                          "simulate command with --resume to simulate it again$"):
        corpus.corpus_files(out)
    train = _cli("train", "--task", "rul", "--data", str(out), "--out", str(tmp_path / "m.pt"), "--set", "steps=2",
                 "--quiet")
    assert train.returncode == 2 and "shard-00001.h5" in train.stderr
    assert len(train.stderr.strip().splitlines()) == 1 and not (tmp_path / "m.pt").exists()
    with pytest.warns(UserWarning, match=r"shard-00001\.h5: its bytes differ from the manifest's sha256; "
                                         "simulated again"):
        res = corpus.simulate_corpus(spec, out, LIVES, lives_per_shard=PER_SHARD, resume=True)
    assert res.shards_this_run == 1 and res.resumed_from == 2
    assert _bytes(out) == _bytes(reference)
    last = out / "shard-00002.h5"
    last.write_bytes(last.read_bytes()[:1000])
    with pytest.raises(ConfigError, match=r"shard-00002\.h5: cut short \(1000 of \d+ bytes\); rerun the same"):
        corpus.corpus_files(out)
    (out / "shard-00002.h5").unlink()
    with pytest.raises(ConfigError, match=r"manifest.json: lists 1 missing shard\(s\), e.g. shard-00002.h5"):
        corpus.corpus_files(out)


def test_train_reads_a_corpus_folder_as_its_shards(reference):
    from generator.life import model

    opts = model.RulOptions(samples_per_life=8)
    files = corpus.corpus_files(reference)
    assert [f.name for f in files] == ["shard-00000.h5", "shard-00001.h5", "shard-00002.h5"]
    by_folder = model.training_inputs([reference], opts)
    by_files = model.training_inputs(files, opts)
    assert by_folder["lives"] == LIVES and np.array_equal(by_folder["x"], by_files["x"])
    assert [d["sha256"] for d in by_folder["data"]] == [file_sha256(f) for f in files]


def test_refusals_write_nothing(reference, spec, tmp_path):
    out = tmp_path / "new"
    bad = _cli("life", "simulate", str(CONFIG), "--out", str(out), "--lives", "2", "--set", "bearing.nope=1", *SETS)
    assert bad.returncode == 2 and "--set bearing.nope=1: unknown key" in bad.stderr and not out.exists()
    with pytest.raises(ConfigError, match="holds a corpus of a different config"):
        corpus.simulate_corpus(spec, reference, LIVES + 1, lives_per_shard=PER_SHARD, resume=True)
    with pytest.raises(ConfigError, match="--lives-per-shard 0: must be an integer >= 1"):
        corpus.simulate_corpus(spec, out, 2, lives_per_shard=0)
    with pytest.raises(ConfigError, match="--resume and --overwrite: give one"):
        corpus.simulate_corpus(spec, out, 2, resume=True, overwrite=True)
    assert not out.exists()
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("x")
    with pytest.raises(ConfigError, match="is not empty and has no manifest.json"):
        corpus.simulate_corpus(spec, other, 2)
    with pytest.raises(ConfigError, match="not a corpus of simulated lives"):
        doc = json.loads((reference / "manifest.json").read_text())
        fake = tmp_path / "records"
        fake.mkdir()
        doc["config"] = {"name": "a sweep"}
        (fake / "manifest.json").write_text(json.dumps(doc))
        corpus.corpus_files(fake)


def test_full_disk_lists_the_shards_written(reference, spec, tmp_path, monkeypatch):
    out = tmp_path / "full"
    real = tj.write_lives

    def write(path, *a, **k):
        if Path(path).name == "shard-00001.h5":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(path, *a, **k)

    monkeypatch.setattr(tj, "write_lives", write)
    with pytest.raises(DiskFullError, match=r"no space left on device after 1 of 3 shards; free space and rerun"):
        corpus.simulate_corpus(spec, out, LIVES, lives_per_shard=PER_SHARD)
    doc = json.loads((out / "manifest.json").read_text())
    assert doc["complete"] is False and [e["file"] for e in doc["shards"]] == ["shard-00000.h5"]
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "shard-00000.h5"]
    monkeypatch.setattr(tj, "write_lives", real)
    corpus.simulate_corpus(spec, out, LIVES, lives_per_shard=PER_SHARD, resume=True)
    assert _bytes(out) == _bytes(reference)


def test_one_file_form_unchanged(spec, tmp_path):
    out = tmp_path / "lives.h5"
    r = _cli("life", "simulate", str(CONFIG), "--out", str(out), "--lives", "1", "--first", "3", *SETS)
    assert r.returncode == 0, r.stderr
    data = tj.read_lives(out)
    assert np.array_equal(data["signal"], tj.simulate_life(spec, 3).acc)
    r = _cli("life", "simulate", str(CONFIG), "--out", str(out), "--lives", "1", "--resume", *SETS)
    assert r.returncode == 2 and "--resume: for a corpus folder" in r.stderr


def test_a_failed_life_is_listed_with_its_reason(tmp_path):
    spec = tj.load_spec(CONFIG, {**FAST, "life.max_snapshots": 2})  # no life fails in 2 snapshots
    res = corpus.simulate_corpus(spec, tmp_path / "short", 3, lives_per_shard=2)
    assert not res.complete and res.shards_done == 0
    assert res.failed[0]["record_index"] == 0 and "has not failed after [life] max_snapshots = 2" in \
        res.failed[0]["reason"]
    doc = json.loads((tmp_path / "short" / "manifest.json").read_text())
    assert doc["complete"] is False and doc["failed"][0]["record_index"] == 0 and doc["shards"] == []


def test_inspect_verify_checks_a_lives_corpus(reference, tmp_path):
    ok = _cli("inspect", str(reference), "--verify")
    assert ok.returncode == 0, ok.stderr
    bad = tmp_path / "bad"
    shutil.copytree(reference, bad)
    shard = sorted(bad.glob("shard-*.h5"))[1]
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0xFF
    shard.write_bytes(bytes(data))
    res = _cli("inspect", str(bad), "--verify")
    assert res.returncode != 0 and shard.name in res.stdout + res.stderr


def test_inspect_describes_a_lives_corpus_and_a_lives_file(reference, spec, capsys):
    from generator.cli import main

    labels = [tj.read_lives(f, signals=False)["labels"] for f in corpus.corpus_files(reference)]
    snapshots = sum(lab["trajectory"].size for lab in labels)
    stages = [sum(int(np.count_nonzero(lab["stage"] == k)) for lab in labels) for k in range(4)]
    for args in ([str(reference)], [str(reference), "--verify"]):
        assert main(["inspect", *args]) == 0
        out = capsys.readouterr().out
        assert out.startswith(f"{reference}: corpus of simulated lives: {LIVES} lives, {snapshots} snapshots in 3 "
                              "shards (complete)")
        assert f"x 128 samples at 12800 Hz (0.01 s) in g, a snapshot every {spec.interval_s:g} s" in out
        assert "failure criterion: a snapshot peak above 20 g or the spall at 3.3 mm" in out
        assert "snapshots per stage: " + ", ".join(f"{n} {c}" for n, c in zip(tj.STAGES, stages)) in out
        assert "unreadable" not in out and "records per class" not in out
    assert "verify: OK (3 shards, 5 lives match manifest.json)" in out
    shard = reference / "shard-00001.h5"
    assert main(["inspect", str(shard)]) == 0
    out = capsys.readouterr().out
    n1 = labels[1]["trajectory"].size
    assert out.startswith(f"{shard}: file of simulated lives: 2 lives, {n1} snapshots") and "guess" not in out
    assert main(["inspect", str(shard), "--verify"]) == 0
    assert "verify: OK (shard-00001.h5 matches" in capsys.readouterr().out
    assert main(["inspect", str(reference), "--plot", "x.png"]) == 2
    assert "--plot: draws a records corpus's coverage" in capsys.readouterr().err


def test_inspect_of_a_damaged_lives_file_fails_with_and_without_a_manifest(reference, tmp_path, capsys):
    from generator.cli import main

    bad = tmp_path / "bad"
    shutil.copytree(reference, bad)
    damage_chunk(bad / "shard-00001.h5")
    assert main(["inspect", str(bad), "--verify"]) == 1
    out = capsys.readouterr().out
    assert "verify: corrupted: shard-00001.h5 (sha256 differs from the manifest)" in out
    single = tmp_path / "single.h5"
    shutil.copy(bad / "shard-00001.h5", single)  # copied out: no manifest, read to the last snapshot
    assert main(["inspect", str(single), "--verify"]) == 1
    out = capsys.readouterr().out
    assert "verify: unreadable: single.h5 (a damaged or unreadable file of simulated lives: cannot read signal" in out
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "manifest.json").write_text((reference / "manifest.json").read_text())
    (tmp_path / "junk" / "shard-00000.h5").write_bytes(b"not hdf5")
    assert main(["inspect", str(tmp_path / "junk")]) == 1
    assert "unreadable: shard-00000.h5" in capsys.readouterr().out


def test_a_damaged_shard_given_directly_or_copied_out_is_one_line_naming_it(reference, tmp_path):
    from generator.life import model

    bad = tmp_path / "bad"
    shutil.copytree(reference, bad)
    damage_chunk(bad / "shard-00001.h5")
    shard = bad / "shard-00001.h5"
    train = _cli("train", "--task", "rul", "--data", str(shard), "--out", str(tmp_path / "m.pt"), "--set",
                 "steps=2", "--quiet")
    assert train.returncode == 2 and len(train.stderr.strip().splitlines()) == 1, train.stderr
    assert f"{shard}: its bytes differ from the sha256 {bad / 'manifest.json'} lists" in train.stderr
    single = tmp_path / "single.h5"
    shutil.copy(shard, single)
    with pytest.raises(ConfigError, match=rf"^{single}: a damaged or unreadable file of simulated lives: cannot "
                                          r"read signal\[\d+:\d+\] \(.*filter returned failure"):
        model.training_inputs([single], model.RulOptions(samples_per_life=4, vibration=True))  # reads the signal
    for read in (tj.read_lives, tj.runs_from_file, corpus.read_runs):
        with pytest.raises(ConfigError, match=rf"^{single}: a damaged or unreadable file of simulated lives"):
            read(single)
    train = _cli("train", "--task", "rul", "--data", str(single), "--out", str(tmp_path / "m.pt"), "--quiet",
                 "--set", "vibration=true")
    assert train.returncode == 2 and train.stderr.startswith(f"faultgen: error: {single}: a damaged")
    assert len(train.stderr.strip().splitlines()) == 1 and not (tmp_path / "m.pt").exists()


def test_a_lives_corpus_folder_is_scored_by_evaluate(reference, tmp_path, capsys):
    from generator.cli import main
    from generator.life import model

    model.train([reference], tmp_path / "m.pt", model.RulOptions(steps=5, samples_per_life=8, window=3,
                                                                 baseline_snapshots=3))
    assert main(["evaluate", "--model", str(tmp_path / "m.pt"), "--runs", str(reference),
                 "--json", str(tmp_path / "r.json")]) == 0
    capsys.readouterr()
    res = json.loads((tmp_path / "r.json").read_text())
    runs = corpus.read_runs(reference)
    assert res["runs_source"] == "lives" and [p["run"] for p in res["per_run"]] == [r.run_id for r in runs]
    assert [(p["speed_rpm"], p["load_n"]) for p in res["per_run"]] == [r.condition for r in runs]
    assert all(r.condition in [tuple(c) for c in json.loads(spec_json(reference))["conditions"]] for r in runs)


def spec_json(folder: Path) -> str:
    return json.dumps(json.loads((folder / "manifest.json").read_text())["config"]["spec"])


def test_train_task_rul_refuses_every_classifier_option_in_one_wording(capsys):
    from generator.cli import main
    from generator.commands.life import RUL_REFUSAL

    assert "--data, --out, --seed, --threads, --quiet and --set KEY=VALUE" in RUL_REFUSAL
    for args in (["--epochs", "3"], ["--recipe", "plain"], ["--config", "t.toml"], ["--window", "64"],
                 ["--index", "i.csv"], ["--no-verify"], ["--lr", "0.1"]):
        assert main(["train", "--task", "rul", "--data", "x.h5", "--out", "m.pt", *args]) == 2
        err = capsys.readouterr().err
        assert err == f"faultgen: error: {args[0]}: {RUL_REFUSAL}\n"
