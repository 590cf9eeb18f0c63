"""``faultgen init --index INDEX.csv [--bearing PRESET|BEARING.toml] --out MACHINE.toml [--train-out FILE]
[--records N] [--classes ...] [--line-hz 50|60] [--overwrite]``: :func:`generator.machine_setup.init`.  The
two files are for editing by hand: an existing one is replaced only with ``--overwrite``."""

from __future__ import annotations

import argparse

HELP = "write a sweep config (and its training options) for your machine from a record index and its bearing"


def configure(p: argparse.ArgumentParser) -> None:
    from ..machine_setup import DEFAULT_RECORDS_PER_CLASS

    p.add_argument("--index", required=True, metavar="INDEX.csv", help="record index of your machine's records")
    p.add_argument("--bearing", metavar="PRESET|BEARING.toml", default=None,
                   help="the bearing: a preset name or a TOML file with a [bearing] table of its dimensions "
                        "(default: the index's bearing column)")
    p.add_argument("--out", required=True, metavar="MACHINE.toml", help="sweep config to write")
    p.add_argument("--train-out", metavar="TRAIN.toml", default=None,
                   help="training options to write (default: --out with .train.toml)")
    p.add_argument("--records", type=int, default=DEFAULT_RECORDS_PER_CLASS, metavar="N",
                   help=f"records per class (default {DEFAULT_RECORDS_PER_CLASS})")
    p.add_argument("--classes", default=None, metavar="A,B,...",
                   help="classes to simulate (default: those the index holds)")
    p.add_argument("--line-hz", type=float, default=60.0, help="the motor's supply, 50 or 60 Hz (default 60)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace MACHINE.toml and its training options if they exist (and the edits made in them)")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import ConfigError
    from ..machine_setup import init

    train_out = args.train_out or str(Path(args.out).with_suffix(".train.toml"))
    for flag, path in (("--out", args.out), ("--train-out", train_out)):
        if Path(path).is_file() and not args.overwrite:
            raise ConfigError(f"{flag} {path}: exists (it may hold your edits); --overwrite replaces it")
    classes = None if args.classes is None else [c.strip() for c in args.classes.split(",") if c.strip()]
    setup = init(args.index, args.bearing, args.out, train_out, records_per_class=args.records, classes=classes,
                 line_hz=args.line_hz)
    print(setup.summary(args.out, train_out))
    return 0
