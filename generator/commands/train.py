"""``faultgen train --data DIR [--data DIR2 ...] --out MODEL.pt [--recipe sim2real|plain] [--config TRAIN.toml]
[--set KEY=VALUE ...] [--epochs N] ...``: the flags of the training options come from
:class:`generator.ml.options.TrainConfig`'s declarations."""

from __future__ import annotations

import argparse

from ..validation import refuse

HELP = "train the fault classifier on corpora (CPU); recipe sim2real (default) or plain"

_ARG_TYPES = {"int": int, "float": float, "str": str, "transform": str}


def configure(p: argparse.ArgumentParser) -> None:
    from ..ml.options import FIELDS, RECIPES_HELP, TrainConfig, corpus_arguments, flag_of

    presets = {name: TrainConfig.preset(name) for name in RECIPES_HELP}

    p.add_argument("--data", action="append", default=None, metavar="DIR",
                   help="corpus folder (manifest.json or *.h5) or shard file; repeatable (required unless --finetune)")
    p.add_argument("--out", required=True, metavar="MODEL.pt", help="model file to write")
    p.add_argument("--task", choices=("fault", "rul"), default="fault",
                   help="fault: the fault classifier (default); rul: the remaining-useful-life model on files of "
                        "`faultgen life simulate` (generator.life.model)")
    p.add_argument("--finetune", metavar="MODEL.pt", default=None,
                   help="fine-tune this model file on labelled records of --index instead (its recipe, lr / 10, "
                        "no augmentation: generator.ml.adapt.finetune)")
    p.add_argument("--index", metavar="INDEX.csv", default=None, help="labelled records to fine-tune on")
    p.add_argument("--shots", type=int, default=None, metavar="K",
                   help="records per class to fine-tune on, a seeded choice (default: all the index holds)")
    corpus_arguments(p)  # --no-verify, --allow-incomplete
    from .index import add_duplicates_argument

    add_duplicates_argument(p)  # an index (--data INDEX.csv, --finetune's --index) that lists a record twice
    p.add_argument("--recipe", choices=tuple(RECIPES_HELP), default=None,
                   help=_escape("; ".join(f"{k}: {v}" for k, v in RECIPES_HELP.items())))
    p.add_argument("--config", metavar="TRAIN.toml", help="TOML file with a [train] table of options "
                   "([train.augment] for the augmentation's); flags override it")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="sets",
                   help="set any training option, VALUE in TOML syntax, e.g. --set augment.polarity=0 (repeatable)")
    opts = p.add_argument_group("training options (default: the recipe's)")
    for key, f in FIELDS.items():
        flag = flag_of(key)
        if flag is None or key == "recipe":
            continue
        m = f.metadata
        values = {name: cfg.get(key) for name, cfg in presets.items()}
        shown = (_short(values["sim2real"]) if len({repr(v) for v in values.values()}) == 1
                 else ", ".join(f"{name} {_short(v)}" for name, v in values.items()))
        kw = dict(dest=f"opt_{key}", default=None, help=_escape(f"{m['help']} (default: {shown})"))
        if m["kind"] == "bool":
            kw["action"] = argparse.BooleanOptionalAction
        elif m["kind"] == "strs":
            kw.update(action="append", metavar="NAME")
        else:
            kw["type"] = _ARG_TYPES[m["kind"]]
            if m["choices"]:
                kw["choices"] = m["choices"]
            else:
                kw["metavar"] = key.upper() if m["kind"] != "transform" else "CHAIN"
        opts.add_argument(flag, **kw)
    opts.add_argument("--no-class-weights", action="store_const", const="none", dest="opt_class_weights",
                      help="same as --class-weights none")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's choice)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _escape(text: str) -> str:
    return text.replace("%", "%%")


def _short(value) -> str:
    if isinstance(value, list) and value and isinstance(value[0], dict):
        return ",".join(v.get("name", "?") for v in value)
    return "unset" if value is None else str(value)


