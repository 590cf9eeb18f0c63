"""What the integrity checks cost on a corpus of the default config's size (configs/default.toml).

1. Verified open: every shard's sha256 checked against the manifest when a reader opens the corpus
   (:func:`generator.io.snapshot.open_corpus`, what ``faultgen train`` and the Dataset do), against the
   same open without the hash (``--no-verify``: sizes and file identities only), and the Dataset built on
   top (metadata of every shard).  The corpus was just written, so it is read from the page cache: a
   corpus on a cold disk adds its read time (the training reads every byte of it anyway).
2. Durable publish: writing the corpus's shards with ``fsync`` of each file before its rename and of the
   folder after it (:mod:`generator.io.atomic`) against the same writes without (``atomic.DURABLE =
   False``), per shard and in total, beside the time the sweep spends simulating those records (measured
   here on a few records of the default config, serial) for scale.

The shards hold white noise in the default corpus's layout (its plan: records, channels, length and shard
size), written through ``generator.io.write_records`` with a manifest (``ManifestLedger``): hashing and
flushing cost depend on the bytes, not on what they hold.

    .venv/bin/python benchmarks/bench_integrity.py [--dir DIR] [--config configs/default.toml] [--sim-records 4] [--json FILE]

Prints ``name=value`` lines; ``--json FILE`` writes them with the commit, date and machine (:mod:`benchmarks.results`).
"""

from __future__ import annotations

import argparse
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from generator import __version__  # noqa: E402
from generator.io import atomic  # noqa: E402
from generator.io.manifest import ManifestLedger, shard_name  # noqa: E402
from generator.io.records import write_records  # noqa: E402
from generator.io.snapshot import open_corpus  # noqa: E402
from generator.params import CLASSES  # noqa: E402


def layout(config: str) -> dict:
    from generator.config import Config
    from generator.chain.machine import channels
    from generator.corpus import load_spec, plan

    pl = plan(load_spec(config))
    cfg = Config.from_flat({**pl.spec.static, **pl.points[0]})
    return {"plan": pl, "records": pl.n_records, "shard_size": pl.spec.shard_size, "shards": pl.n_shards,
            "channels": tuple(channels(cfg)), "length": pl.length, "fs_hz": pl.fs_hz}


def write_corpus(folder: Path, lay: dict, durable: bool) -> tuple[float, list[float]]:
    """The corpus's shards and manifest; (total seconds, seconds per shard)."""
    atomic.DURABLE = durable
    rng = np.random.default_rng(0)
    ledger = ManifestLedger(folder, {"name": "bench", "config_sha256": "0" * 64, "config": {}, "swept_keys": [],
                                     "fs_hz": lay["fs_hz"], "length": lay["length"],
                                     "records_planned": lay["records"], "shard_size": lay["shard_size"],
                                     "shards_planned": lay["shards"], "skipped": []}, __version__)
    per_shard = []
    t_all = time.perf_counter()
    for i in range(lay["shards"]):
        start, stop = i * lay["shard_size"], min((i + 1) * lay["shard_size"], lay["records"])
        n = stop - start
        sig = rng.standard_normal((n, len(lay["channels"]), lay["length"]), dtype=np.float32)
        t0 = time.perf_counter()
        path = write_records(folder / shard_name(i), sig, [i % 4] * n, CLASSES, lay["channels"],
                             lay["fs_hz"], {"speed_rpm": [1797.0] * n}, {"speed_rpm": "rpm"}, "{}")
        per_shard.append(time.perf_counter() - t0)
        ledger.add_file(i, path, start, stop)
    ledger.write(complete=True)
    total = time.perf_counter() - t_all
    atomic.DURABLE = True
    return total, per_shard


def timed(fn, repeats: int = 3) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def simulate_seconds_per_record(lay: dict, n: int) -> float:
    from generator.config import Config
    from generator.simulator import simulate

    pl = lay["plan"]
    simulate(Config.from_flat(pl.record_config(0)))  # compiled or loaded from the cache, outside the timing
    t0 = time.perf_counter()
    for r in range(n):
        simulate(Config.from_flat(pl.record_config(r * max(1, pl.n_records // n))))
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/default.toml")
    ap.add_argument("--dir", default=None, help="folder for the corpora (default: a temporary folder)")
    ap.add_argument("--sim-records", type=int, default=4, help="records simulated to scale the publish cost")
    ap.add_argument("--json", help="write the figures here, with the commit, date and machine")
    args = ap.parse_args()
    from benchmarks.results import recording

    with recording(args.json, "benchmarks/bench_integrity.py"):
        measure(args)


def measure(args) -> None:
    lay = layout(args.config)
    root = Path(tempfile.mkdtemp(prefix="bench-integrity-", dir=args.dir))
    try:
        print(f"machine={platform.node()} {platform.processor() or platform.machine()}")
        print(f"corpus_records={lay['records']}")
        print(f"corpus_shards={lay['shards']}")
        # durable publish, baseline first (alternated, three times each: the least is kept)
        plain, durable = [], []
        for k in range(3):
            for flag, into in ((False, plain), (True, durable)):
                folder = root / f"{'durable' if flag else 'plain'}-{k}"
                folder.mkdir()
                into.append(write_corpus(folder, lay, flag))
                if k < 2 or flag:
                    shutil.rmtree(folder)
        corpus = root / "plain-2"
        size = sum(p.stat().st_size for p in corpus.glob("shard-*.h5"))
        print(f"corpus_bytes={size}")
        # the publish calls only (write_records: the HDF5 write, fsync, rename, folder fsync), not the noise drawn
        t_plain = min(sum(per) for _, per in plain)
        t_durable = min(sum(per) for _, per in durable)
        print(f"publish_shards_no_fsync_s={t_plain:.3f}")
        print(f"publish_shards_fsync_s={t_durable:.3f}")
        print(f"fsync_cost_total_s={t_durable - t_plain:.3f}")
        print(f"publish_shard_no_fsync_ms_median={1e3 * min(np.median(per) for _, per in plain):.2f}")
        print(f"publish_shard_fsync_ms_median={1e3 * min(np.median(per) for _, per in durable):.2f}")
        sim = simulate_seconds_per_record(lay, args.sim_records)
        sweep_serial_s = sim * lay["records"]
        print(f"simulate_s_per_record={sim:.3f}")
        print(f"sweep_simulation_serial_s_estimate={sweep_serial_s:.0f}")
        print(f"fsync_cost_fraction_of_serial_sweep={(t_durable - t_plain) / sweep_serial_s:.2e}")
        # verified open against the open without the hash (same run, page cache warm for both)
        open_corpus(corpus, verify=False)
        t_noverify = timed(lambda: open_corpus(corpus, verify=False))
        t_verify = timed(lambda: open_corpus(corpus, verify=True))
        print(f"open_corpus_no_verify_s={t_noverify:.4f}")
        print(f"open_corpus_verify_s={t_verify:.4f}")
        print(f"verify_cost_s={t_verify - t_noverify:.4f}")
        print(f"verify_mb_per_s={size / 1e6 / max(t_verify - t_noverify, 1e-9):.0f}")
        from generator.ml.dataset import WindowDataset, open_sources

        t_ds_noverify = timed(lambda: WindowDataset(open_sources(corpus, verify=False), window=4096).close())
        t_ds_verify = timed(lambda: WindowDataset(open_sources(corpus, verify=True), window=4096).close())
        print(f"dataset_open_no_verify_s={t_ds_noverify:.4f}")
        print(f"dataset_open_verify_s={t_ds_verify:.4f}")
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
