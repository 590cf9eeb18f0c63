"""Datasets of lives: windows and sequences with their RUL, from a lives corpus (its shards checked through the
manifest) and from real runs, the same samples in the main process and in DataLoader workers."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from lives_data import ROOT, damage_chunk, fast_spec
from torch.utils.data import DataLoader

from generator.errors import ConfigError
from generator.life import corpus
from generator.life import trajectory as tj
from generator.life.dataset import LifeSequences, LifeWindows
from generator.life.runs import ENV_DIR, Run, read_run

RAW = Path(os.environ.get(ENV_DIR, ROOT.parent / "shared" / "pronostia")) / "raw_sample" / "Bearing1_1"


@pytest.fixture(scope="module")
def lives(tmp_path_factory):
    """(corpus folder of lives 0-2 in shards of 2, the lives simulated in memory)"""
    spec = fast_spec()
    out = tmp_path_factory.mktemp("lives") / "corpus"
    corpus.simulate_corpus(spec, out, 3, lives_per_shard=2)
    return out, tj.simulate_lives(spec, range(3))


def test_windows_carry_their_snapshots_labels(lives):
    folder, sims = lives
    ds = LifeWindows(folder, window=64, stride=32)
    n = sum(life.acc.shape[0] for life in sims)
    assert ds.windows_per_snapshot == 3 and len(ds) == 3 * n  # 128 samples: starts 0, 32, 64
    life = sims[1]
    row = sims[0].acc.shape[0] + 4  # snapshot 4 of life 1
    item = ds[3 * row + 2]
    assert torch.equal(item["x"], torch.from_numpy(life.acc[4, :, 64:128]))
    assert item["y"].item() == pytest.approx(life.rul_s[4]) and item["t_s"].item() == life.t_s[4]
    assert item["trajectory"].item() == 1 and item["stage"].item() == life.stage[4] and item["start"].item() == 64
    last = ds[len(ds) - 1]
    assert last["stage"].item() == 3 and last["y"].item() == pytest.approx(sims[2].interval_s)
    assert ds.trajectory_names == {0: "life00000", 1: "life00001", 2: "life00002"}


def test_sequences_end_at_each_snapshot(lives):
    folder, sims = lives
    L = 5
    ds = LifeSequences(folder, length=L)
    assert len(ds) == sum(life.acc.shape[0] - L + 1 for life in sims)
    first_of_life1 = sims[0].acc.shape[0] - L + 1
    item = ds[first_of_life1]  # life 1's first sequence: its snapshots 0..4
    assert item["x"].shape == (L, 2, 128)
    assert torch.equal(item["x"], torch.from_numpy(sims[1].acc[:L]))
    assert item["y"].item() == pytest.approx(sims[1].rul_s[L - 1]) and item["trajectory"].item() == 1
    stepped = LifeSequences(folder, length=L, step=4)
    ends = [int(stepped[i]["snapshot"]) for i in range(len(stepped))]
    n0 = sims[0].acc.shape[0]
    assert n0 - 1 in ends and all(stepped[i]["trajectory"] == 0 for i in range(len(stepped)) if ends[i] < n0)
    assert [stepped[i]["stage"].item() for i in range(len(stepped)) if ends[i] == n0 - 1] == [3]
    with pytest.raises(ConfigError, match="longer than every trajectory"):
        LifeSequences(folder, length=10_000)


def test_dataloader_workers_give_the_same_samples(lives):
    folder, _ = lives
    ds = LifeWindows(folder)
    direct = [ds[i] for i in range(len(ds))]
    loader = DataLoader(ds, batch_size=7, num_workers=2, shuffle=False)
    got = [b for b in loader]
    x = torch.cat([b["x"] for b in got])
    assert torch.equal(x, torch.stack([d["x"] for d in direct]))
    assert torch.equal(torch.cat([b["y"] for b in got]), torch.stack([d["y"] for d in direct]))
    seq = LifeSequences(folder, length=3, step=2)
    again = [b["x"] for b in DataLoader(seq, batch_size=4, num_workers=2)]
    assert torch.equal(torch.cat(again), torch.stack([seq[i]["x"] for i in range(len(seq))]))
    spawned = [b["x"] for b in DataLoader(seq, batch_size=8, num_workers=1, multiprocessing_context="spawn")]
    assert torch.equal(torch.cat(spawned), torch.cat(again))  # the dataset pickled: handles opened anew


def test_a_damaged_shard_is_refused(lives, tmp_path):
    folder, _ = lives
    bad = tmp_path / "bad"
    shutil.copytree(folder, bad)
    raw = bytearray((bad / "shard-00000.h5").read_bytes())
    raw[-100] ^= 0x01
    (bad / "shard-00000.h5").write_bytes(bytes(raw))
    with pytest.raises(ConfigError, match=r"shard-00000\.h5: its bytes differ from the sha256"):
        LifeWindows(bad)


def test_a_shard_replaced_after_opening_is_refused(lives, tmp_path):
    folder, _ = lives
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    ds = LifeWindows(copy)
    shard = copy / "shard-00001.h5"
    data = shard.read_bytes()
    shard.unlink()
    shard.write_bytes(data)  # same bytes, another file
    with pytest.raises(ConfigError, match="replaced or changed while the corpus was read"):
        ds[len(ds) - 1]


def test_runs_in_memory():
    rng = np.random.default_rng(0)
    runs = [Run(f"r{i}", np.arange(n) * 10.0, rng.normal(size=(n, 2, 50)).astype(np.float32), 1000.0,
                ("a", "b")) for i, n in enumerate((4, 6))]
    ds = LifeWindows(runs, window=25, channels=["b"])
    assert len(ds) == 20 and ds[0]["x"].shape == (1, 25)
    item = ds[2 * 4 + 1]  # run 1 (after run 0's 4 snapshots x 2 windows), snapshot 0, second window
    assert torch.equal(item["x"], torch.from_numpy(runs[1].acc[0, 1:2, 25:50]))
    assert item["stage"].item() == -1 and item["trajectory"].item() == 1 and item["y"].item() == 60.0
    assert ds.trajectory_names == {0: "r0", 1: "r1"}
    seq = LifeSequences(runs, length=4)
    assert len(seq) == 1 + 3 and seq[0]["y"].item() == 10.0
    with pytest.raises(ConfigError, match="channel 'c': not one of a, b"):
        LifeWindows(runs, channels=["c"])


@pytest.mark.skipif(not RAW.is_dir(), reason=f"no PRONOSTIA raw sample at {RAW} (set ${ENV_DIR})")
def test_real_runs_from_a_folder_and_from_an_index(tmp_path):
    from generator.realdata.runfolders import index_runs

    run = read_run(RAW)
    ds = LifeWindows(RAW, window=2560)
    assert len(ds) == 4 and torch.equal(ds[3]["x"], torch.from_numpy(run.acc[3]))
    assert ds[3]["t_s"].item() == 28020.0 and ds[3]["y"].item() == 10.0 and ds.fs_hz == 25600.0
    index_runs(RAW, out=tmp_path / "index.csv")
    by_index = LifeWindows(tmp_path / "index.csv", window=1280)
    assert len(by_index) == 8 and torch.equal(by_index[7]["x"], torch.from_numpy(run.acc[3, :, 1280:]))


def test_a_damaged_snapshot_of_a_lives_file_is_one_line_naming_it(lives, tmp_path):
    folder, _ = lives
    single = tmp_path / "single.h5"
    shutil.copy(folder / "shard-00000.h5", single)  # copied out of its corpus: no manifest to check it against
    damage_chunk(single, chunk=3)
    ds = LifeWindows(single)  # labels only: the damage is not seen yet
    assert ds[2]["x"].shape[0] == 2
    with pytest.raises(ConfigError, match=rf"^{single}: a damaged or unreadable file of simulated lives: cannot read "
                                          r"signal rows 3\.\.3 \(.*filter returned failure"):
        ds[3]
    seq = LifeSequences(single, length=4)
    with pytest.raises(ConfigError, match=rf"^{single}: a damaged or unreadable file"):
        [seq[i] for i in range(len(seq))]
