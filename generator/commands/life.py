"""``faultgen life simulate CONFIG --lives N --out DIR|FILE.h5 [--first I] [--jobs J] [--lives-per-shard K]
[--resume | --overwrite] [--seed S] [--set KEY=VALUE]`` and ``faultgen life likeness --sim DIR|FILE [--runs DIR] [--plot P]``: simulated bearing lives, run to failure,
and their likeness to real run-to-failure records (generator/life/)."""

from __future__ import annotations

import argparse

from ..validation import refuse

HELP = "simulated bearing lives run to failure (simulate) and their likeness to real runs (likeness)"


def configure(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="life_command", metavar="ACTION", required=True)
    s = sub.add_parser("simulate", help="simulate lives of a lives config (configs/pronostia.toml) into a corpus "
                                        "folder of shards (or one HDF5 file)",
                       description="simulate lives of a lives config into a corpus folder: shards of whole lives "
                                   "and a manifest, published atomically, resumable (--resume); --out FILE.h5 "
                                   "writes one HDF5 file instead")
    s.add_argument("config", metavar="CONFIG", help="lives config (TOML: [static], [life], [degradation])")
    s.add_argument("--lives", type=int, required=True, metavar="N", help="number of lives")
    s.add_argument("--first", type=int, default=0, metavar="I",
                   help="index of the first life (default 0): lives I .. I+N-1, the same whichever file holds them")
    s.add_argument("--out", required=True, metavar="DIR|FILE.h5", dest="lives_out",  # args.out: a file only
                   help="the corpus folder to write (a name ending in .h5: one file of lives instead)")
    s.add_argument("--jobs", type=int, default=1, metavar="J", help="worker processes (the lives do not depend on it)")
    s.add_argument("--lives-per-shard", type=int, default=None, metavar="K",
                   help="lives in each shard file of a corpus folder (default 8)")
    again = s.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true",
                       help="continue the corpus in DIR (the same command): simulate only the shards its manifest "
                            "does not list with their bytes")
    again.add_argument("--overwrite", action="store_true", help="replace what DIR holds")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--seed", type=int, default=None, metavar="S", help="the config's seed, replaced")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="sets",
                   help="replace a key (life.*, degradation.*, or a [static] simulator key), VALUE in TOML syntax")
    s.set_defaults(_life=_simulate)
    k = sub.add_parser("likeness", help="simulated lives beside real runs: RMS, kurtosis, band RMS against life",
                       description="simulated lives beside real runs: RMS, kurtosis, band RMS against normalised life")
    k.add_argument("--sim", required=True, metavar="DIR|FILE.h5", help="a corpus folder or file of `faultgen life simulate`")
    k.add_argument("--runs", default=None, metavar="DIR",
                   help="real runs: .npz files or acc_NNNNN.csv folders (default $FAULTGEN_PRONOSTIA_DIR)")
    k.add_argument("--plot", default=None, metavar="P.png", help="draw the curves")
    k.set_defaults(_life=_likeness)


def run(args: argparse.Namespace) -> int:
    return args._life(args)


def _overrides(args: argparse.Namespace) -> dict:
    from ..ml.options import parse_set

    out = {}
    for text in args.sets:
        key, value = parse_set(text, example="life.interval_s=20")
        _known_set_key(key, text)
        out[key] = value
    if args.seed is not None:
        out["seed"] = args.seed
    return out


def _known_set_key(key: str, text: str) -> None:
    """A ``--set`` key a lives config takes (top-level, ``life.*``, ``degradation.*`` or a simulator key), else
    one ConfigError naming the ``--set`` as written, with the closest key."""
    from ..life.degradation import TABLE as DEGRADATION
    from ..life.trajectory import LIFE_TABLE
    from ..params import BY_KEY
    from ..validation import unknown

    if key.startswith("life."):
        known = [k for k in LIFE_TABLE.by_key if k.count(".") == 1]
        noun = LIFE_TABLE.noun
    elif key.startswith("degradation."):
        known, noun = list(DEGRADATION.by_key), DEGRADATION.noun
    else:
        known, noun = ["seed", "name", *BY_KEY], "key of a lives config"
    if key not in known:
        raise unknown(key, noun, known, as_written=f"--set {text}")


