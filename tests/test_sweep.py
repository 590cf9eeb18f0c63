"""`faultgen sweep` and `faultgen inspect`: determinism across backends, resume after kill -9, verification,
one-line config errors, and the sweep-config semantics (grids, ranges, zip, cases, draws, seeds).

Records are tiny (0.05 s at 12 kHz, 0.01 s settle) so that the whole file runs in well under a minute.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from generator import cli
from generator import corpus as sweep
from generator.io import manifest
from generator.params import FAULT_TYPES
from generator.io import file_sha256, read_records

ROOT = Path(__file__).resolve().parents[1]

TINY = """
name = "tiny"
seed = 11
shard_size = 3
repeats = 2
records = 1

[static]
signal.duration_s = 0.05
signal.fs_hz = 12000
model.settle_s = 0.01

[sweep]
signal.snr_db = {uniform = [10, 30]}

[sweep.zip]
operating.speed_rpm = [1797, 1730]
operating.radial_load_n = [300, 900]
"""
PAPER_CASES = """
[[sweep.cases]]
fault.type = "none"

[[sweep.cases]]
fault.type = "outer_race"
fault.size_mm = [0.2, 0.4]
"""
CWRU_CASE = """
# the general kernel (housing and sensor resonance, slip, a ball pit): configs/cwru_ball.toml's physics
[[sweep.cases]]
bearing.preset = "cwru-6205-2rs"
fault.type = "ball"
fault.size_mm = 0.5334
fault.depth_mm = 0.28
model.mass_kg = 3.0
model.clearance_um = -0.3
model.friction_coefficient = 0.0015
model.slip_percent = 1.0
transfer.housing = true
transfer.resonance_hz = 3400
transfer.resonance_damping_ratio = 0.06
"""
TINY = TINY + PAPER_CASES + CWRU_CASE
# 2 operating points x (1 healthy + 2 outer-race sizes + 1 CWRU ball) x 2 repeats = 16 records in
# 6 shards of 3 (the last holds 1); records 12-15 are the CWRU ball case
N_TINY = 16
N_SHARDS = 6


def write(tmp_path: Path, text: str, name: str = "cfg.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def faultgen(*args) -> int:
    return cli.main([str(a) for a in args])


def sha256_of(path: Path) -> str:
    """A file's SHA-256 by hashlib over its whole bytes (independent of generator.io.file_sha256)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def digest(folder: Path) -> dict[str, str]:
    """sha256 of every file in the folder (shards, manifest, any leftover)."""
    return {p.name: sha256_of(p) for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def tiny_cfg(tmp_path_factory) -> Path:
    return write(tmp_path_factory.mktemp("cfg"), TINY)


@pytest.fixture(scope="module")
def reference(tiny_cfg, tmp_path_factory) -> Path:
    """The tiny corpus, serial (--jobs 1, in this process)."""
    out = tmp_path_factory.mktemp("ref") / "corpus"
    assert faultgen("sweep", tiny_cfg, "--out", out, "--quiet") == 0
    return out


# --- the corpus -----------------------------------------------------------------------------------

def test_reference_corpus_follows_the_plan(tiny_cfg, reference):
    doc = manifest.read_manifest(reference)
    assert doc["complete"] and doc["records"] == N_TINY and len(doc["shards"]) == N_SHARDS
    assert sorted(p.name for p in reference.iterdir()) == ["manifest.json"] + [manifest.shard_name(i)
                                                                                for i in range(N_SHARDS)]
    indices, seeds, kinds = [], [], []
    for entry in doc["shards"]:
        path = reference / entry["file"]
        assert entry["bytes"] == path.stat().st_size and entry["sha256"] == sha256_of(path)
        rec = read_records(path)
        assert rec["signal"].shape == (entry["records"], 2, 600) and rec["signal"].dtype == np.float32
        kinds += [(b, f) for b, f in zip(rec["params"]["bearing"], rec["params"]["fault_type"])]
        assert list(rec["params"]["record_index"]) == list(range(entry["record_start"], entry["record_stop"]))
        assert rec["attrs"]["config_sha256"] == doc["config_sha256"]
        assert json.loads(rec["attrs"]["config_json"]) == doc["config"]
        indices += list(rec["params"]["record_index"])
        seeds += list(rec["params"]["seed"])
    assert indices == list(range(N_TINY))
    assert seeds == [sweep.record_seed(11, i) for i in range(N_TINY)]
    expected = np.random.SeedSequence(11, spawn_key=(5,)).generate_state(1, np.uint64)[0] >> np.uint64(1)
    assert seeds[5] == int(expected)
    assert len(set(seeds)) == N_TINY
    assert kinds[12:] == [("cwru-6205-2rs", "ball")] * 4 and ("cwru-6205-2rs", "ball") not in kinds[:12]
    # records 0-11 run on the paper's fast kernel, the CWRU case on the general one: the byte-identity
    # tests below (backends, shard sizes, kill -9) cover both kernels
    from generator import simulator
    from generator.config import Config

    pl = sweep.plan(sweep.load_spec(tiny_cfg))
    assert ([simulator.prepare(Config.from_flat(pl.record_config(i))).paper_compatible for i in (0, 11, 12, 15)]
            == [True] * 2 + [False] * 2)


@pytest.mark.parametrize("backend", ["fork", "loky"])
def test_jobs_2_gives_the_same_bytes(backend, tiny_cfg, reference, tmp_path):
    if backend == "fork" and sys.platform != "linux":
        pytest.skip("fork workers are for Linux")
    out = tmp_path / "jobs2"
    assert faultgen("sweep", tiny_cfg, "--out", out, "--jobs", 2, "--backend", backend, "--quiet") == 0
    assert digest(out) == digest(reference)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_bytes(tiny_cfg, reference, tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "dask"
    assert faultgen("sweep", tiny_cfg, "--out", out, "--jobs", 2, "--backend", "dask", "--quiet") == 0
    assert digest(out) == digest(reference)


def test_records_do_not_depend_on_the_shard_size(tiny_cfg, reference, tmp_path):
    out = tmp_path / "k5"
    assert faultgen("sweep", tiny_cfg, "--out", out, "--shard-size", 5, "--quiet") == 0
    assert [e["records"] for e in manifest.read_manifest(out)["shards"]] == [5, 5, 5, 1]

    def by_index(folder):
        sig, params = {}, {}
        for path in sorted(folder.glob("shard-*.h5")):
            rec = read_records(path)
            for j, i in enumerate(rec["params"]["record_index"]):
                sig[int(i)] = rec["signal"][j]
                params[int(i)] = {k: v[j] for k, v in rec["params"].items()}
        return sig, params

    (sig_a, par_a), (sig_b, par_b) = by_index(reference), by_index(out)
    assert sorted(sig_a) == sorted(sig_b) == list(range(N_TINY))
    for i in sig_a:
        assert np.array_equal(sig_a[i], sig_b[i])
        assert {k: str(v) for k, v in par_a[i].items()} == {k: str(v) for k, v in par_b[i].items()}


def wait_for_the_folder_lock(folder: Path, timeout_s: float = 20.0) -> None:
    """Until no process holds the sweep's flock on ``folder`` (a SIGKILLed process group's members die
    one by one; the resume would be refused while one still holds it)."""
    import fcntl

    fd = os.open(folder, os.O_RDONLY)
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                fcntl.flock(fd, fcntl.LOCK_UN)
                return
            except BlockingIOError:
                assert time.monotonic() < deadline, f"{folder} is still locked {timeout_s} s after the kill"
                time.sleep(0.05)
    finally:
        os.close(fd)


def test_kill_9_then_resume_gives_the_uninterrupted_corpus(tmp_path):
    # the CWRU case first, so that the killed run's workers simulate general-kernel records
    text = TINY.replace(PAPER_CASES + CWRU_CASE, CWRU_CASE + PAPER_CASES)
    cfg = write(tmp_path, text.replace("shard_size = 3", "shard_size = 1").replace("repeats = 2", "repeats = 4"))
    ref = tmp_path / "ref"
    assert faultgen("sweep", cfg, "--out", ref, "--quiet") == 0
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "generator", "sweep", str(cfg), "--out", str(out), "--quiet",
                             "--jobs", "2"],
                            cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while len(list(out.glob("shard-*.h5"))) < 4 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep's own process group, started above
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the sweep finished before it could be killed"
    wait_for_the_folder_lock(out)  # the killed workers' exits may lag the driver's by a moment
    doc = manifest.read_manifest(out)
    assert doc is None or not doc["complete"]
    # what an interrupted write can leave behind, placed deliberately (what the kill's timing left comes
    # on top): a stale temporary, and a shard file the manifest does not list, cut short.  The last shard
    # was not reached (4 of 32 were done); its file is the first half of the right bytes.
    (out / ".tmp-shard-00019.h5.x1y2z3").write_bytes(b"half a shard")
    last = manifest.shard_name(2 * N_TINY - 1)
    assert not (out / last).exists()
    (out / last).write_bytes((ref / last).read_bytes()[: (ref / last).stat().st_size // 2])
    listed = {e["file"] for e in (doc or {}).get("shards", [])}
    unlisted = sorted(p for p in out.glob("shard-*.h5") if p.name not in listed and p.name != last)
    if unlisted:  # a shard published after the manifest's last write: cut it short too
        unlisted[-1].write_bytes(unlisted[-1].read_bytes()[:100])
    assert faultgen("sweep", cfg, "--out", out, "--quiet") == 0
    assert digest(out) == digest(ref)


def test_resume_redoes_listed_shards_that_were_cut_short_or_deleted(tiny_cfg, reference, monkeypatch, tmp_path,
                                                                    capsys):
    """A resumed sweep adopts a listed shard only while its file is there with the listed bytes: one cut
    short and one deleted since are simulated again, each named in one warning line, the intact one is kept
    as it is."""
    _failing_simulate(monkeypatch, 10)  # the sweep stops in shard 3, after publishing shards 0-2
    out = tmp_path / "resume"
    assert faultgen("sweep", tiny_cfg, "--out", out, "--quiet") == 1
    doc = manifest.read_manifest(out)
    assert not doc["complete"] and [e["index"] for e in doc["shards"]] == [0, 1, 2]
    monkeypatch.undo()
    cut, gone, kept = (out / manifest.shard_name(i) for i in range(3))
    cut.write_bytes(cut.read_bytes()[: cut.stat().st_size // 2])
    gone.unlink()
    kept_stat = kept.stat()
    import generator.simulator as simulate_module

    real, seeds = simulate_module.simulate, []
    monkeypatch.setattr(simulate_module, "simulate", lambda cfg: seeds.append(cfg.seed) or real(cfg))
    cut_size, listed_size = cut.stat().st_size, doc["shards"][0]["bytes"]
    capsys.readouterr()
    assert faultgen("sweep", tiny_cfg, "--out", out, "--quiet") == 0
    assert capsys.readouterr().err.splitlines() == [
        f"faultgen: warning: {cut}: cut short ({cut_size} of {listed_size} bytes); simulated again",
        f"faultgen: warning: {gone}: listed in the manifest but missing; simulated again"]
    assert digest(out) == digest(reference)
    again = sorted(i for i in range(N_TINY) if sweep.record_seed(11, i) in seeds)
    assert again == [0, 1, 2, 3, 4, 5] + list(range(9, N_TINY))  # shards 0, 1 and 3-5
    assert (kept.stat().st_ino, kept.stat().st_mtime_ns) == (kept_stat.st_ino, kept_stat.st_mtime_ns)


def overwrite_a_float(path: Path, value: float = 3e38) -> None:
    """One float32 in the middle of the shard's signal data overwritten in place: the file keeps its size."""
    import h5py

    with h5py.File(path, "r") as f:  # where the signal's (contiguous) data start
        offset, size = f["signal"].id.get_offset(), f["signal"].id.get_storage_size()
    with open(path, "r+b") as fh:
        fh.seek(offset + size // 8 * 4)
        fh.write(np.float32(value).tobytes())


def test_resume_checks_every_listed_shard_against_its_sha256(tiny_cfg, reference, monkeypatch, tmp_path, capsys):
    """A listed shard changed in place without changing its size (one float of its signal set to 3e38) is
    not trusted by a rerun: one warning line names it, it alone is simulated again, into the same bytes."""
    out = tmp_path / "changed"
    shutil.copytree(reference, out)
    bad = out / manifest.shard_name(2)
    overwrite_a_float(bad)
    assert bad.stat().st_size == (reference / bad.name).stat().st_size
    assert sha256_of(bad) != sha256_of(reference / bad.name)
    import generator.simulator as simulate_module

    real, seeds = simulate_module.simulate, []
    monkeypatch.setattr(simulate_module, "simulate", lambda cfg: seeds.append(cfg.seed) or real(cfg))
    capsys.readouterr()
    assert faultgen("sweep", tiny_cfg, "--out", out, "--quiet") == 0
    assert capsys.readouterr().err == (f"faultgen: warning: {bad}: its bytes differ from the manifest's sha256; "
                                       "simulated again\n")
    assert digest(out) == digest(reference)
    assert sorted(i for i in range(N_TINY) if sweep.record_seed(11, i) in seeds) == [6, 7, 8]  # shard 2's


def test_a_finished_corpus_rerun_writes_nothing(tiny_cfg, reference, monkeypatch, tmp_path, capsys):
    """A complete corpus of the same config needs no write: the rerun says so and exits 0, even where
    every write fails (a read-only filesystem; the real one: test_failure_modes.py)."""
    out = tmp_path / "done"
    shutil.copytree(reference, out)
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}

    def read_only(path):
        raise OSError(30, "Read-only file system", str(path))

    monkeypatch.setattr(manifest, "atomic_path", read_only)
    capsys.readouterr()
    assert faultgen("sweep", tiny_cfg, "--out", out) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"{out}: complete already, nothing to do: {N_TINY} of {N_TINY} records in {N_SHARDS} "
                           "shards, each matching its sha256 in ")
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    assert digest(out) == digest(reference)


def test_file_sha256_reads_every_chunk(reference, tmp_path):
    """The manifest's hash of a file bigger than the hash's read chunk, and of a real shard read in many
    small chunks (the last one short), against hashlib over the whole bytes."""
    from generator.io.hashing import CHUNK_BYTES

    big = tmp_path / "big.bin"
    big.write_bytes(np.random.default_rng(0).bytes(2 * CHUNK_BYTES + 12345))
    assert file_sha256(big) == sha256_of(big)
    shard = reference / manifest.shard_name(0)
    assert shard.stat().st_size % 4096 and file_sha256(shard, chunk=4096) == sha256_of(shard)
    empty = tmp_path / "empty"
    empty.write_bytes(b"")
    assert file_sha256(empty) == hashlib.sha256(b"").hexdigest()


def test_a_different_config_into_the_same_folder_is_refused(tiny_cfg, reference, tmp_path, capsys):
    out = tmp_path / "corpus"
    shutil.copytree(reference, out)
    before = digest(out)
    assert faultgen("sweep", tiny_cfg, "--out", out, "--quiet") == 0  # same config: nothing to do
    assert digest(out) == before
    other = write(tmp_path, TINY.replace("seed = 11", "seed = 12"), "other.toml")
    capsys.readouterr()
    assert faultgen("sweep", other, "--out", out, "--quiet") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "different config" in err and "--overwrite" in err
    assert digest(out) == before
    assert faultgen("sweep", other, "--out", out, "--shard-size", 6, "--overwrite", "--quiet") == 0
    doc = manifest.read_manifest(out)
    assert doc["config"]["seed"] == 12 and len(doc["shards"]) == 3
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "shard-00000.h5", "shard-00001.h5",
                                                     "shard-00002.h5"]


def test_a_folder_with_other_files_is_refused(tiny_cfg, tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert faultgen("sweep", tiny_cfg, "--out", tmp_path, "--quiet") == 2
    assert "not empty" in capsys.readouterr().err and (tmp_path / "notes.txt").exists()


# --- failed records --------------------------------------------------------------------------------

def _failing_simulate(monkeypatch, *bad_indices: int):
    import generator.simulator as simulate_module

    real = simulate_module.simulate
    bad_seeds = {sweep.record_seed(11, i) for i in bad_indices}

    def simulate(cfg):
        if cfg.seed in bad_seeds:
            raise simulate_module.SimulationError("unstable integration (test)")
        return real(cfg)

    monkeypatch.setattr(simulate_module, "simulate", simulate)


def test_failed_record_is_listed_and_skipped(tiny_cfg, monkeypatch, tmp_path, capsys):
    _failing_simulate(monkeypatch, 4)
    out = tmp_path / "skip"
    assert faultgen("sweep", tiny_cfg, "--out", out, "--on-error", "skip", "--quiet") == 1
    assert "1 record(s) failed" in capsys.readouterr().err
    doc = manifest.read_manifest(out)
    assert doc["complete"] and doc["records"] == N_TINY - 1
    assert doc["failed"] == [{"record_index": 4, "shard_index": 1, "reason": "unstable integration (test)",
                              "params": {"signal.snr_db": doc["failed"][0]["params"]["signal.snr_db"],
                                         "operating.speed_rpm": 1797.0, "operating.radial_load_n": 300.0,
                                         "fault.type": "outer_race", "fault.size_mm": 0.2}}]
    assert list(read_records(out / "shard-00001.h5")["params"]["record_index"]) == [3, 5]
    assert faultgen("inspect", out) == 0
    assert "record 4: unstable integration (test)" in capsys.readouterr().out


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_failed_record_stops_the_sweep_and_a_rerun_retries_it(jobs, tiny_cfg, reference, monkeypatch, tmp_path,
                                                              capsys):
    """With --jobs 2 (fork) the shards still running when the sweep stops are published after the driver's
    loop ended: they are listed (their sha256 checked against their task's result) or removed, never left
    in the folder outside the manifest."""
    _failing_simulate(monkeypatch, 7)
    out = tmp_path / "fail"
    assert faultgen("sweep", tiny_cfg, "--out", out, "--quiet", "--jobs", jobs, "--backend", "fork") == 1
    doc = manifest.read_manifest(out)
    assert not doc["complete"] and [f["record_index"] for f in doc["failed"]] == [7]
    assert 2 not in {e["index"] for e in doc["shards"]}
    assert sorted(p.name for p in out.iterdir()) == sorted([manifest.MANIFEST] + [e["file"] for e in doc["shards"]])
    assert manifest.verify(out) == [f"incomplete: {len(doc['shards'])} of {N_SHARDS} shards "
                                    "(rerun the same faultgen sweep command to finish)"]
    monkeypatch.undo()
    assert faultgen("sweep", tiny_cfg, "--out", out, "--quiet") == 0
    assert digest(out) == digest(reference)


def test_tasks_return_metadata_only(tiny_cfg, tmp_path):
    spec = sweep.load_spec(tiny_cfg)
    pl = sweep.plan(spec)
    task = sweep.ShardTask(str(tmp_path), 0, 0, 3, tuple(pl.record_config(i) for i in range(3)),
                           sweep.spec_json(spec), "fail")
    res = sweep.run_shard(task)
    assert res["published"] and res["records"] == 3
    assert all(isinstance(v, (int, float, str, bool, list, type(None))) for v in res.values())


# --- inspect --verify ------------------------------------------------------------------------------

def test_verify_passes_on_a_clean_corpus(reference, tmp_path, capsys):
    plot = tmp_path / "coverage.png"
    assert faultgen("inspect", reference, "--verify", "--plot", plot) == 0
    text = capsys.readouterr().out
    assert "16 records in 6 shards (complete)" in text and "verify: OK" in text
    assert "records per class:\n    normal      4\n    outer_race  8\n" in text and "    ball        4\n" in text
    assert "defect_size_mm [mm]: 0: 4, 0.2: 4, 0.4: 4, 0.5334: 4" in text
    assert "speed_rpm [rpm]: 1730: 8, 1797: 8" in text
    assert plot.stat().st_size > 10_000


def test_verify_names_corrupted_truncated_missing_and_extra_shards(reference, tmp_path, capsys):
    out = tmp_path / "damaged"
    shutil.copytree(reference, out)
    import h5py

    with h5py.File(out / "shard-00000.h5", "r") as f:  # where the signal's (contiguous) data start
        offset, size = f["signal"].id.get_offset(), f["signal"].id.get_storage_size()
    data = bytearray((out / "shard-00000.h5").read_bytes())
    data[offset + size // 2] ^= 0xFF  # one flipped byte inside the signal
    (out / "shard-00000.h5").write_bytes(bytes(data))
    (out / "shard-00001.h5").write_bytes((out / "shard-00001.h5").read_bytes()[:-500])
    (out / "shard-00002.h5").unlink()
    shutil.copy(out / "shard-00003.h5", out / "shard-00099.h5")
    capsys.readouterr()
    assert faultgen("inspect", out, "--verify") == 1
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("verify: ")]
    assert lines[0] == "verify: corrupted: shard-00000.h5 (sha256 differs from the manifest)"
    assert lines[1].startswith("verify: truncated: shard-00001.h5 (")
    assert lines[2] == "verify: missing: shard-00002.h5"
    assert lines[3] == "verify: extra: shard-00099.h5 (not in the manifest)"
    assert lines[4] == "verify: FAILED (4 problems)"
    assert faultgen("inspect", out / "shard-00003.h5", "--verify") == 0
    assert faultgen("inspect", out / "shard-00000.h5", "--verify") == 1


def test_inspect_a_single_shard(reference, capsys):
    assert faultgen("inspect", reference / "shard-00000.h5") == 0
    text = capsys.readouterr().out
    assert "3 records" in text and "2 channels (x, y) x 600 samples at 12000 Hz (0.05 s)" in text


# --- config errors: one line each, exit 2 ---------------------------------------------------------

BASE = "seed = 1\n[static]\nsignal.duration_s = 0.05\nsignal.fs_hz = 12000\nmodel.settle_s = 0.01\n"
ERRORS = [
    ("[sweep]\noperating.sped_rpm = [1, 2]", "sweep.operating.sped_rpm: unknown key (did you mean 'operating.speed_rpm'?)"),
    ("[sweep]\noperating.speed_rpm = [1000, -5]", "sweep.operating.speed_rpm: operating.speed_rpm = -5: must be a number > 0 and <= 60000 rpm"),
    ("[sweep]\nfault.type = ['none', 'outer_race']\nfault.size_mm = [0.2, 0.4]",
     "sweep point 0 (fault.type='none', fault.size_mm=0.2): fault.size_mm = 0.2: must be 0 for a healthy bearing "
     "(fault.type = 'none')"),
    ("[sweep]\nfault.type = ['outer_race']\nfault.size_mm = [0.2, 9.0]",
     "sweep point 1 (fault.type='outer_race', fault.size_mm=9.0): fault.size_mm = 9 mm is not smaller than the ball"),
    ("[sweep]\nsignal.fs_hz = [12000, 24000]", "sweep.signal.fs_hz: signal.fs_hz cannot be swept"),
    ("[sweep]\nsignal.duration_s = [1, 2]", "sweep.signal.duration_s: signal.duration_s cannot be swept"),
    ("[sweep]\nsignal.snr_db = {uniform = [10, 0]}", "sweep.signal.snr_db.uniform = [10, 0]: must be [low, high] with low < high"),
    ("[sweep]\nsignal.snr_db = {uniform = [0, 10]}", "records: random draws (signal.snr_db) need `records = N`"),
    ("[sweep]\noperating.speed_rpm = {start = 1000, stop = 2000}", "a range is {start, stop, num}"),
    ("[sweep.zip]\noperating.speed_rpm = [1797, 1772]\noperating.radial_load_n = [0, 1, 2]",
     "sweep.zip: zipped lists must have the same length"),
    ("[sweep]\noperating.speed_rpm = [1, 2]\n[[sweep.cases]]\noperating.speed_rpm = [3]",
     "sweep.cases[0].operating.speed_rpm: operating.speed_rpm is swept both in [sweep] and in this case"),
    ("[static.operating]\nspeed_rpm = 5\n[sweep]\noperating.speed_rpm = [1, 2]",
     "static.operating.speed_rpm: operating.speed_rpm is also swept"),
    ("[static.fault]\ntype = 'outer_race'", "sweep point 0 (static keys only): fault.size_mm = 0.0: must be > 0"),
    ("[sweep]\nfault.type = {choice = ['none', 'inner']}", "sweep.fault.type: fault.type = 'inner': must be 'none', or distinct ones of"),
    ("[sweep]\nrepeats = 3", "sweep.repeats: repeats is a top-level key; write it before the first [table]"),
    ("[operating]\nspeed_rpm = 5", "operating: unknown sweep-config key ([static] and [sweep] hold the registry keys)"),
]


@pytest.mark.parametrize("snippet, message", ERRORS, ids=[m.split(":")[0] for _, m in ERRORS])
def test_config_errors_are_one_line_with_exit_2(snippet, message, tmp_path, capsys):
    cfg = write(tmp_path, BASE + snippet)
    assert faultgen("sweep", cfg, "--out", tmp_path / "out", "--quiet") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"faultgen: error: {cfg}: ") and message in err, err
    assert not (tmp_path / "out" / "manifest.json").exists()


def test_top_level_typos_and_bad_options(tmp_path, capsys):
    cfg = write(tmp_path, "repeat = 3\n" + BASE)
    assert faultgen("sweep", cfg, "--quiet") == 2
    assert "repeat: unknown sweep-config key (did you mean 'repeats'?)" in capsys.readouterr().err
    cfg = write(tmp_path, BASE)
    assert faultgen("sweep", cfg, "--out", tmp_path / "o", "--scheduler", "tcp://x:1", "--backend", "loky") == 2
    assert capsys.readouterr().err == "faultgen: error: --scheduler needs --backend dask\n"


def test_set_fixes_static_keys_and_replaces_top_level_keys():
    smoke = ROOT / "configs/smoke.toml"
    spec = sweep.load_spec(smoke, ["signal.duration_s=0.05", "operating.radial_load_n=300", "seed=7",
                                   "name=smoke_b", "model.slip_percent=1.5"])
    base = sweep.load_spec(smoke)
    assert (spec.seed, spec.name) == (7, "smoke_b") and (base.seed, base.name) == (0, "smoke")
    assert spec.static["signal.duration_s"] == 0.05 and spec.static["operating.radial_load_n"] == 300
    assert spec.static["model.slip_percent"] == 1.5 and spec.static["bearing.preset"] == "cwru-6205-2rs"
    assert sweep.plan(spec).length == 600 and sweep.plan(spec).n_records == sweep.plan(base).n_records
    assert sweep.spec_sha256(spec) != sweep.spec_sha256(base)


@pytest.mark.parametrize("override, message", [
    ("operating.sped_rpm=5", "unknown key (did you mean 'operating.speed_rpm'?)"),
    ("operating.speed_rpm=1000", "--set operating.speed_rpm: operating.speed_rpm is swept in [sweep]; a --set fixes "
     "[static] keys only"),
    ("signal.fs_hz", "--set 'signal.fs_hz': expected SECTION.KEY=VALUE"),
    ("model.slip_percent=50", "model.slip_percent"),
])
def test_set_errors_are_one_line_with_exit_2(override, message, tmp_path, capsys):
    out = tmp_path / "out"
    assert faultgen("sweep", ROOT / "configs/smoke.toml", "--set", override, "--out", out, "--quiet") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("faultgen: error: ") and message in err, err
    assert not out.exists()


@pytest.mark.parametrize("key", ["operating.speed_rpm", "signal.snr_db"])
def test_set_of_a_zipped_or_drawn_key_names_the_set(key, tmp_path, capsys):
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY)
    assert faultgen("sweep", cfg, "--dry-run", "--set", f"{key}=1000") == 2
    err = capsys.readouterr().err
    assert err == (f"faultgen: error: {cfg}: --set {key}: {key} is swept in [sweep]; a --set fixes [static] keys only "
                   "(edit [sweep] to change what is swept)\n"), err


def test_dry_run_with_set(capsys):
    assert faultgen("sweep", ROOT / "configs/smoke.toml", "--set", "signal.duration_s=0.2", "--dry-run") == 0
    assert "2400 samples at 12000 Hz" in capsys.readouterr().out


# --- sweep-config semantics (planning only: nothing is simulated) ---------------------------------

def plan_of(text: str, top: str = "") -> sweep.Plan:
    return sweep.plan(sweep.parse_spec(tomllib.loads(top + "\n" + BASE + text)))


def test_grid_range_zip_cases_and_repeats_in_order():
    pl = plan_of("""
[sweep]
operating.radial_load_n = {start = 100, stop = 300, num = 3}
[sweep.zip]
operating.speed_rpm = [1797, 1730]
signal.snr_db = [20, 10]
[[sweep.cases]]
fault.type = "none"
[[sweep.cases]]
fault.type = "outer_race"
fault.size_mm = [0.2, 0.4]
repeats = 2
""")
    # case 0: 3 loads x 2 zipped pairs x 1 repeat; case 1: 3 x 2 x 2 sizes x 2 repeats
    assert pl.n_records == 6 + 24
    first = [pl.point_of(i) for i in range(3)]
    assert first[0] == {"operating.radial_load_n": 100.0, "operating.speed_rpm": 1797.0, "signal.snr_db": 20.0,
                        "fault.type": "none"}
    assert first[1]["operating.speed_rpm"] == 1730.0 and first[1]["signal.snr_db"] == 10.0
    assert first[2]["operating.radial_load_n"] == 200.0
    assert pl.point_of(6) == pl.point_of(7) and pl.point_of(6)["fault.size_mm"] == 0.2
    assert pl.counts("fault.type") == {"none": 6, "outer_race": 24}
    assert pl.record_config(6)["seed"] != pl.record_config(7)["seed"]


def test_random_draws_are_reproducible_and_in_range():
    text = """
[sweep]
signal.snr_db = {loguniform = [1, 100]}
operating.radial_load_n = {uniform = [100, 1000]}
fault.position_deg = {choice = [0, 90, 180]}
"""
    a, b = plan_of(text, top="records = 50"), plan_of(text, top="records = 50")
    assert a.points == b.points and a.n_records == 50
    snr = np.array([p["signal.snr_db"] for p in a.points])
    assert snr.min() >= 1 and snr.max() <= 100 and len(set(snr)) == 50
    assert {p["fault.position_deg"] for p in a.points} == {0.0, 90.0, 180.0}
    other = sweep.plan(sweep.parse_spec(tomllib.loads("records = 50\n" + BASE.replace("seed = 1", "seed = 2") + text)))
    assert other.points != a.points


def test_on_invalid_skip_counts_and_lists_points():
    pl = plan_of("[sweep]\nfault.type = ['none', 'outer_race']\nfault.size_mm = [0, 0.3]", top="on_invalid = 'skip'")
    assert pl.n_records == 2 and [s["point"] for s in pl.skipped] == [1, 2]
    assert "healthy bearing" in pl.skipped[0]["reason"]


def test_equal_configs_written_differently_hash_the_same():
    a = sweep.parse_spec(tomllib.loads(BASE + "[sweep]\noperating.speed_rpm = [1000, 2000]"))
    b = sweep.parse_spec(tomllib.loads(
        BASE.replace("signal.fs_hz = 12000", "signal.fs_hz = 12000.0") + "[sweep.operating]\nspeed_rpm = [1000.0, 2000]"))
    assert sweep.spec_sha256(a) == sweep.spec_sha256(b)


def test_smoke_config_covers_every_fault_type_in_at_most_40_records():
    pl = sweep.plan(sweep.load_spec(ROOT / "configs/smoke.toml"))
    counts = pl.counts("fault.type")
    assert set(counts) == set(FAULT_TYPES) and pl.n_records <= 40
    assert len(set(counts.values())) == 1, "classes are balanced"


def test_default_config_plans_a_balanced_corpus():
    pl = sweep.plan(sweep.load_spec(ROOT / "configs/default.toml"))
    counts = pl.counts("fault.type")
    assert set(counts) == set(FAULT_TYPES) and len(set(counts.values())) == 1
    assert pl.fs_hz == 12000 and pl.length == 12000
    assert {p["operating.speed_rpm"] for p in pl.points} == {1797.0, 1772.0, 1750.0, 1730.0}


def test_a_shard_whose_records_all_fail_is_listed_as_empty(tiny_cfg, monkeypatch, tmp_path, capsys):
    from generator.ml.dataset import corpus_files

    _failing_simulate(monkeypatch, 3, 4, 5)
    out = tmp_path / "empty"
    assert faultgen("sweep", tiny_cfg, "--out", out, "--on-error", "skip", "--quiet") == 1
    doc = manifest.read_manifest(out)
    assert doc["complete"] and doc["records"] == N_TINY - 3 and [e["index"] for e in doc["shards"]] == [0, 2, 3, 4, 5]
    assert doc["empty_shards"] == [{"index": 1, "record_start": 3, "record_stop": 6, "failed": [3, 4, 5]}]
    assert [p.name for p in corpus_files(out)] == [manifest.shard_name(i) for i in (0, 2, 3, 4, 5)]
    before = digest(out)
    monkeypatch.undo()
    assert faultgen("sweep", tiny_cfg, "--out", out, "--quiet") == 1  # done: nothing is redone, failures stay
    assert digest(out) == before
    capsys.readouterr()
    assert faultgen("inspect", out, "--verify") == 0
    assert "failed records: 3" in capsys.readouterr().out


# --- progress by record ----------------------------------------------------------------------------

def _tasks(tiny_cfg, out_dir):
    spec = sweep.load_spec(tiny_cfg)
    pl = sweep.plan(spec)
    return [sweep.ShardTask(str(out_dir), i, *pl.shard_range(i),
                            tuple(pl.record_config(r) for r in range(*pl.shard_range(i))),
                            sweep.spec_json(spec), "fail") for i in range(pl.n_shards)]


@pytest.mark.parametrize("jobs, backend", [(1, "fork"), (2, "fork")])
def test_workers_count_every_finished_record(jobs, backend, tiny_cfg, tmp_path):
    ticks = []
    with sweep.workers(jobs, backend, tick=lambda: ticks.append(1)) as map_tasks:
        results = list(map_tasks(_tasks(tiny_cfg, tmp_path)))
        assert map_tasks.progress() == N_TINY == sum(r["records"] for r in results)
    if jobs == 1:
        assert len(ticks) == N_TINY  # the serial twin ticks after every record
    assert sweep.task.current_progress() is None  # restored on exit


def test_the_progress_bar_counts_records(tiny_cfg, tmp_path, capsys):
    assert faultgen("sweep", tiny_cfg, "--out", tmp_path / "c", "--jobs", "2") == 0
    err = capsys.readouterr().err
    assert f"{N_TINY}/{N_TINY}" in err


MIXED = """
name = "mixed"
seed = 1
shard_size = 2

[static]
signal.duration_s = 0.05
model.settle_s = 0.01

[[sweep.cases]]
signal.noise_rms = 0.0

[[sweep.cases]]
{second}
"""


def test_a_corpus_has_one_channel_layout(tmp_path, capsys):
    """sensor.angle_deg set at some points only would give shards of records with other channels than their
    shard says: refused before anything is simulated, naming both points."""
    cfg = tmp_path / "mixed.toml"
    cfg.write_text(MIXED.format(second="sensor.angle_deg = 90"))
    assert faultgen("sweep", cfg, "--out", tmp_path / "out", "--quiet") == 2
    err = capsys.readouterr().err
    assert err == (f"faultgen: error: {cfg}: sweep point 1 (sensor.angle_deg=90.0): channels cross, sensor, point 0's "
                   "are x, y (sensor.angle_deg set at some points only): a corpus has one channel layout; set it for "
                   "every point or for none\n"), err
    assert not (tmp_path / "out").exists()


def test_a_text_key_set_for_some_records_of_a_shard_is_empty_for_the_others(tmp_path):
    bg = tmp_path / "bg.npz"
    np.savez(bg, signal=np.random.default_rng(0).standard_normal(6000), fs_hz=12000.0)
    cfg = tmp_path / "mixed.toml"
    cfg.write_text(MIXED.format(second=f'signal.background_file = "{bg}"'))
    assert faultgen("sweep", cfg, "--out", tmp_path / "out", "--quiet") == 0
    rec = read_records(tmp_path / "out" / "shard-00000.h5")
    assert [str(v) for v in rec["params"]["background_file"]] == ["", str(bg)]


def test_one_thread_per_process_keeps_what_the_user_set(monkeypatch):
    """Each pool variable becomes 1, except one the user set (kept as given)."""
    from generator.threads import THREAD_VARS, one_thread_per_process

    for var in THREAD_VARS:
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "3")
    one_thread_per_process()
    assert {v: os.environ[v] for v in THREAD_VARS} == {v: "3" if v == "OPENBLAS_NUM_THREADS" else "1" for v in THREAD_VARS}


# --- background files ------------------------------------------------------------------------------

def _damaged_npz(kind: str, path: Path) -> None:
    """A background .npz cut short, with two bytes flipped in an array's header, or with ``fs_hz`` an array."""
    good = path.with_name("good.npz")
    np.savez(good, signal=np.ones(24000), fs_hz=12000.0)
    data = bytearray(good.read_bytes())
    if kind == "truncated":
        data = data[:len(data) // 2]
    elif kind == "flipped":
        data[70] ^= 0x55  # in the first array's .npy header: numpy's header parser raises tokenize.TokenError
        data[71] ^= 0x55
    else:
        np.savez(path, signal=np.ones(24000), fs_hz=np.array([12000.0, 1.0]))
        return
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("kind, reason", [
    ("truncated", "cannot read t.npz (not a zip archive: truncated, damaged or not written by numpy.savez)"),
    ("flipped", "cannot read t.npz (damaged: an array header does not parse)"),
    ("fs_array", "t.npz: 'fs_hz' must be one positive sample rate in Hz, got an array of shape (2,)"),
])
def test_a_damaged_background_file_is_one_line_with_exit_2(kind, reason, tmp_path, monkeypatch, capsys):
    """A damaged .npz raised zipfile.BadZipFile, tokenize.TokenError or TypeError (a traceback, exit 1) in
    simulate and in a sweep's planning; now one line naming the key and the file, exit 2, nothing written."""
    monkeypatch.chdir(tmp_path)
    _damaged_npz(kind, tmp_path / "t.npz")
    assert faultgen("simulate", ROOT / "configs/cwru_ball.toml", "--out", "o.h5", "--set", "signal.duration_s=0.1",
                    "--set", 'signal.background_file="t.npz"') == 2
    assert capsys.readouterr().err == f"faultgen: error: signal.background_file: {reason}\n"
    cfg = write(tmp_path, MIXED.format(second='signal.background_file = "t.npz"'))
    assert faultgen("sweep", cfg, "--out", "out", "--quiet") == 2
    assert capsys.readouterr().err == (f"faultgen: error: {cfg}: sweep point 1 (signal.background_file='t.npz'): "
                                       f"signal.background_file: {reason} (on_invalid = \"skip\" skips such points)\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cfg.toml", "good.npz", "t.npz"]


def test_a_missing_background_file_says_where_it_was_looked_for(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert faultgen("simulate", ROOT / "configs/cwru_ball.toml", "--out", "o.h5", "--set", "signal.duration_s=0.1",
                    "--set", 'signal.background_file="bg.npz"') == 2
    assert capsys.readouterr().err == ("faultgen: error: signal.background_file: no such file bg.npz (a relative path "
                                       f"is read from the current folder, {tmp_path})\n")


BG_SWEEP = """
name = "bg"
seed = 1
shard_size = 1
repeats = 3

[static]
signal.duration_s = 0.05
model.settle_s = 0.01
signal.background_file = "bgA.npz"
"""


def test_a_resume_after_the_background_file_changed_is_refused(tmp_path, monkeypatch, capsys):
    """The background file's contents are part of the corpus's config (``input_files`` in what is hashed):
    rewritten with other data, a shard deleted, the same command rerun, the sweep completed the corpus with
    records of the new data (a mixed corpus that inspect --verify passed).  Now it is refused, nothing
    written; with the file restored the resume gives the uninterrupted corpus."""
    monkeypatch.chdir(tmp_path)

    def background(seed):
        np.savez("bgA.npz", signal=np.random.default_rng(seed).standard_normal(24000), fs_hz=12000.0)
        return sha256_of(tmp_path / "bgA.npz")

    first = background(0)
    cfg = write(tmp_path, BG_SWEEP)
    assert faultgen("sweep", cfg, "--out", "c", "--quiet") == 0
    doc = manifest.read_manifest(tmp_path / "c")
    assert doc["config"]["input_files"] == {"bgA.npz": first}
    assert json.loads(read_records(tmp_path / "c" / "shard-00000.h5")["attrs"]["config_json"]) == doc["config"]
    whole = digest(tmp_path / "c")
    second = background(1)
    (tmp_path / "c" / "shard-00001.h5").unlink()
    left = digest(tmp_path / "c")
    assert faultgen("sweep", cfg, "--out", "c", "--quiet") == 2
    assert capsys.readouterr().err == (f"faultgen: error: c holds a corpus made from other input data: bgA.npz has "
                                       f"changed since (sha256 {first[:12]}... then, {second[:12]}... now); restore "
                                       "the file, or use --overwrite to replace the corpus or choose another --out\n")
    assert digest(tmp_path / "c") == left
    assert background(0) == first
    assert faultgen("sweep", cfg, "--out", "c", "--quiet") == 0
    assert digest(tmp_path / "c") == whole


def test_a_config_without_input_files_hashes_as_before():
    """``input_files`` is in the hashed config only where a key names a file: other corpora keep their hash,
    the one the code before it gave (commit 8552f90, computed there)."""
    spec = sweep.with_input_files(sweep.load_spec(ROOT / "configs/smoke.toml"))
    assert spec.input_files == () and "input_files" not in spec.to_json()
    assert sweep.spec_sha256(spec) == "49818eaa884d6a203a3f434d0201c0eb6042efd3c26563d5c3b561f7411925ac"
    spec = sweep.with_input_files(sweep.load_spec(ROOT / "configs/cwru_sim2real.toml"))
    assert sweep.spec_sha256(spec) == "98bb2abfa7e4192dcf9a51ff7e2d6b70da4609cf9e79eccecb7919d1e4ddcc13"


def test_a_corpus_from_before_input_files_were_hashed_says_so(tmp_path, monkeypatch, capsys):
    """A corpus whose config names a background file but records no ``input_files`` (written by the code
    before they were hashed): the rerun of the same command cannot check the file, and says that, not
    "a different config"."""
    monkeypatch.chdir(tmp_path)
    np.savez("bgA.npz", signal=np.random.default_rng(0).standard_normal(24000), fs_hz=12000.0)
    cfg = write(tmp_path, BG_SWEEP)
    assert faultgen("sweep", cfg, "--out", "c", "--quiet") == 0
    doc = json.loads((tmp_path / "c" / "manifest.json").read_text())
    doc["config"].pop("input_files")
    doc["config_sha256"] = "0" * 64  # as the old code hashed it: without the file's contents
    (tmp_path / "c" / "manifest.json").write_text(json.dumps(doc))
    capsys.readouterr()
    assert faultgen("sweep", cfg, "--out", "c", "--quiet") == 2
    assert capsys.readouterr().err == ("faultgen: error: c holds a corpus written before faultgen recorded the "
                                       "contents of the files a sweep reads, so bgA.npz cannot be checked against "
                                       "it; use --overwrite to make it again or choose another --out\n")


def test_a_missing_background_file_of_a_swept_point_is_skipped_as_before(tmp_path, monkeypatch, capsys):
    """on_invalid = "skip" with a swept background file that does not exist: the point is skipped and
    listed, as --dry-run says (hashing the input files refused the whole sweep)."""
    monkeypatch.chdir(tmp_path)
    np.savez("bgA.npz", signal=np.random.default_rng(0).standard_normal(24000), fs_hz=12000.0)
    cfg = write(tmp_path, 'name = "ax"\non_invalid = "skip"\n[static]\nsignal.duration_s = 0.05\n'
                          'model.settle_s = 0.01\n[sweep]\nsignal.background_file = ["bgA.npz", "missing.npz"]\n')
    assert faultgen("sweep", cfg, "--out", "c", "--quiet") == 0
    doc = manifest.read_manifest(tmp_path / "c")
    assert doc["complete"] and doc["records"] == 1 and [e["point"] for e in doc["skipped"]] == [1]
    assert doc["config"]["input_files"] == {"bgA.npz": sha256_of(tmp_path / "bgA.npz"), "missing.npz": None}


# --- the Dask scheduler ----------------------------------------------------------------------------

@pytest.mark.parametrize("address, why", [
    ("tcp://localhost", "expected tcp://HOST:PORT, e.g. tcp://localhost:8786 (no port)"),
    ("tcp://localhost:http", "expected tcp://HOST:PORT, e.g. tcp://localhost:8786 (the port is not a number)"),
    ("http://localhost:8786", "unknown address scheme 'http' (distributed knows inproc, tcp, tls, ucx, ws, wss; "
                              "e.g. tcp://localhost:8786)"),
    # schemes distributed knows that a separate process cannot use (or that need ucx-py): tracebacks before
    ("inproc://abc", "a sweep reaches its scheduler over tcp, tls, ws, wss (e.g. tcp://localhost:8786)"),
    ("ucx://localhost:1", "a sweep reaches its scheduler over tcp, tls, ws, wss (e.g. tcp://localhost:8786)"),
])
def test_a_malformed_scheduler_address_is_one_line_with_exit_2(address, why, tiny_cfg, tmp_path, capsys):
    """It was a 46-55-line ValueError traceback from distributed.Client, exit 1, and a manifest of 0 shards
    in the folder the sweep had made."""
    pytest.importorskip("distributed")
    for extra in ((), ("--dry-run",)):
        assert faultgen("sweep", tiny_cfg, "--out", tmp_path / "o", "--scheduler", address, "--quiet", *extra) == 2
        assert capsys.readouterr().err == f"faultgen: error: --scheduler {address}: {why}\n"
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(sweep.spec.ConfigError, match=f"^--scheduler {address}: "):
        sweep.run_sweep(sweep.load_spec(tiny_cfg), tmp_path / "o", backend="dask", scheduler=address)
    assert list(tmp_path.iterdir()) == []


def test_a_scheduler_that_cannot_be_reached_leaves_nothing_behind(tiny_cfg, reference, tmp_path, monkeypatch,
                                                                  capsys):
    """The workers start before anything is written: a folder the sweep made is removed again, a corpus
    there already (being resumed, or to be replaced with --overwrite) is left as it was."""
    distributed = pytest.importorskip("distributed")

    def unreachable(address, **kwargs):
        raise OSError(f"Timed out trying to connect to {address} after 20 s")

    monkeypatch.setattr(distributed, "Client", unreachable)
    line = ("faultgen: error: --scheduler tcp://127.0.0.1:1: cannot connect (OSError: Timed out trying to connect "
            "to tcp://127.0.0.1:1 after 20 s)\n")
    new = tmp_path / "new" / "corpus"
    assert faultgen("sweep", tiny_cfg, "--out", new, "--scheduler", "tcp://127.0.0.1:1", "--quiet") == 2
    assert capsys.readouterr().err == line
    assert list(tmp_path.iterdir()) == []
    part = tmp_path / "part"
    shutil.copytree(reference, part)
    (part / manifest.shard_name(2)).unlink()
    before = digest(part)
    for extra in ((), ("--overwrite",)):
        assert faultgen("sweep", tiny_cfg, "--out", part, "--scheduler", "tcp://127.0.0.1:1", "--quiet", *extra) == 2
        assert capsys.readouterr().err == line
        assert digest(part) == before


# --- the size of a plan ----------------------------------------------------------------------------

HUGE = """
name = "huge"
{top}
[static]
signal.duration_s = 0.05

[sweep]
{sweep}
"""


@pytest.mark.parametrize("top, axes, message", [
    ("records = 100000000000", "signal.snr_db = {uniform = [0, 30]}",
     "sweep: 100000000000 records (1 grid point x records = 100000000000 x repeats = 1), more than the 10000000 "
     "records a sweep may plan (split it into several corpora)"),
    ("", "operating.speed_rpm = {start = 1700, stop = 1800, num = 100000000}",
     "sweep.operating.speed_rpm.num: 100000000 values, more than the 10000000 records a sweep may plan (split the "
     "range over several corpora)"),
    ("repeats = 2", "operating.speed_rpm = {start = 1700, stop = 1800, num = 10000}\n"
                    "operating.radial_load_n = {start = 0, stop = 1000, num = 10000}\n"
                    "[[sweep.cases]]\nfault.type = 'none'\n[[sweep.cases]]\nfault.type = 'ball'\nrepeats = 3",
     "sweep.cases[1]: 300000000 records (100000000 grid points x repeats = 3, of 500000000 in all), more than the "
     "10000000 records a sweep may plan (split it into several corpora)"),
])
def test_a_sweep_too_large_to_plan_is_refused_from_its_counts(top, axes, message, tmp_path, capsys):
    """A plan of 10^11 records (or an axis of 10^8 values) was built point by point, growing to 6 GB under
    --dry-run; now the counts are checked before any list is built: one line, exit 2."""
    cfg = write(tmp_path, HUGE.format(top=top, sweep=axes))
    for extra in ((), ("--dry-run",)):
        assert faultgen("sweep", cfg, "--out", tmp_path / "o", "--quiet", *extra) == 2
        assert capsys.readouterr().err == f"faultgen: error: {cfg}: {message}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cfg.toml"]


def test_the_plan_limit_counts_records_exactly(monkeypatch):
    """Up to MAX_RECORDS records pass (grid points x draws x repeats, summed over the cases), one more does not."""
    monkeypatch.setattr(sweep.spec, "MAX_RECORDS", 12)
    doc = {"repeats": 2, "records": 3, "sweep": {"operating": {"speed_rpm": [1730, 1750]},
                                                 "signal": {"snr_db": {"uniform": [0, 30]}}}}
    assert sum(c.n_points * c.repeats for c in sweep.parse_spec(doc).cases) == 12
    with pytest.raises(sweep.spec.ConfigError, match=r"^sweep: 14 records \(2 grid points x records = 7 x "
                                                     r"repeats = 1\), more than the 12 records"):
        sweep.parse_spec({**doc, "repeats": 1, "records": 7})
    with pytest.raises(sweep.spec.ConfigError, match=r"^sweep.operating.speed_rpm.num: 13 values, more than the 12"):
        sweep.parse_spec({"sweep": {"operating": {"speed_rpm": {"start": 1, "stop": 2, "num": 13}}}})


# --- workers ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("backend", ["fork", "loky"])
@pytest.mark.slow
def test_jobs_are_capped_to_the_shards_to_do(backend, tiny_cfg, reference, tmp_path, monkeypatch):
    """--jobs 40 started 40 workers (loky: 40 fresh interpreters) for 2 shards to do; now as many as there are
    shards to do, the same bytes."""
    if backend == "fork" and sys.platform != "linux":
        pytest.skip("fork workers are for Linux")
    from generator.corpus import run

    started = []

    def counted(jobs, *args, **kwargs):
        started.append(jobs)
        return sweep.workers(jobs, *args, **kwargs)

    monkeypatch.setattr(run, "workers", counted)
    out = tmp_path / "c"
    shutil.copytree(reference, out)
    for i in (1, 4):
        (out / manifest.shard_name(i)).unlink()
    assert faultgen("sweep", tiny_cfg, "--out", out, "--jobs", 40, "--backend", backend, "--quiet") == 0
    assert started == [2] and digest(out) == digest(reference)
    fresh = tmp_path / "fresh"
    assert faultgen("sweep", tiny_cfg, "--out", fresh, "--jobs", 40, "--backend", backend, "--quiet") == 0
    assert started == [2, N_SHARDS] and digest(fresh) == digest(reference)


def test_an_invalid_point_of_many_drawn_values_names_the_failing_key_first_and_counts_the_rest(tmp_path, capsys):
    """The sim-to-real template at 12 kHz: its first point draws ~50 values and fails on the anti-alias cut-off;
    the line listed every value (about 3000 characters, the reason at the end).  Now the values the reason
    names and the first few others, then how many more."""
    code = cli.main(["sweep", str(ROOT / "configs/template_sim2real.toml"), "--set", "signal.fs_hz=12000", "--dry-run",
                     "--out", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and len(err) < 800, err
    label = err.split("sweep point 0 (", 1)[1].split("): ", 1)[0]
    assert "acquisition.lowpass_hz=" in label and label.endswith(" more drawn values") and label.count("=") == 6, label
    assert "acquisition.lowpass_hz = " in err.split("): ", 1)[1]  # the reason, whole


# --- records whose signal cannot carry their label are invalid points -------------------------------------

@pytest.mark.parametrize("point, key", [
    ('operating.speed_rpm = [1e-300]\nfault.type = ["outer_race"]\nfault.size_mm = [0.2]', "operating.speed_rpm"),
    ('operating.speed_rpm = [1e-300]\nfault.type = ["none"]\nfault.size_mm = [0.0]', "operating.speed_rpm"),
    ('fault.type = ["outer_race"]\nfault.size_mm = [1e-6]', "fault.size_mm"),
    ('fault.type = ["ball"]\nfault.size_mm = [1e-6]', "fault.size_mm"),
    ('fault.type = ["inner_race"]\nfault.size_mm = [0.2]\nfault.depth_mm = [1e-12]', "fault.depth_mm")])
def test_a_point_whose_signal_cannot_carry_its_label_is_invalid(point, key):
    """No rotation (fewer than one period of the defect's line in the record) or a defect whose drop changes the
    contact force by less than float32 can store: refused at planning naming the key, or skipped and listed."""
    from generator.errors import ConfigError

    with pytest.raises(ConfigError) as err:
        plan_of("[sweep]\n" + point)
    assert "\n" not in str(err.value) and f"): {key} = " in str(err.value)
    with pytest.raises(ConfigError, match=rf"no valid point \(1 skipped, e\.g\. {key} = "):
        plan_of("[sweep]\n" + point, top='on_invalid = "skip"')


def test_label_limits_follow_the_physics_and_keep_valid_points():
    """The thresholds are the physics' own: one period of the fault line in the record (BPFO of a 0.05 s record:
    just below and above 1), and the contact-force change n H / delta_o against float32's 2^-23."""
    from generator.config import Config
    from generator.corpus.plan import FLOAT32_RESOLUTION, label_problem
    from generator.simulator import check

    cfg = Config.from_flat({"fault.type": "outer_race", "fault.size_mm": 0.2, "signal.duration_s": 0.05})
    bearing = check(cfg)
    speed, model = cfg.operating.speed_rpm, cfg.model
    bpfo = bearing.fault_frequencies(speed / 60, model.kinematics)["bpfo_hz"]
    assert label_problem(cfg, bearing) is None
    one_period_rpm = speed / (bpfo * 0.05)  # the speed at which 0.05 s holds one period
    assert label_problem(cfg.with_keys({"operating.speed_rpm": one_period_rpm * 1.001}), bearing) is None
    assert "operating.speed_rpm" in label_problem(cfg.with_keys({"operating.speed_rpm": one_period_rpm * 0.999}),
                                                  bearing)
    # the size at which n H / delta = 2^-23 for an outer-race pit: H ~ c^2/2 (1/R_r - 1/R_o), c = L/2
    delta = bearing.hertz_deformation_mm(cfg.operating.radial_load_n, model.delta_star)
    rr, ro = bearing.ball_diameter_mm / 2, bearing.outer_raceway_radius_mm
    h = FLOAT32_RESOLUTION * delta / model.contact_exponent
    size = 2 * np.sqrt(2 * h / (1 / rr - 1 / ro))
    assert label_problem(cfg.with_keys({"fault.size_mm": size * 1.01}), bearing) is None
    assert "fault.size_mm" in label_problem(cfg.with_keys({"fault.size_mm": size * 0.99}), bearing)


def test_simulate_refuses_a_record_that_cannot_carry_its_label(tmp_path, capsys):
    cfg = write(tmp_path, '[fault]\ntype = "outer_race"\nsize_mm = 0.2\n[signal]\nduration_s = 0.05\n', "one.toml")
    for override, key in (("operating.speed_rpm=1e-300", "operating.speed_rpm"), ("fault.size_mm=1e-6", "fault.size_mm")):
        capsys.readouterr()
        assert cli.main(["simulate", str(cfg), "--out", str(tmp_path / "r.h5"), "--set", override]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"faultgen: error: {key} = ")
    assert not (tmp_path / "r.h5").exists()


# --- memory: the workers and their shards --------------------------------------------------------------------

def test_the_memory_check_counts_the_workers_and_their_shards(tiny_cfg, tmp_path, monkeypatch, capsys):
    import generator.simulator as S
    from generator.config import Config
    from generator.corpus.task import shard_memory_bytes

    pl = sweep.plan(sweep.load_spec(tiny_cfg))
    one = shard_memory_bytes(3, 2, pl.length) + S.record_memory_bytes(Config.from_flat(pl.record_config(0)))
    monkeypatch.setattr(S, "available_memory_bytes", lambda: int(1.5 * one))  # one worker fits, two do not
    assert faultgen("sweep", tiny_cfg, "--out", tmp_path / "one", "--quiet") == 0
    capsys.readouterr()
    assert faultgen("sweep", tiny_cfg, "--out", tmp_path / "two", "--jobs", "2", "--quiet") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("faultgen: error: --jobs 2: 2 worker(s) x (a shard of 3 records")
    assert not (tmp_path / "two").exists()


def test_a_worker_holds_one_shard_array_not_its_records(tiny_cfg, tmp_path, monkeypatch):
    """run_shard copies each record's signal into the shard's array as it is simulated and keeps no record:
    at the write, the only signals alive are that array's (before: every record and a stacked copy)."""
    import gc

    import generator.io.records as R
    from generator.simulator import Record

    seen = {}
    real = R.write_records

    def write_records(path, signal, *args, **kwargs):
        gc.collect()
        seen["records alive"] = sum(type(o) is Record for o in gc.get_objects())
        seen["signal is a view of one array"] = signal.base is not None and signal.base.shape[0] == 3
        return real(path, signal, *args, **kwargs)

    monkeypatch.setattr(R, "write_records", write_records)
    res = sweep.run_shard(_tasks(tiny_cfg, tmp_path)[0])
    assert res["published"] and seen == {"records alive": 0, "signal is a view of one array": True}
    ref = read_records(tmp_path / "shard-00000.h5")
    assert ref["signal"].shape[0] == 3


def test_a_cold_kernel_cache_is_said_before_the_first_compile(tmp_path):
    """One line ("compiling the kernels once, ~30 s, cached in DIR") when numba has no cache entry for the kernel
    the records run, none once it has."""
    code = ("from generator.config import Config; from generator.corpus.kernels import compile_notice; "
            "print(compile_notice(Config.from_flat({})))")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True).stdout
    assert out.startswith(f"compiling the kernels once, ~30 s, cached in {tmp_path / 'cache'}")
    from generator.config import Config
    from generator.corpus.kernels import compile_notice
    from generator.simulator import simulate

    cfg = Config.from_flat({"signal.duration_s": 0.01, "model.settle_s": 0.0})
    simulate(cfg)  # compiled (and cached) in this process, if it was not
    assert compile_notice(cfg) is None
