"""Windows per second read by the training DataLoader from a corpus of at least 1 GB.

Writes a corpus of white-noise records (2 channels x 120,000 float32 samples, like a 10 s simulator
record at 12 kHz) through ``generator.shards.write_records`` with a manifest into a temporary folder
(not through the simulator: this measures reading, not physics), then reads shuffled batches of
2048-sample windows of channel ``y`` with ``make_loader`` (the path ``faultgen train`` uses) with 0
and 2 workers.  The corpus was just written, so it is read from the page cache.  Baseline, same run:
the same gather from an in-memory numpy array (the copy cost alone).

    .venv/bin/python benchmarks/bench_dataloader.py [--gb 1.05] [--windows 200000] [--dir DIR] [--keep]

Prints ``windows_per_second_workers0=``, ``windows_per_second_workers2=`` and the baseline.
Target: >= 50,000 windows/s with 2 workers.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from generator.ml.dataset import WindowDataset, open_sources  # noqa: E402
from generator.ml.loader import make_loader  # noqa: E402
from generator.ml.toy import write_manifest, write_noise_shard  # noqa: E402

WINDOW = 2048
LENGTH = 120_000
CHANNELS = ("x", "y")
RECORDS_PER_SHARD = 128  # 123 MB per shard


def make_corpus(directory: Path, gb: float) -> tuple[int, float]:
    per_record = LENGTH * len(CHANNELS) * 4
    n_records = int(np.ceil(gb * 1e9 / per_record))
    files, done, i = [], 0, 0
    while done < n_records:
        n = min(RECORDS_PER_SHARD, n_records - done)
        files.append(write_noise_shard(directory / f"shard-{i:05d}.h5", n, LENGTH, CHANNELS, seed=i))
        done += n
        i += 1
    write_manifest(directory, files)
    return n_records, sum(f.stat().st_size for f in files) / 1e9


def rate(ds: WindowDataset, workers: int, n_windows: int, batch_size: int, context: str) -> float:
    """Windows/s over ``n_windows`` shuffled windows (as many epochs as needed), after one warm-up batch."""
    loader = make_loader(ds, batch_size=batch_size, shuffle=True, seed=0, num_workers=workers,
                         multiprocessing_context=context if workers else None)
    got, t0 = -1, None
    try:
        while got < n_windows:
            for batch in loader:
                if t0 is None:  # workers started, first batch in
                    got, t0 = 0, time.perf_counter()
                    continue
                got += len(batch["index"])
                if got >= n_windows:
                    break
        return got / (time.perf_counter() - t0)
    finally:
        loader.close()


def baseline(ds: WindowDataset, n_windows: int, batch_size: int) -> float:
    mem = np.asarray(ds.sources[0]._mm if ds.sources[0].memory_mapped else ds.read_windows([0]))[:, 1]
    mem = np.ascontiguousarray(mem)  # one shard in RAM
    rng = np.random.default_rng(0)
    n_per = (mem.shape[1] - WINDOW) // WINDOW + 1
    got, t0 = 0, time.perf_counter()
    while got < n_windows:
        idx = rng.integers(0, mem.shape[0] * n_per, batch_size)
        rows, starts = idx // n_per, (idx % n_per) * WINDOW
        out = np.empty((batch_size, 1, WINDOW), np.float32)
        for i, (r, s) in enumerate(zip(rows.tolist(), starts.tolist())):
            out[i, 0] = mem[r, s:s + WINDOW]
        got += batch_size
    return got / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gb", type=float, default=1.05, help="corpus size in GB (default 1.05)")
    ap.add_argument("--windows", type=int, default=200_000, help="windows to time per setting")
    ap.add_argument("--batch-size", type=int, default=256)
    ap.add_argument("--context", default="fork", choices=("fork", "spawn", "forkserver"))
    ap.add_argument("--dir", help="corpus folder (default: a temporary folder, deleted afterwards)")
    ap.add_argument("--keep", action="store_true", help="keep the corpus")
    args = ap.parse_args()
    tmp = Path(args.dir) if args.dir else Path(tempfile.mkdtemp(prefix="faultgen-bench-"))
    tmp.mkdir(parents=True, exist_ok=True)
    try:
        t0 = time.perf_counter()
        if (tmp / "manifest.json").is_file():
            n_records, size = None, sum(f.stat().st_size for f in tmp.glob("*.h5")) / 1e9
        else:
            n_records, size = make_corpus(tmp, args.gb)
        print(f"corpus: {tmp}, {size:.2f} GB, written in {time.perf_counter() - t0:.1f} s")
        ds = WindowDataset(open_sources(tmp), window=WINDOW, channels=["y"])
        print(f"windows: {len(ds)} of {WINDOW} samples from {ds.n_records} records, memory-mapped: "
              f"{ds.sources[0].memory_mapped}, batch size {args.batch_size}")
        # touch every page once so both settings read from the page cache
        for s in ds.sources:
            np.asarray(s._mm[:, 1, ::1024]).sum() if s.memory_mapped else None
        for workers in (0, 2):
            r = rate(ds, workers, args.windows, args.batch_size, args.context)
            print(f"windows_per_second_workers{workers}={r:.0f}")
        print(f"baseline_numpy_in_memory_windows_per_second={baseline(ds, args.windows, args.batch_size):.0f}")
        print("target: windows_per_second_workers2 >= 50000 (page cache; CPU cores are shared here)")
    finally:
        if not args.keep and not args.dir:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
