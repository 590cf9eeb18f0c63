"""Cost of simulated lives: seconds per simulated PRONOSTIA-like life (a 0.1 s snapshot every 10 s, to
the failure criterion) beside the single-record times measured in the same run, and the projected
time of 1,000 lives on 2 cores.  Prints name=value lines.

    python benchmarks/bench_life.py [--config configs/pronostia.toml] [--lives 4] [--repeats 20] [--json FILE]

The projection assumes the lives split evenly over 2 workers (lives are independent) and the mean
life length of the lives timed here.  ``--json FILE`` writes the figures with the commit, date and machine
(:mod:`benchmarks.results`).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    root = Path(__file__).resolve().parent.parent
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=root / "configs" / "pronostia.toml")
    ap.add_argument("--lives", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--json", help="write the figures here, with the commit, date and machine")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(root))
    from benchmarks.results import recording

    with recording(args.json, "benchmarks/bench_life.py", argv):
        return measure(args)


def measure(args) -> int:

    from generator import config as fg_config
    from generator.api import simulate
    from generator.life import degradation as dg
    from generator.life import trajectory as tj
    from generator.simulator import simulate_raw

    spec = tj.load_spec(args.config)
    speed, load = spec.conditions[0]
    print(f"machine={platform.machine()} cpus={os.cpu_count()} python={platform.python_version()}")
    for name, spall in (("healthy", 0.0), ("spall_1mm", 1.0)):
        ov = tj.snapshot_overrides(spec, dg.state_of(spec.degradation, spall), speed, load, 0)
        simulate(overrides=ov)  # compile / warm
        cfg = fg_config.build(None, ov)
        simulate_raw(cfg)
        t = time.perf_counter()
        for s in range(args.repeats):
            ov["seed"] = s
            simulate(overrides=ov)
        record_s = (time.perf_counter() - t) / args.repeats
        t = time.perf_counter()
        for _ in range(args.repeats):
            simulate_raw(cfg)
        kernel_s = (time.perf_counter() - t) / args.repeats
        print(f"single_record_s_{name}={record_s:.5f}")
        print(f"kernel_record_s_{name}={kernel_s:.5f}")
    tj.simulate_life(tj.load_spec(args.config, {"signal.duration_s": 0.02, "degradation.initiation_life_factor": 1e-4,
                                                 "degradation.growth_coefficient": 5e-3}), 0)  # warm every path
    t = time.perf_counter()
    lives = [tj.simulate_life(spec, i) for i in range(args.lives)]
    wall = time.perf_counter() - t
    snaps = np.array([life.acc.shape[0] for life in lives])
    per_life = wall / args.lives
    print(f"lives={args.lives}")
    print(f"snapshots_per_life_mean={snaps.mean():.0f}")
    print(f"life_s_mean={np.mean([life.life_s for life in lives]):.0f}")
    print(f"trajectory_s_per_simulated_life={per_life:.2f}")
    print(f"trajectory_s_per_snapshot={wall / snaps.sum():.5f}")
    print(f"projected_1000_lives_2_cores_min={1000 * per_life / 2 / 60:.1f}")
    print("target_1000_lives_2_cores_min=30")
    return 0


if __name__ == "__main__":
    sys.exit(main())
