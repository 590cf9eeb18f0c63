"""``faultgen adapt --model M.pt (--index INDEX.csv | --cwru DIR) --out M2.pt [--method adabn|cbst|coral]
[--classes C,C] [--prior em|bbse] [--no-guard] [--guard-changes N] [--data DIR ...] [--no-verify]
[--allow-incomplete] [--seed N]``: adapt a
model to unlabelled records of the target machine (:mod:`generator.ml.adapt`; the records' labels are never
read).  One line says the estimated class shares, the classes dropped and what the guard kept."""

from __future__ import annotations

import argparse

from ..validation import refuse

HELP = "adapt a trained model to unlabelled records of the target machine (AdaBN, self-training, CORAL)"


def configure(p: argparse.ArgumentParser) -> None:
    from ..ml.options import ADAPT_METHODS as METHODS, DEFAULT_ADAPT_METHOD as DEFAULT_METHOD, corpus_arguments

    p.add_argument("--model", required=True, metavar="MODEL.pt", help="model file written by `faultgen train`")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--index", metavar="INDEX.csv", default=None,
                     help="record index of the target records; only path, fs_hz, speed_rpm, variable, channel, "
                          "scale and bearing are read (a label column may be absent; it is never read)")
    src.add_argument("--cwru", metavar="DIR", default=None, help="folder of CWRU records as the target "
                     "(their registry labels are dropped before anything is read)")
    p.add_argument("--out", required=True, metavar="MODEL.pt", help="adapted model file to write")
    p.add_argument("--method", default=DEFAULT_METHOD, metavar="NAME",
                   help="; ".join(f"{k}: {v}" for k, v in METHODS.items()) + f" (default: {DEFAULT_METHOD})")
    p.add_argument("--data", action="append", default=None, metavar="DIR",
                   help="source corpus for --method coral (default: the corpus recorded in the model file)")
    p.add_argument("--classes", default=None, metavar="C,C",
                   help="the classes on the target machine, if known (comma-separated; default: estimated from "
                        "the records, classes with less than half a record's share drop out)")
    p.add_argument("--prior", default="em", choices=("em", "bbse"),
                   help="estimator of the target's class shares: em (Saerens et al. 2002, default) or bbse "
                        "(Lipton et al. 2018; reads the source corpus)")
    p.add_argument("--no-guard", action="store_true",
                   help="write the adapted model even when the guard says it is worse than the source model")
    p.add_argument("--guard-confidence", type=float, default=None, metavar="P",
                   help="source-model window probability from which its call counts as confident (default 0.8)")
    p.add_argument("--guard-agreement", type=float, default=None, metavar="S",
                   help="share of the confident source calls the adapted model must keep (default 0.95)")
    p.add_argument("--guard-changes", type=int, default=None, metavar="N",
                   help="record calls the adapted model may change (default 0)")
    corpus_arguments(p)  # --no-verify, --allow-incomplete: how the source corpus (--data) is opened
    from .index import add_duplicates_argument

    add_duplicates_argument(p)
    p.add_argument("--seed", type=int, default=0, help="seed of dropout, batch order and source windows (default 0)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's choice)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def run(args: argparse.Namespace) -> int:
    import torch

    from ..errors import ConfigError
    from ..errors import warn as user_warning
    from ..ml.adapt import AdaptConfig, adapt, target_index

    if args.threads is not None:
        if args.threads < 1:
            raise refuse("--threads", args.threads, "an integer >= 1")
        torch.set_num_threads(args.threads)
    classes = None if args.classes is None else tuple(c.strip() for c in args.classes.split(","))
    guard = {k: v for k, v in (("guard_confidence", args.guard_confidence),
                               ("guard_agreement", args.guard_agreement),
                               ("guard_changes", args.guard_changes)) if v is not None}
    config = AdaptConfig(method=args.method, seed=args.seed, classes=classes, prior=args.prior,
                         guard=not args.no_guard, **guard)
    config.check()
    if args.data and config.method != "coral" and config.prior != "bbse":
        raise ConfigError(f"--data: only --method coral and --prior bbse read source data (--method {config.method} "
                          "is source-free)")
    from ..ml.modelfile import load_checkpoint

    loaded = load_checkpoint(args.model)  # the model file's faults come before the records'
    if args.index is None and args.cwru is None:
        from ..realdata.cwru import default_dir

        args.cwru = str(default_dir())
    idx = target_index(index=args.index, cwru=args.cwru, warn=user_warning)
    if args.drop_duplicates:
        idx = idx.drop_duplicates(user_warning)
    log = (lambda msg: None) if args.quiet else print
    doc = adapt(args.model, idx, config, out=args.out, data=args.data, log=log, loaded=loaded, say=print,
                verify=not args.no_verify, allow_incomplete=args.allow_incomplete)
    entry = doc["adaptations"][-1]
    kept = (entry.get("guard") or {}).get("kept", "adapted")
    dropped = (entry.get("decision") or {}).get("dropped") or []
    what = config.method if kept == "adapted" else "source weights (guard)"
    what += f", {', '.join(dropped)} masked out of its calls" if dropped else ""
    print(f"wrote {args.out}: {what} on {len(entry['records'])} records "
          f"({sum(r['windows'] for r in entry['records'])} windows), seed {config.seed}, "
          f"config {doc['config_sha256'][:12]}")
    return 0
