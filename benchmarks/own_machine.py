"""The own-machine path measured on rigs that are not CWRU: from a folder of records to a model evaluated on
them, through ``faultgen`` commands only (docs/own-machine.md, "The walkthrough", steps 2 to 4).

For each rig of ``tests/own_machine_rigs.py`` (records simulated by faultgen with another bearing, rate and a
machine of fixed values, written in a foreign file layout): the rig's files and its ``faultgen index``, then
``faultgen init`` with its defaults, ``faultgen sweep --jobs 2``, ``faultgen train --threads 1`` with the
options init wrote, ``faultgen evaluate --by-speed``.  Each command runs as a process of its own; its wall
time and CPU time (user + sys of it and the workers it waited for) are printed beside the figures.

* ``RIG.window_macro=`` (window macro accuracy of the model on the rig's records), ``RIG.record_accuracy=``,
  ``RIG.windows=``, the window and rate init chose (``RIG.window=``, ``RIG.model_fs_hz=``), the final
  training accuracy on the synthetic windows, the wall and CPU time of each command and of the path
  (``RIG.path_wall_s=``: init to evaluate);
* ``--window-baseline N``: the same corpus trained again with a window of N samples instead of init's (the
  baseline of the window rule, same options otherwise), evaluated the same way (``RIG.baseline_...``);
* ``--export``: ``faultgen export`` of the corpus to npz and parquet, wall time and file size.

    python benchmarks/own_machine.py [--rigs rig_a rig_b rig_c] [--seconds 4] [--records N] [--window-baseline 4096]
        [--export] [--work DIR] [--json FILE]

``--records`` passes init's ``--records`` (default: init's own, 300 per class).  The numba cache is the one of
the environment (``NUMBA_CACHE_DIR``): an empty one makes the first sweep include the compilation.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))


def faultgen(*argv: str, cwd: Path) -> tuple[str, float, float]:
    """Run ``faultgen ARGV`` in ``cwd`` as a process of its own: (its output, wall s, CPU s)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run([sys.executable, "-m", "generator", *argv], cwd=cwd, env=env, capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"faultgen {' '.join(argv)}: exit {proc.returncode}: {proc.stderr.strip()[-400:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return proc.stdout + proc.stderr, wall, cpu


def training_accuracy(output: str) -> float:
    """The last epoch's training accuracy in what ``faultgen train`` printed."""
    found = re.findall(r"training accuracy (\d+(?:\.\d+)?)", output)
    if not found:
        raise SystemExit("faultgen train printed no training accuracy")
    return float(found[-1])


def measure_rig(rig: str, work: Path, args, rec_data: dict) -> None:
    import tomllib

    from own_machine_rigs import RIGS, index_args, write_rig

    folder = work / rig
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    t0 = time.perf_counter()
    truth = write_rig(rig, folder / "rig", seconds=args.seconds)
    print(f"{rig}.records={len(truth)}")
    print(f"{rig}.write_rig_wall_s={time.perf_counter() - t0:.1f}")
    spec = RIGS[rig]
    print(f"{rig}.record_fs_hz={spec['fs_hz']:g}")
    out: dict = {"classes": spec["classes"], "speeds_rpm": spec["speeds"], "bearing": spec["bearing"],
                 "fs_hz": spec["fs_hz"], "records": len(truth)}
    steps: dict = {}
    text, wall, cpu = faultgen(*index_args(rig, "rig", "rig/index.csv"), cwd=folder)
    steps["index"] = (wall, cpu)
    init = ["init", "--index", "rig/index.csv", "--bearing", "rig/bearing.toml", "--out", "rig.toml"]
    if args.records:
        init += ["--records", str(args.records)]
    text, wall, cpu = faultgen(*init, cwd=folder)
    steps["init"] = (wall, cpu)
    out["init_output"] = text.splitlines()
    train_opts = tomllib.loads((folder / "rig.train.toml").read_text())
    window = train_opts.get("train", train_opts).get("window")
    text, wall, cpu = faultgen("sweep", "rig.toml", "--out", "corpus", "--jobs", "2", "--quiet", cwd=folder)
    steps["sweep"] = (wall, cpu)
    manifest = json.loads((folder / "corpus" / "manifest.json").read_text())
    corpus_bytes = sum(p.stat().st_size for p in (folder / "corpus").glob("shard-*.h5"))
    text, wall, cpu = faultgen("train", "--data", "corpus", "--config", "rig.train.toml", "--out", "rig.pt",
                               "--threads", "1", cwd=folder)
    steps["train"] = (wall, cpu)
    out["train_output"] = [line for line in text.splitlines() if line.startswith(("epoch ", "wrote "))][-2:]
    acc = training_accuracy(text)
    text, wall, cpu = faultgen("evaluate", "--model", "rig.pt", "--index", "rig/index.csv", "--by-speed",
                               "--json", "rig.json", cwd=folder)
    steps["evaluate"] = (wall, cpu)
    out["evaluate_output"] = text.splitlines()
    res = json.loads((folder / "rig.json").read_text())
    rate = re.search(r"model rate: (\d+(?:\.\d+)?) Hz", "\n".join(out["init_output"]))
    print(f"{rig}.model_fs_hz={rate.group(1) if rate else 'nan'}")
    print(f"{rig}.window={window}")
    print(f"{rig}.corpus_records={manifest['records']}")
    print(f"{rig}.corpus_bytes={corpus_bytes}")
    print(f"{rig}.final_training_accuracy={acc:.3f}")
    print(f"{rig}.windows={sum(p['windows'] for p in res['per_record'])}")
    print(f"{rig}.window_macro={res['macro_accuracy']:.3f}")
    print(f"{rig}.record_accuracy={res['record_accuracy']:.3f}")
    for name, (wall, cpu) in steps.items():
        print(f"{rig}.{name}_wall_s={wall:.1f} {rig}.{name}_cpu_s={cpu:.1f}")
    path = [steps[k] for k in ("init", "sweep", "train", "evaluate")]
    print(f"{rig}.path_wall_s={sum(w for w, _ in path):.0f} {rig}.path_cpu_s={sum(c for _, c in path):.0f}")
    out["by_speed"] = res["by_speed"]
    out["per_class"] = res.get("per_class")
    out["misclassified"] = [{"file": p.get("path") or p.get("file"), "class": p["class"], "predicted": p["predicted"],
                             "window_accuracy": p["window_accuracy"]} for p in res["per_record"] if not p["correct"]]
    if args.window_baseline:
        text, wall, cpu = faultgen("train", "--data", "corpus", "--config", "rig.train.toml", "--window",
                                   str(args.window_baseline), "--out", "baseline.pt", "--threads", "1", cwd=folder)
        acc = training_accuracy(text)
        faultgen("evaluate", "--model", "baseline.pt", "--index", "rig/index.csv", "--by-speed", "--json",
                 "baseline.json", cwd=folder)
        base = json.loads((folder / "baseline.json").read_text())
        print(f"{rig}.baseline_window={args.window_baseline}")
        print(f"{rig}.baseline_final_training_accuracy={acc:.3f}")
        print(f"{rig}.baseline_window_macro={base['macro_accuracy']:.3f}")
        print(f"{rig}.baseline_train_wall_s={wall:.1f} {rig}.baseline_train_cpu_s={cpu:.1f}")
        out["baseline_by_speed"] = base["by_speed"]
    if args.export:
        for fmt in ("npz", "parquet"):
            target = folder / f"corpus.{fmt}"
            _, wall, cpu = faultgen("export", "corpus", "--format", fmt, "--out", target.name, cwd=folder)
            print(f"{rig}.export_{fmt}_wall_s={wall:.1f} {rig}.export_{fmt}_bytes={target.stat().st_size}")
            target.unlink()
    rec_data.setdefault("rigs", {})[rig] = out
    if not args.keep:
        shutil.rmtree(folder, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", nargs="+", default=["rig_a", "rig_b", "rig_c"])
    ap.add_argument("--seconds", type=float, default=4.0, help="length of each rig record (s)")
    ap.add_argument("--records", type=int, default=None, help="records per class (faultgen init --records)")
    ap.add_argument("--window-baseline", type=int, default=None, metavar="N",
                    help="also train on the same corpus with a window of N samples")
    ap.add_argument("--export", action="store_true", help="also time faultgen export to npz and parquet")
    ap.add_argument("--work", type=Path, default=None, help="working folder (default: a temporary one)")
    ap.add_argument("--keep", action="store_true", help="keep each rig's files, corpus and models")
    ap.add_argument("--json", help="write the figures here, with the commit, date and machine")
    args = ap.parse_args(argv)
    from benchmarks.results import recording

    work = args.work or Path(tempfile.mkdtemp(prefix="own_machine_"))
    work.mkdir(parents=True, exist_ok=True)
    with recording(args.json, "benchmarks/own_machine.py", argv) as rec:
        print(f"machine={platform.machine()} cpus={os.cpu_count()} python={platform.python_version()}")
        rec.data["records_per_class"] = args.records
        for rig in args.rigs:
            measure_rig(rig, work, args, rec.data)
    if args.work is None and not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
