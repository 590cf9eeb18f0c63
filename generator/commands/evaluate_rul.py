"""``faultgen evaluate --model RUL.pt --runs DIR|INDEX.csv|LIVES [--truth TRUTH.csv] [--speed-rpm RPM --load-n N]
[--json F] [--plot F.png|DIR] [--per-run]``:
a model of ``faultgen train --task rul`` scored on run-to-failure runs (:mod:`generator.life.evaluate`).
``faultgen evaluate`` comes here when its model file is a RUL model (:func:`generator.life.evaluate.model_task`);
a fault classifier keeps the evaluation on labelled records (``commands/evaluate.py``)."""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

RUL_OPTIONS = {"runs": "--runs", "truth": "--truth", "per_run": "--per-run", "rul_speed_rpm": "--speed-rpm",
               "load_n": "--load-n"}
"""The options of a RUL model's evaluation only."""
SHARED = {"command", "model", "json", "plot"}
"""The options both evaluations take."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """--runs, --truth and --per-run (a RUL model's), and what :func:`refuse_fault_options` needs."""
    g = p.add_argument_group("a RUL model (`faultgen train --task rul`)")
    g.add_argument("--runs", metavar="DIR", default=None,
                   help="run-to-failure runs to score a RUL model on: a folder of .npz files (acc, t_s, fs_hz) "
                        "and/or folders of acc_NNNNN.csv files (default: $FAULTGEN_PRONOSTIA_DIR), a run-to-failure "
                        "index (faultgen index DIR --runs --out INDEX.csv), or simulated lives (a corpus folder or "
                        "file of faultgen life simulate, each life a run); without --truth each run is "
                        "complete and is cut at 0.1, ..., 0.9 of its life; --plot F.png draws every run in one "
                        "figure, --plot DIR one figure per run")
    g.add_argument("--speed-rpm", dest="rul_speed_rpm", type=float, default=None, metavar="RPM",
                   help="the shaft speed of every run of --runs (default: each run's own: its index row, its "
                        "simulated life, its PRONOSTIA name BearingC_N)")
    g.add_argument("--load-n", type=float, default=None, metavar="N",
                   help="the radial load of every run of --runs (default: each run's own, as --speed-rpm)")
    g.add_argument("--truth", metavar="TRUTH.csv", default=None,
                   help="the runs are already cut: CSV with columns run,actual_rul_s (the RUL at each run's last "
                        "snapshot, s)")
    g.add_argument("--per-run", action="store_true",
                   help="also print every scored cut and each run's alpha-lambda points")
    p.set_defaults(_evaluate_options=functools.partial(_options, p))


def _options(p: argparse.ArgumentParser) -> dict[str, tuple[str, object]]:
    """dest -> (flag, default) of every option of the command (those other modules add included)."""
    return {a.dest: (a.option_strings[0], a.default) for a in p._actions if a.option_strings}


def is_rul(args: argparse.Namespace) -> bool:
    from ..life.evaluate import model_task

    return model_task(args.model) is not None


def refuse_rul_options(args: argparse.Namespace) -> None:
    """A fault classifier given --runs, --truth or --per-run: one line naming the option."""
    from ..errors import ConfigError

    if not Path(args.model).is_file():
        return  # the classifier's reader says the file is missing
    for dest, flag in RUL_OPTIONS.items():
        if getattr(args, dest, None) not in (None, False):
            raise ConfigError(f"{flag}: an option of a RUL model's evaluation; {args.model} is not a model of "
                              "`faultgen train --task rul` (a fault classifier is scored on --index or --cwru)")


def refuse_fault_options(args: argparse.Namespace) -> None:
    """A RUL model given an option of the fault classifier's evaluation (--cwru, --index, --stride, ...): one
    line naming it."""
    from ..errors import ConfigError

    options = args._evaluate_options()
    for dest, value in vars(args).items():
        if dest.startswith("_") or dest in SHARED or dest in RUL_OPTIONS or dest not in options:
            continue
        flag, default = options[dest]
        if value == default:
            continue
        if dest in ("cwru", "index"):
            raise ConfigError(f"{flag}: labelled records are scored by a fault classifier; {args.model} is a RUL "
                              "model (`faultgen train --task rul`): give --runs DIR of run-to-failure runs")
        raise ConfigError(f"{flag}: an option of a fault classifier's evaluation; {args.model} is a RUL model, "
                          "which takes --runs, --truth, --speed-rpm, --load-n, --json, --plot and --per-run")


def run(args: argparse.Namespace) -> int:
    import os

    from ..errors import ConfigError
    from ..io.atomic import published_together, write_json
    from ..life.evaluate import evaluate_model, format_rul_evaluation, load_inputs, source_files
    from ..life.plots import check_plot_target, save_plots
    from ..life.runs import ENV_DIR, default_dir

    refuse_fault_options(args)
    runs_dir = args.runs or default_dir()
    if runs_dir is None:
        raise ConfigError(f"--runs DIR: {args.model} is a RUL model, scored on run-to-failure runs (.npz files or "
                          f"folders of acc_NNNNN.csv files; or set {ENV_DIR})")
    if args.truth is not None and not Path(args.truth).is_file():
        raise ConfigError(f"--truth {args.truth}: no such file")
    if not Path(runs_dir).exists():
        raise ConfigError(f"--runs {runs_dir}: no such file or folder")
    read = source_files(runs_dir) + ([Path(args.truth)] if args.truth else [])
    read_real = {os.path.realpath(p): p for p in read}
    for flag, value in (("--json", args.json), ("--plot", args.plot)):
        if value is not None and os.path.realpath(value) in read_real:
            raise ConfigError(f"{flag} {value}: is {read_real[os.path.realpath(value)]}, which this command reads; "
                              "write it to another file")
    if args.plot is not None:
        check_plot_target(args.plot)
    result = evaluate_model(load_inputs(args.model, runs_dir, args.truth, speed_rpm=args.rul_speed_rpm,
                                        load_n=args.load_n))
    print(format_rul_evaluation(result, per_run=args.per_run))
    with published_together():  # the JSON and the figures, or none
        if args.json:
            write_json(result, args.json)
        if args.plot:
            written = save_plots(result, args.plot)
    if args.plot and len(written) > 1:
        print(f"\nwrote {len(written)} figures to {args.plot}")
    return 0
