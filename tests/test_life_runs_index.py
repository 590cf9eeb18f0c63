"""The record index of run-to-failure folders (``faultgen index DIR --runs``): one row per snapshot with its
run, unit, time and number, and the runs read back from what the index lists."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from generator.errors import ConfigError
from generator.life import runs
from generator.realdata.index import G, read_index
from generator.realdata.runfolders import RUN_COLUMNS, index_runs

ROOT = Path(__file__).resolve().parent.parent
PRONOSTIA = Path(os.environ.get(runs.ENV_DIR, ROOT.parent / "shared" / "pronostia"))
RAW = PRONOSTIA / "raw_sample" / "Bearing1_1"
needs_raw = pytest.mark.skipif(not RAW.is_dir(), reason=f"no PRONOSTIA raw sample at {RAW} (set ${runs.ENV_DIR})")
needs_npz = pytest.mark.skipif(not (PRONOSTIA / "Bearing3_1.npz").is_file(),
                               reason=f"no PRONOSTIA runs at {PRONOSTIA} (set ${runs.ENV_DIR})")


def _npz(path: Path, n: int, fs: float = 2000.0, seed: int = 0) -> np.ndarray:
    acc = np.random.default_rng(seed).normal(size=(n, 2, 64)).astype(np.float32)
    np.savez(path, acc=acc, t_s=np.arange(n) * 10.0, fs_hz=np.float64(fs))
    return acc


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "generator", *args], env=dict(os.environ, PYTHONPATH=str(ROOT)),
                          capture_output=True, text=True, timeout=120)


@needs_raw
def test_raw_sample_folder_indexed_one_row_per_snapshot(tmp_path):
    out = tmp_path / "index.csv"
    idx = index_runs(RAW, out=out)
    assert [r.extra["snapshot"] for r in idx.rows] == [0, 1, 2, 2802]
    assert [r.extra["t_s"] for r in idx.rows] == [0.0, 10.0, 20.0, 28020.0]
    assert {(r.extra["run"], r.extra["unit"], r.group, r.label, r.fs_hz, r.speed_rpm, r.scale) for r in idx.rows} \
        == {("Bearing1_1", "Bearing1_1", "Bearing1_1", "unknown", 25600.0, 1800.0, G)}
    with open(out, newline="") as f:
        header = next(csv.reader(f))
    assert header[-len(RUN_COLUMNS):] == list(RUN_COLUMNS)
    back = read_index(out)  # a record index as every reader reads it, paths relative to its folder
    assert [Path(r.file(back.base)).resolve() for r in back.rows] == sorted(RAW.resolve().glob("acc_*.csv"))
    run, direct = runs.runs_from_index(out)[0], runs.read_run(RAW)
    assert run.run_id == "Bearing1_1" and np.array_equal(run.acc, direct.acc) and np.array_equal(run.t_s, direct.t_s)
    assert run.life_s == 28030.0 and run.condition == (1800.0, 4000.0)


@needs_raw
@needs_npz
def test_npz_runs_and_csv_folders_side_by_side(tmp_path):
    data = tmp_path / "runs"
    data.mkdir()
    (data / "Bearing3_1.npz").symlink_to(PRONOSTIA / "Bearing3_1.npz")
    (data / "Bearing1_1").symlink_to(RAW, target_is_directory=True)
    idx = index_runs(data)
    ids = [r.extra["run"] for r in idx.rows]
    assert ids == ["Bearing1_1"] * 4 + ["Bearing3_1"] * 515
    npz_rows = [r for r in idx.rows if r.extra["run"] == "Bearing3_1"]
    assert [r.extra["snapshot"] for r in npz_rows] == list(range(515)) and npz_rows[0].variable == "acc"
    assert npz_rows[0].speed_rpm == 1500.0 and npz_rows[-1].extra["t_s"] == 5140.0
    got = {r.run_id: r for r in runs.runs_from_index(idx)}
    ref = runs.read_run(PRONOSTIA / "Bearing3_1.npz")
    assert np.array_equal(got["Bearing3_1"].acc, ref.acc) and got["Bearing3_1"].life_s == ref.life_s == 5150.0


def test_readers_read_what_the_index_lists(tmp_path):
    data = tmp_path / "rig"
    data.mkdir()
    acc = _npz(data / "pumpA.npz", 12)
    _npz(data / "pumpB.npz", 5, seed=1)
    out = tmp_path / "index.csv"
    idx = index_runs(data, speed_rpm=900, out=out)
    assert len(idx.rows) == 17 and {r.fs_hz for r in idx.rows} == {2000.0}
    text = out.read_text().splitlines()
    cut = [text[0]] + [line for line in text[1:] if line.split(",")[9] == "pumpA" and float(line.split(",")[11]) <= 60]
    (tmp_path / "cut.csv").write_text("\n".join(cut) + "\n")
    (run,) = runs.runs_from_index(tmp_path / "cut.csv")
    assert run.run_id == "pumpA" and run.n_snapshots == 7 and np.array_equal(run.acc, acc[:7])
    assert run.life_s == 70.0 and list(run.rul_s()) == [70.0 - 10 * k for k in range(7)]


def test_refusals_are_one_line(tmp_path):
    data = tmp_path / "rig"
    data.mkdir()
    _npz(data / "pumpA.npz", 3)
    with pytest.raises(ConfigError, match=r"pumpA.npz: no speed \(a PRONOSTIA run name BearingC_N gives it"):
        index_runs(data)
    with pytest.raises(ConfigError, match=r"--fs-hz 1000, but the file is sampled at 2000 Hz"):
        index_runs(data, fs_hz=1000, speed_rpm=900)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="no run-to-failure run"):
        index_runs(tmp_path / "empty")
    r = _cli("index", str(data), "--runs", "--speed-rpm", "900", "--pattern", "{label}.npz")
    assert r.returncode == 2 and r.stderr.strip().endswith("--pattern: not with --runs (a run's snapshots are "
                                                           "listed from its files: give --fs-hz, --speed-rpm, "
                                                           "--bearing or --out)")
    assert len(r.stderr.strip().splitlines()) == 1
    r = _cli("index", str(data))
    assert r.returncode == 2 and "--pattern is required (or --runs" in r.stderr
    r = _cli("index", str(data), "--runs", "--speed-rpm", "900", "--out", str(tmp_path / "i.csv"))
    assert r.returncode == 0 and "3 snapshots of 1 run (pumpA)" in r.stderr
    with pytest.raises(ConfigError, match="no 'run' column"):
        (tmp_path / "plain.csv").write_text("path,label,fs_hz,speed_rpm\nx.npz,normal,1000,60\n")
        runs.runs_from_index(tmp_path / "plain.csv")


def test_the_index_carries_each_run_s_speed_and_load_into_its_runs(tmp_path):
    _npz(tmp_path / "pumpA.npz", 6)
    _npz(tmp_path / "Bearing2_1.npz", 4, seed=1)
    idx = index_runs(tmp_path, fs_hz=2000.0, speed_rpm=1650.0, load_n=4200.0, out=tmp_path / "i.csv")
    assert "load_n" in RUN_COLUMNS and {r.extra["load_n"] for r in idx.rows} == {4200.0}
    with open(tmp_path / "i.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {(r["run"], r["speed_rpm"], r["load_n"]) for r in rows} == {("pumpA", "1650.0", "4200.0"),
                                                                         ("Bearing2_1", "1650.0", "4200.0")}
    got = {r.run_id: r for r in runs.runs_from_index(tmp_path / "i.csv")}
    assert (got["pumpA"].speed_rpm, got["pumpA"].load_n, got["pumpA"].condition) == (1650.0, 4200.0, (1650.0, 4200.0))
    # no --load-n: a PRONOSTIA name still gives its load, another run's column is empty
    index_runs(tmp_path, fs_hz=2000.0, speed_rpm=1650.0, out=tmp_path / "j.csv")
    got = {r.run_id: r for r in runs.runs_from_index(tmp_path / "j.csv")}
    assert got["pumpA"].speed_rpm == 1650.0 and got["pumpA"].load_n is None and got["pumpA"].condition is None
    assert got["Bearing2_1"].condition == (1650.0, 4200.0)
    # the CLI option
    res = _cli("index", str(tmp_path), "--runs", "--fs-hz", "2000", "--speed-rpm", "1650", "--load-n", "4200",
               "--out", str(tmp_path / "k.csv"))
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "k.csv").read_bytes() == (tmp_path / "i.csv").read_bytes()


def test_load_refusals_are_one_line(tmp_path):
    _npz(tmp_path / "Bearing1_1.npz", 3)
    with pytest.raises(ConfigError, match=r"Bearing1_1\.npz: --load-n 3000, but Bearing1_1 ran under 4000 N"):
        index_runs(tmp_path, fs_hz=2000.0, load_n=3000.0)
    with pytest.raises(ConfigError, match=r"--load-n -1: must be a radial load in N > 0"):
        index_runs(tmp_path, fs_hz=2000.0, load_n=-1)
    (tmp_path / "idx.csv").write_text(
        "path,label,fs_hz,speed_rpm,run,t_s,snapshot,load_n\n"
        "Bearing1_1.npz,unknown,2000,1800,r,0,0,4000\nBearing1_1.npz,unknown,2000,1800,r,10,1,5000\n")
    with pytest.raises(ConfigError, match=r"run r lists 2 values of load_n"):
        runs.runs_from_index(tmp_path / "idx.csv")
    res = _cli("index", str(tmp_path), "--pattern", "{label}_{x}.npz", "--load-n", "4000")
    assert res.returncode == 2
    assert res.stderr.strip() == "faultgen: error: --load-n: an option of --runs (the load of run-to-failure runs)"
