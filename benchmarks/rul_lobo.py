"""Leave-one-bearing-out score of the default RUL model (age and L10; generator/life/model.py) on real runs,
by relabelling the simulated lives to a life law fitted without the run scored, beside the leave-one-run-out
constant-RUL and proportional-to-age bars of the same cuts.

    python benchmarks/rul_lobo.py --data CORPUS [--data ...] --runs DIR [--set KEY=VALUE ...] [--threads N]
        [--json F]

CORPUS: a lives corpus folder or lives files of `faultgen life simulate` (generator.life.corpus.data_files);
DIR: complete run-to-failure runs (generator.life.runs.read_runs) named BearingC_N, so that each gives its
operating condition (Run.condition).  --set: the model's options (generator.life.model.RulOptions).

The life law of configs/pronostia.toml is fitted to the real runs themselves: a log-normal initiation of
median m and sigma s (in units of L10), maximum likelihood on ln((life - P) / L10), P the median spall
propagation (failure minus initiation) of the simulated lives.  Tested on those same runs, the model has seen
its test bearings' lives.  Here, for each run R:

1. m and s are refitted (maximum likelihood) on the other runs' lives, P measured on the corpus;
2. every simulated life is relabelled to that law: it keeps the normal draw z of its initiation under the
   corpus's own law (z = (ln(t_i / L10) - ln m0) / s0, t_i its first snapshot with a spall; m0 and s0 read from
   the lives files' degradation spec), its condition (L10) and its simulated propagation (life - t_i), and its
   life becomes ``m exp(s z) L10 + (life - t_i)`` (whole snapshot intervals);
3. the model is trained on the relabelled lives (the snapshots of each drawn as generator.life.model's
   training does, then its fit_prior or fit_arrays) and R's cuts (generator.life.baselines.cuts) are scored
   as `faultgen evaluate` scores them (generator.life.evaluate.evaluate).

``relabelled_all_six_phm2012_score``: the same with the law fitted on all the runs (every run's own life in
its fit).  The bars: generator.life.baselines.leave_one_run_out.  Relabelling moves ages and lives only, not
the vibration: a model that reads the vibration (``vibration = true``) cannot be scored this way and is
refused.  Prints name=value lines; --json writes them with the commit, date and machine (benchmarks/results.py).
"""

import argparse
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

NAME = "rul_lobo"


@dataclass(frozen=True)
class SimLives:
    """The labels of a corpus's lives that the relabelling needs (one entry per life, corpus order)."""

    index: np.ndarray         # trajectory id (the seed of its drawn snapshots)
    l10_s: np.ndarray         # ISO 281 L10 of its condition, s
    initiation_s: np.ndarray  # time of its first snapshot with a spall, s
    life_s: np.ndarray
    fs_hz: float
    interval_s: float
    c_n: float                # the lives' dynamic load rating (N) and life exponent, for the runs' L10 too
    exponent: float
    law_median_l10: float     # the corpus's initiation law: median (units of L10) and log sigma
    law_sigma: float

    @property
    def propagation_s(self) -> np.ndarray:
        return self.life_s - self.initiation_s


def read_lives(paths) -> SimLives:
    """The lives of ``paths`` (folders or files; labels only).  Refused: no life, files of different
    acquisitions or degradation laws, an initiation law without a normal draw (ISO 281's Weibull a1), a life
    that failed without a spall."""
    from generator.errors import ConfigError
    from generator.life import degradation as dg
    from generator.life import trajectory as tj
    from generator.life.corpus import data_files

    index, l10, init, life = [], [], [], []
    first = None
    for p in data_files(paths):
        if not Path(p).is_file():
            raise ConfigError(f"--data {p}: no such file (a file or folder of simulated lives, "
                              "`faultgen life simulate`)")
        d = tj.read_lives(p, signals=False)
        key = (d["fs_hz"], d["interval_s"], d["spec"]["degradation"])
        if first is None:
            first = (p, key)
        elif key != first[1]:
            raise ConfigError(f"--data {p}: lives of another acquisition or degradation law than {first[0]}'s "
                              "(each life's initiation draw is recovered under one law)")
        lab = d["labels"]
        deg = dg.Degradation.from_mapping(d["spec"]["degradation"])
        traj = lab["trajectory"]
        starts = np.flatnonzero(np.r_[True, traj[1:] != traj[:-1]])
        for s, e in zip(starts, np.r_[starts[1:], traj.size]):
            spalled = np.flatnonzero(lab["spall_mm"][s:e] > 0)
            if spalled.size == 0:
                raise ConfigError(f"--data {p}: life {int(traj[s])} failed without a spall (no initiation to relabel)")
            index.append(int(traj[s]))
            l10.append(dg.l10_seconds(deg.dynamic_load_rating_n, float(lab["radial_load_n"][s]),
                                      float(lab["speed_rpm"][s]), deg.life_exponent))
            init.append(float(lab["t_s"][s + spalled[0]]))
            life.append(float(lab["life_s"][s]))
    if not index:
        raise ConfigError("--data: no life")
    if not deg.initiation_log_sigma > 0:
        raise ConfigError(f"--data {first[0]}: degradation.initiation_log_sigma = 0 (ISO 281's Weibull a1): "
                          "relabelling needs the log-normal initiation's normal draw")
    return SimLives(np.array(index), np.array(l10), np.array(init), np.array(life), float(first[1][0]),
                    float(first[1][1]), deg.dynamic_load_rating_n, deg.life_exponent,
                    deg.initiation_life_factor * float(dg.reliability_factor(0.5)), deg.initiation_log_sigma)


