"""``faultgen evaluate --model MODEL.pt (--index INDEX.csv | --cwru DIR) [--records N ...] [--by-speed] [--json FILE]
[--plot FILE.png] [--per-record] [--signatures] [--abstain-below C] [--temperature T] [--confidence SIGNAL]
[--record-probability RULE]``; a RUL model: ``faultgen evaluate --model RUL.pt --runs DIR [--truth TRUTH.csv]
[--json F] [--plot F.png|DIR] [--per-run]`` (:mod:`generator.commands.evaluate_rul`)."""

from __future__ import annotations

import argparse
import os

from ..validation import refuse

HELP = ("evaluate a trained model on real records (window and record accuracy, confusion matrix); a RUL model on "
        "run-to-failure runs (PHM 2012 score, alpha-lambda accuracy)")


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", required=True, metavar="MODEL.pt", help="model file written by `faultgen train`")
    from .evaluate_rul import add_arguments as add_rul_arguments

    add_rul_arguments(p)  # --runs, --truth, --per-run: a model of `faultgen train --task rul`
    add_record_arguments(p)
    p.add_argument("--stride", type=int, default=None, help="samples between windows (default: the model's window)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's choice)")
    p.add_argument("--by-speed", action="store_true",
                   help="also print window and record recall per speed and class (the JSON always has by_speed)")
    p.add_argument("--json", metavar="FILE", help="write the metrics as JSON")
    p.add_argument("--plot", metavar="FILE.png",
                   help="draw the confusion matrix, the records' reliability diagram and the risk-coverage curve")
    p.add_argument("--per-record", action="store_true",
                   help="also print each record's call, calibrated probability and confidence")
    p.add_argument("--signatures", action="store_true",
                   help="beside each call, whether its class's kinematic line is visible (`faultgen signatures`; "
                        "implies --per-record)")
    p.add_argument("--abstain-below", type=float, default=None, metavar="C",
                   help="leave records whose confidence (--confidence, 0..1) is below C uncalled; the "
                        "risk-coverage curve shows what each C gives")
    p.add_argument("--temperature", type=float, default=None, metavar="T",
                   help="temperature of the reported probabilities (default: the model file's, else 1, chosen on "
                        "CWRU's 1797 rpm records; no label of yours is read; 2 was the earlier default)")
    p.add_argument("--confidence", default=None, metavar="SIGNAL",
                   help="what orders the records for abstention: entropy (default: 1 - normalised entropy of the "
                        "record's mean probability), vote-share, margin, window-agreement, mean-probability, "
                        "line-first or line-prominence (these two read the kinematic lines, as --signatures)")
    p.add_argument("--record-probability", default=None, metavar="RULE",
                   help="a record's probability from its windows': mean (default), product (tempered, normalised "
                        "geometric mean) or vote-share (Laplace-smoothed)")


def add_record_arguments(p: argparse.ArgumentParser) -> None:
    """--index / --cwru, --channel and --records: the labelled real records (also `faultgen signatures`)."""
    src = p.add_mutually_exclusive_group()
    src.add_argument("--index", metavar="INDEX.csv", default=None,
                     help="record index: CSV with columns path, label, fs_hz, speed_rpm and optionally variable, "
                          "channel, scale, group, bearing (`faultgen cwru index DIR` writes one)")
    src.add_argument("--cwru", metavar="DIR", default=None,
                     help="folder of CWRU records, .mat and/or .npz, any subset: shorthand for --index of its "
                          "index (default without --index: $FAULTGEN_CWRU_DIR, else the per-user data folder)")
    p.add_argument("--channel", default=None,
                   help="CWRU accelerometer: DE, FE or BA (default: each record's own end, FE for fan-end faults)")
    p.add_argument("--records", nargs="+", metavar="N", default=None,
                   help="only the records with these numbers or ranges of them, e.g. 97 105-108 (an index's "
                        "`record` column; with --cwru, CWRU record numbers)")
    from .index import add_duplicates_argument

    add_duplicates_argument(p)


def record_arguments(args: argparse.Namespace) -> tuple[str | None, list | None]:
    """The checked (channel, records) of :func:`add_record_arguments` (an index checks its ``--records`` itself:
    :meth:`generator.realdata.index.RecordIndex.select_records`)."""
    from ..errors import ConfigError
    from ..realdata.cwru import check_channel

    if args.index and args.channel:
        raise ConfigError("--channel selects a CWRU sensor; an index names each record's array itself")
    channel = check_channel(args.channel) if args.channel else None
    return channel, args.records  # numbers or ranges (105-108): of the CWRU registry, or of an index's record column


def run(args: argparse.Namespace) -> int:
    from . import evaluate_rul

    if args.threads is not None:  # as train and adapt take it
        if args.threads < 1:
            raise refuse("--threads", args.threads, "an integer >= 1")
        import torch

        torch.set_num_threads(args.threads)
    if evaluate_rul.is_rul(args):  # a model of `faultgen train --task rul`: scored on run-to-failure runs
        return evaluate_rul.run(args)
    evaluate_rul.refuse_rul_options(args)
    from ..errors import ConfigError
    from ..realdata.cwru import default_dir

    if args.stride is not None and args.stride < 1:
        raise refuse("--stride", args.stride, "an integer >= 1")
    if args.abstain_below is not None and not 0 <= args.abstain_below <= 1:
        raise ConfigError(f"--abstain-below {args.abstain_below:g}: a confidence between 0 and 1")
    if args.temperature is not None and not args.temperature > 0:
        raise ConfigError(f"--temperature {args.temperature:g}: must be positive")
    channel, records = record_arguments(args)
    from ..io.atomic import published_together, write_json
    from ..ml.evaluate import evaluate_cwru, evaluate_index, format_by_speed, format_evaluation, format_records

    extra = {"temperature": args.temperature, "abstain_below": args.abstain_below, "signatures": args.signatures,
             "confidence": args.confidence, "record_probability": args.record_probability}

    if args.index:
        from ..errors import warn
        from ..realdata.index import read_index

        index = read_index(args.index).drop_duplicates(warn) if args.drop_duplicates else args.index
        result = evaluate_index(args.model, index, stride=args.stride, records=records, **extra)
        title = f"{args.model} on the records of {args.index}"
    else:
        directory = args.cwru or default_dir()
        if not args.cwru and not directory.is_dir():  # neither source given: say how to give one
            if not os.path.isfile(args.model):  # the model file is the first thing a user hears of
                raise ConfigError(f"{args.model}: model file not found")
            raise ConfigError(f"give the records to evaluate on: --index INDEX.csv (your own records) or --cwru DIR "
                              f"(no CWRU folder at the default {directory}; `faultgen cwru download` fetches it, "
                              "FAULTGEN_CWRU_DIR names another)")
        result = evaluate_cwru(args.model, directory, channel=channel, stride=args.stride, records=records,
                               **extra)
        title = f"{args.model} on CWRU records in {directory}" + (f" (channel {channel})" if channel else "")
    print(format_evaluation(result, title=title))
    if args.by_speed:
        print("\n" + format_by_speed(result["by_speed"]))
    if args.per_record or args.signatures:
        print("\n" + format_records(result))
    with published_together():  # the JSON and the plot, or neither
        if args.json:
            write_json(result, args.json)
        if args.plot:
            from ..plots import evaluation_figure, save_figure

            save_figure(evaluation_figure(result), args.plot)
    return 0
