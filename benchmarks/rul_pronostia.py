"""A RUL model scored on real run-to-failure runs, as the PHM 2012 challenge scored its test runs, beside the
best constant-RUL and proportional-to-age predictors of the same cuts (tuned on the answers).

    python benchmarks/rul_pronostia.py --model M.pt [--runs DIR] [--truth TRUTH.csv] [--json F]

DIR holds one .npz per run (acc [snapshots, channels, samples] in g, t_s, fs_hz; the layout of the shared
PRONOSTIA learning set) or acc_NNNNN.csv folders.  Without --truth each run is complete, to failure, and is
cut at 0.1, ..., 0.9 of its life (generator/life/baselines.py); with --truth (columns run,actual_rul_s)
each run is already cut and the file gives the RUL at its last snapshot.  M.pt is what
`faultgen train --task rul --data LIVES.h5 --out M.pt` writes.  The evaluation is `faultgen evaluate`'s
(generator.life.evaluate.evaluate_model); this script prints it as name=value lines and the per-cut table.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    from generator.errors import ConfigError, one_line
    from generator.life import evaluate
    from generator.life import runs as life_runs

    root = Path(__file__).resolve().parent.parent
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, type=Path)
    ap.add_argument("--runs", type=Path, default=Path(os.environ.get(life_runs.ENV_DIR)
                                                      or root.parent / "shared" / "pronostia"))
    ap.add_argument("--truth", type=Path, help="CSV run,actual_rul_s: the runs are already cut")
    ap.add_argument("--json", type=Path, help="write the results here too")
    args = ap.parse_args(argv)
    try:
        inputs = evaluate.load_inputs(args.model, args.runs, args.truth)
        t0 = time.perf_counter()
        out = evaluate.evaluate_model(inputs)
        wall = time.perf_counter() - t0
    except ConfigError as exc:
        print(f"rul_pronostia: error: {one_line(exc)}", file=sys.stderr)
        return 2
    out["evaluate_wall_s"] = wall
    for key, fmt in (("runs", "d"), ("cuts", "d"), ("model_lives", ""), ("phm2012_score", ".4f"), ("mape", ".2f"),
                     ("alpha_lambda_accuracy", ".4f"), ("alpha_accuracy", ".4f"), ("hi_monotonicity", ".4f"),
                     ("hi_trendability", ".4f"), ("best_constant_rul_s", ".0f"),
                     ("best_constant_phm2012_score", ".4f"), ("best_constant_mape", ".2f"),
                     ("best_constant_alpha_lambda_accuracy", ".4f"), ("best_proportional_k", ".4f"),
                     ("best_proportional_phm2012_score", ".4f"), ("best_proportional_mape", ".2f"),
                     ("best_proportional_alpha_lambda_accuracy", ".4f"), ("beats_best_constant", ""),
                     ("beats_best_proportional", ""), ("evaluate_wall_s", ".1f")):
        v = out[key]
        text = "none" if v is None else str(v).lower() if isinstance(v, bool) else format(v, fmt)
        print(f"{key}={text}")
    print("| run | cut | t_cut (s) | actual RUL (s) | predicted RUL (s) | A |")
    print("| --- | --- | --- | --- | --- | --- |")
    for row in out["rows"]:
        cut = "-" if row["cut_fraction"] is None else f"{row['cut_fraction']:.1f}"
        print(f"| {row['run']} | {cut} | {row['t_cut_s']:.0f} | {row['actual_rul_s']:.0f} | "
              f"{row['predicted_rul_s']:.0f} | {row['accuracy']:.4f} |")
    for p in sorted(out["per_run"], key=lambda p: p["run"]):
        print(f"{p['run']}.phm2012_score={p['phm2012_score']:.4f}")
        al = p["alpha_lambda_accuracy"]
        print(f"{p['run']}.alpha_lambda_accuracy={'none' if al is None else format(al, '.4f')}")
    if args.json:
        from generator.io.atomic import write_json

        write_json(out, args.json)
        print(f"json={args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