def run_l10_s(run, lives: SimLives) -> float:
    """L10 (s) of a real run's condition (Run.condition), with the lives' load rating and exponent."""
    from generator.errors import ConfigError
    from generator.life import degradation as dg

    if run.condition is None:
        raise ConfigError(f"--runs: run {run.run_id} gives no operating condition (a PRONOSTIA name BearingC_N "
                          "gives it)")
    speed, load = run.condition
    return dg.l10_seconds(lives.c_n, load, speed, lives.exponent)


def fit_law(life_s, l10_s, propagation_s: float) -> tuple[float, float]:
    """(median in units of L10, log sigma): maximum likelihood of a log-normal on ln((life - P) / L10)."""
    from generator.errors import ConfigError

    life_s, l10_s = np.asarray(life_s, float), np.asarray(l10_s, float)
    if np.any(life_s <= propagation_s):
        raise ConfigError(f"a run's life is not longer than the lives' median propagation {propagation_s:g} s")
    x = np.log((life_s - propagation_s) / l10_s)
    return math.exp(float(x.mean())), float(x.std())


def relabel(lives: SimLives, median_l10: float, sigma: float) -> np.ndarray:
    """Each life's life (s) under the initiation law (median, sigma): its own normal draw, condition and
    propagation kept, rounded to whole intervals."""
    step = lives.interval_s
    z = (np.log(np.maximum(lives.initiation_s, step) / lives.l10_s) - math.log(lives.law_median_l10)) / lives.law_sigma
    new = median_l10 * np.exp(sigma * z) * lives.l10_s + lives.propagation_s
    return np.maximum(step, np.round(new / step) * step)


def training_set(lives: SimLives, life_s: np.ndarray, opts) -> dict:
    """The inputs, targets and weights of the snapshots of lives of ``life_s`` (the lives' index, condition and
    interval), drawn as generator.life.model.training_inputs draws them; the keys its fit functions read."""
    from generator.life import model

    step = lives.interval_s
    xs, ys, ws = [], [], []
    for j, l10, life in zip(lives.index, lives.l10_s, life_s):
        n = int(np.rint(life / step))
        t = np.arange(n) * step
        rng = np.random.default_rng([int(opts.seed), int(j)])
        take = np.sort(rng.choice(n, size=min(int(opts.samples_per_life), n), replace=False))
        xs.append(model.inputs(None, lives.fs_hz, t[take], step, float(l10), opts))
        ys.append(np.log(life - t[take]))
        ws.append(np.full(take.size, 1.0 / take.size))
    return {"x": np.concatenate(xs), "y": np.concatenate(ys), "w": np.concatenate(ws) / len(xs),
            "life_s": np.asarray(life_s, float), "l10_s": lives.l10_s, "interval_s": step}


def train(lives: SimLives, life_s: np.ndarray, opts):
    """generator.life.model's model trained on the lives relabelled to ``life_s``, as a RulModel."""
    from generator.life import model

    d = training_set(lives, life_s, opts)
    fit = model.fit_prior(d, opts) if model.regressor_of(opts) == "lognormal" else \
        model.fit_arrays(d["x"], d["y"], d["w"], opts)
    return model.RulModel({"options": asdict(opts), "n_inputs": int(d["x"].shape[1]), "prior": fit.get("prior"),
                           **{k: fit.get(k) for k in ("state_dict", "x_mean", "x_std", "y_mean", "y_std")},
                           "fs_hz": lives.fs_hz, "interval_s": lives.interval_s,
                           "dynamic_load_rating_n": lives.c_n, "life_exponent": lives.exponent})


def score(m, run) -> list[dict]:
    """The rows of ``run``'s cuts scored as `faultgen evaluate` scores them."""
    from generator.life import evaluate

    return evaluate.evaluate([run], m.predict, health_indicator=None)["runs"]