def run(args: argparse.Namespace) -> int:
    if args.task == "rul":
        from .life import train_rul

        return train_rul(args)
    import torch

    from ..errors import ConfigError
    from ..ml.options import FIELDS, flag_of, resolve
    from ..ml.train import train

    if args.threads is not None:
        if args.threads < 1:
            raise refuse("--threads", args.threads, "an integer >= 1")
        torch.set_num_threads(args.threads)
    flags = {}
    for key in FIELDS:
        value = getattr(args, f"opt_{key}", None)
        if value is not None:
            shown = " ".join(value) if isinstance(value, list) else value
            flags[key] = (value, f"{flag_of(key)} {shown}")
    if args.finetune is not None:
        return _finetune(args, flags)
    if args.index is not None or args.shots is not None:
        raise ConfigError("--index and --shots go with --finetune MODEL.pt")
    if not args.data:
        raise ConfigError("--data DIR is required (or --finetune MODEL.pt --index INDEX.csv)")
    cfg = resolve(args.recipe, args.config, args.sets, flags)
    from ..machine_setup import warn_short_window
    from ..ml.train import Corpus

    # each corpus opened once as a snapshot: shards checked against the manifest's sha256 (unless --no-verify),
    # an unfinished sweep refused on that same manifest (unless --allow-incomplete)
    _refuse_lives(args.data)
    corpus = Corpus(args.data, verify=not args.no_verify, allow_incomplete=args.allow_incomplete,
                    duplicates="drop" if args.drop_duplicates else "error")
    shortest = min(((int(min(s.lengths)), s.name) for s in corpus.sources  # an index names its rows itself
                    if len(s.lengths) and not str(s.name).lower().endswith(".csv")), default=None)
    if shortest is not None and shortest[0] < cfg.window:
        raise ConfigError(f"{shortest[1]}: records of {shortest[0]} samples are shorter than the {cfg.window}-sample "
                          f"window (window {cfg.window}: give at most {shortest[0]}, or a corpus of longer records)")
    warn_short_window(corpus, cfg)  # the window rule of faultgen init: one line when the window is too short
    ckpt = train(corpus, args.out, cfg, progress=not args.quiet)
    last = ckpt["history"][-1]
    print(f"wrote {args.out}: {ckpt['recipe']} recipe, {ckpt['arch']['name']} ({ckpt['n_parameters']} parameters), "
          f"classes {', '.join(ckpt['classes'])}, window {ckpt['window']} at {ckpt['fs_hz']:g} Hz, final training "
          f"accuracy {last['accuracy']:.3f}" + (f", validation {last['val_accuracy']:.3f}" if "val_accuracy" in last
                                                 else "") + f", config {ckpt['config_sha256'][:12]}")
    return 0


def _refuse_lives(paths) -> None:
    """``--data`` naming simulated lives (``faultgen life simulate``): one line pointing to ``--task rul``."""
    from pathlib import Path

    import h5py

    from ..errors import ConfigError
    from ..life.trajectory import FILE_TYPE as LIVES

    for p in map(Path, paths or []):
        first = [p] if p.is_file() else sorted(p.glob("*.h5"))[:1] if p.is_dir() else []
        for f in first:
            try:
                with h5py.File(f, "r") as h:
                    kind = h.attrs.get("file_type")
            except OSError:
                continue  # not HDF5: the corpus reader names it
            if kind == LIVES:
                raise ConfigError(f"{p}: simulated lives (faultgen life simulate), not fault records: a RUL model "
                                  "trains on them with --task rul (the fault classifier, on a corpus of faultgen sweep)")


def _finetune(args: argparse.Namespace, flags: dict) -> int:
    from ..errors import ConfigError
    from ..ml.adapt import finetune
    from ..ml.options import parse_set

    for name, value in (("--data", args.data), ("--recipe", args.recipe), ("--config", args.config)):
        if value:
            raise ConfigError(f"{name}: a fine-tune keeps the recipe of the model file it starts from")
    if args.index is None:
        raise ConfigError("--finetune needs --index INDEX.csv (the labelled records)")
    overrides = {}  # --set, then the dedicated flags (resolve's precedence)
    for text in args.sets:
        key, value = parse_set(text)
        overrides[key] = (value, f"--set {text}")
    overrides.update(flags)
    seed = overrides.pop("seed", (0, ""))[0]
    if args.drop_duplicates:
        from ..errors import warn
        from ..realdata.index import read_index

        args.index = read_index(args.index).drop_duplicates(warn)
    ckpt = finetune(args.finetune, args.index, args.out, shots=args.shots, seed=seed, overrides=overrides,
                    progress=not args.quiet)
    entry = ckpt["finetunes"][-1]
    print(f"wrote {args.out}: {args.finetune} fine-tuned on {len(entry['records'])} records "
          f"(shots {'all' if args.shots is None else args.shots}), seed {seed}, config {ckpt['config_sha256'][:12]}")
    return 0