def _simulate(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from ..errors import ConfigError
    from ..life import trajectory as tj

    if args.lives < 1:
        raise refuse("--lives", args.lives, "an integer >= 1")
    if args.first < 0:
        raise ConfigError(f"--first {args.first}: must be >= 0")
    if args.jobs < 1:
        raise refuse("--jobs", args.jobs, "an integer >= 1")
    if not Path(args.config).is_file():
        raise ConfigError(f"{args.config}: no such config file")
    spec = tj.load_spec(args.config, _overrides(args))
    t0 = time.perf_counter()
    if not _one_file(args.lives_out):
        return _simulate_corpus(args, spec, t0)
    for flag, given in (("--lives-per-shard", args.lives_per_shard is not None), ("--resume", args.resume),
                        ("--overwrite", args.overwrite)):
        if given:
            raise ConfigError(f"{flag}: for a corpus folder; --out {args.lives_out} names one file (give a folder)")
    from ..cli import check_outputs

    args.out = args.lives_out  # one output file: checked and reported as every command's --out
    check_outputs(args)
    lives = tj.simulate_lives(spec, range(args.first, args.first + args.lives), jobs=args.jobs)
    tj.write_lives(args.out, spec, lives=lives)
    n = sum(life.acc.shape[0] for life in lives)
    shortest, longest = min(x.life_s for x in lives), max(x.life_s for x in lives)
    print(f"wrote {args.out}: {len(lives)} lives (indices {args.first}..{args.first + args.lives - 1}, seed "
          f"{spec.seed}), {n} snapshots, lives {shortest:.0f}-{longest:.0f} s, {time.perf_counter() - t0:.1f} s")
    return 0


def _one_file(out: str) -> bool:
    """Whether ``--out`` names one file of lives (a name ending in .h5 or .hdf5, or an existing file)."""
    from pathlib import Path

    return Path(out).suffix.lower() in (".h5", ".hdf5") or Path(out).is_file()


def _simulate_corpus(args: argparse.Namespace, spec, t0: float) -> int:
    import sys
    import time

    from ..life import corpus

    res = corpus.simulate_corpus(spec, args.lives_out, args.lives, first=args.first, jobs=args.jobs,
                                 lives_per_shard=args.lives_per_shard or corpus.DEFAULT_LIVES_PER_SHARD,
                                 resume=args.resume, overwrite=args.overwrite, progress=not args.quiet)
    last = args.first + args.lives - 1
    if res.failed:
        f = res.failed[0]
        print(f"faultgen: error: life {f['record_index']} failed ({f['reason']}); {res.shards_done} of "
              f"{res.shards_planned} shards listed in {args.lives_out}/manifest.json", file=sys.stderr)
        return 1
    if res.shards_this_run == 0 and res.complete:
        print(f"{args.lives_out}: complete already, nothing to do ({res.lives} lives, {res.shards_done} shards checked)")
        return 0
    print(f"wrote {args.lives_out}: {res.lives} lives (indices {args.first}..{last}, seed {spec.seed}) in "
          f"{res.shards_done} shards ({res.shards_this_run} this run, {res.resumed_from} kept), "
          f"{time.perf_counter() - t0:.1f} s")
    return 0


def _likeness(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np

    from ..errors import ConfigError
    from ..life import corpus, likeness
    from ..life import runs as life_runs

    if not Path(args.sim).exists():
        raise ConfigError(f"--sim {args.sim}: no such file or folder")
    runs_dir = args.runs or life_runs.default_dir()
    if runs_dir is None:
        raise ConfigError(f"--runs DIR: no folder of real runs given and ${life_runs.ENV_DIR} is not set")
    sim = corpus.read_runs(args.sim)  # a lives file, or a corpus folder's checked shards
    real = life_runs.read_runs(runs_dir)
    res = likeness.compare(real, sim)
    print(f"simulated_lives={len(sim)}")
    print(f"simulated_life_median_s={np.median([r.life_s for r in sim]):.0f}")
    print(f"real_life_median_s={np.median([r.life_s for r in real]):.0f}")
    print("\n".join(likeness.distance_lines(res)))
    if args.plot:
        likeness.plot(res, args.plot)
        print(f"plot={args.plot}")
    return 0


RUL_REFUSAL = ("an option of the fault classifier; --task rul takes --data, --out, --seed, --threads, --quiet and "
               "--set KEY=VALUE (generator.life.model.RulOptions)")
"""The one wording of every option ``faultgen train --task rul`` refuses (after the option's name)."""


def train_rul(args: argparse.Namespace) -> int:
    """``faultgen train --task rul --data LIVES.h5 [--data ...] --out M.pt [--seed S] [--set KEY=VALUE]
    [--threads T]``: the RUL model of generator.life.model on simulated lives (``--set`` takes the fields
    of :class:`generator.life.model.RulOptions`)."""
    import tomllib

    import torch

    from ..errors import ConfigError
    from ..life import model

    refused = [(flag, value is not None) for flag, value in (
        ("--finetune", args.finetune), ("--index", args.index), ("--shots", args.shots), ("--recipe", args.recipe),
        ("--config", args.config))]
    refused += [(flag, bool(getattr(args, dest, False))) for flag, dest in (
        ("--no-verify", "no_verify"), ("--allow-incomplete", "allow_incomplete"), ("--drop-duplicates", "drop_duplicates"))]
    refused += [(f"--{name[4:].replace('_', '-')}", value is not None) for name, value in sorted(vars(args).items())
                if name.startswith("opt_") and name != "opt_seed"]
    for flag, given in refused:
        if given:
            raise ConfigError(f"{flag}: {RUL_REFUSAL}")
    if not args.data:
        raise ConfigError("--data LIVES.h5 is required (a file of `faultgen life simulate`; repeatable)")
    if args.threads is not None:
        if args.threads < 1:
            raise refuse("--threads", args.threads, "an integer >= 1")
        torch.set_num_threads(args.threads)
    values = {}
    for text in args.sets:
        key, sep, value = text.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {text}: expected KEY=VALUE")
        if key.strip() not in model.RUL_TABLE.by_key:
            from ..validation import unknown

            raise unknown(key.strip(), model.RUL_TABLE.noun, model.RUL_TABLE.by_key, as_written=f"--set {text}")
        try:
            values[key.strip()] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            raise ConfigError(f"--set {text}: VALUE is not TOML (a number, true/false)") from None
    if getattr(args, "opt_seed", None) is not None:
        values["seed"] = args.opt_seed
    opts = model.RulOptions.from_mapping(values)
    progress = None if args.quiet else (lambda h: print(f"step {h['step']}: loss {h['loss']:.4f}, training "
                                                        f"accuracy {h['train_accuracy']:.4f}", flush=True))
    ckpt = model.train(args.data, args.out, opts, progress=progress)
    print(f"wrote {args.out}: RUL model on {ckpt['lives']} simulated lives ({ckpt['snapshots']} snapshots, "
          f"{len(ckpt['data'])} file{'s' * (len(ckpt['data']) != 1)}), {ckpt['n_inputs']} inputs, final training PHM 2012 accuracy "
          f"{ckpt['history'][-1]['train_accuracy']:.4f}, lives config {ckpt['lives_config_sha256'][:12]}")
    return 0