def parse_options(sets):
    from generator.errors import ConfigError
    from generator.life import model
    from generator.ml.options import parse_set

    opts = model.RulOptions.from_mapping(dict(parse_set(s, "regressor=mlp") for s in sets))
    if opts.vibration:
        raise ConfigError("--set vibration=true: relabelling moves the lives' ages, not their vibration, so it "
                          "cannot score a model that reads the vibration")
    return opts


def measure(args, opts, rec) -> None:
    from generator.errors import ConfigError
    from generator.life import baselines, metrics
    from generator.life.runs import read_runs

    t0 = time.perf_counter()
    lives = read_lives(args.data)
    runs = sorted(read_runs(args.runs), key=lambda r: r.run_id)
    if len(runs) < 3:
        raise ConfigError(f"--runs {args.runs}: {len(runs)} run(s); leaving one out needs three or more")
    l10 = {r.run_id: run_l10_s(r, lives) for r in runs}
    prop = float(np.median(lives.propagation_s))
    print(f"corpus_lives={lives.index.size}")
    print(f"corpus_law_median_l10={lives.law_median_l10:.4f}")
    print(f"corpus_law_sigma={lives.law_sigma:.4f}")
    print(f"propagation_median_s={prop:.0f}")
    print(f"regressor={opts.regressor}")
    print(f"condition={str(opts.condition).lower()}")
    print(f"runs={len(runs)}")

    def law(chosen):
        return fit_law([r.life_s for r in chosen], [l10[r.run_id] for r in chosen], prop)

    med_all, sig_all = law(runs)
    print(f"all_six_law_median_l10={med_all:.4f}")
    print(f"all_six_law_sigma={sig_all:.4f}")
    m_all = train(lives, relabel(lives, med_all, sig_all), opts)
    rows, all_acc, lobo_acc = [], [], []
    for run in runs:
        med, sig = law([r for r in runs if r is not run])
        held = score(train(lives, relabel(lives, med, sig), opts), run)
        full = score(m_all, run)
        for h, f in zip(held, full):
            rows.append({**h, "law_median_l10": med, "law_sigma": sig, "all_six_predicted_rul_s": f["predicted_rul_s"],
                         "all_six_accuracy": f["accuracy"]})
        lobo_acc.append([h["accuracy"] for h in held])
        all_acc.append([f["accuracy"] for f in full])
        print(f"{run.run_id}.lobo_law_median_l10={med:.4f}")
        print(f"{run.run_id}.lobo_law_sigma={sig:.4f}")
        print(f"{run.run_id}.lobo_phm2012_score={np.mean(lobo_acc[-1]):.4f}")
        print(f"{run.run_id}.relabelled_all_six_phm2012_score={np.mean(all_acc[-1]):.4f}")
    cut_list = baselines.all_cuts(runs)
    print(f"cuts={len(cut_list)}")
    print(f"relabelled_all_six_phm2012_score={np.mean(np.concatenate(all_acc)):.4f}")
    print(f"lobo_phm2012_score={np.mean(np.concatenate(lobo_acc)):.4f}")
    print(f"lobo_mape={metrics.mape([r['actual_rul_s'] for r in rows], [r['predicted_rul_s'] for r in rows]):.2f}")
    for kind in ("constant", "proportional"):
        print(f"best_{kind}_lobo_phm2012_score={baselines.leave_one_run_out(cut_list, kind):.4f}")
    print(f"bench_wall_s={time.perf_counter() - t0:.1f}")
    rec.data = {"options": asdict(opts), "cut_rows": rows}


def main(argv=None) -> int:
    root = Path(__file__).resolve().parent.parent
    sys.path.insert(0, str(root))
    from benchmarks.results import recording
    from generator.errors import ConfigError, one_line

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", action="append", required=True, type=Path,
                    help="a lives corpus folder or lives file (repeatable)")
    ap.add_argument("--runs", required=True, type=Path, help="folder of complete runs named BearingC_N")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="an option of the RUL model (generator.life.model.RulOptions)")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads (the perceptron's training)")
    ap.add_argument("--json", type=Path, help="write the figures here, with the commit, date and machine")
    args = ap.parse_args(argv)
    try:
        opts = parse_options(args.sets)
        if args.threads < 1:
            raise ConfigError(f"--threads {args.threads}: an integer >= 1")
        import torch

        torch.set_num_threads(args.threads)
        with recording(args.json, f"benchmarks/{NAME}.py", argv) as rec:
            measure(args, opts, rec)
    except ConfigError as exc:
        print(f"{NAME}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    if args.json:
        print(f"json={args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
