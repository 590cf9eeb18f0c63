"""``faultgen train --data DIR [--data DIR2 ...] --out MODEL.pt [--epochs N] [--window 2048] ...``."""

from __future__ import annotations

import argparse

HELP = "train the baseline 1-D CNN fault classifier on corpora (CPU)"


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", action="append", required=True, metavar="DIR",
                   help="corpus folder (manifest.json or *.h5) or shard file; repeatable")
    p.add_argument("--out", required=True, metavar="MODEL.pt", help="model file to write")
    p.add_argument("--epochs", type=int, default=10, help="passes over the training windows (default 10)")
    p.add_argument("--window", type=int, default=2048, help="samples per window (default 2048)")
    p.add_argument("--stride", type=int, default=None, help="samples between window starts (default: window)")
    p.add_argument("--channel", action="append", dest="channels", metavar="NAME", default=None,
                   help="signal channel to train on, repeatable (default: y, the load direction)")
    p.add_argument("--transform", default="normalize",
                   help="window transform chain: normalize (default), envelope, order, none, "
                        "or a comma chain such as envelope,normalize")
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--lr", type=float, default=1e-3, help="peak learning rate of the one-cycle schedule")
    p.add_argument("--weight-decay", type=float, default=1e-4)
    p.add_argument("--val-fraction", type=float, default=0.2,
                   help="share of records held out for validation, split by record (default 0.2; 0: none)")
    p.add_argument("--group-by", action="append", metavar="COLUMN", default=None,
                   help="keep records sharing this params column on one side of the split (repeatable)")
    p.add_argument("--no-class-weights", action="store_true", help="do not weight the loss by inverse class frequency")
    p.add_argument("--seed", type=int, default=0, help="seed for weights, dropout, shuffling and the split")
    p.add_argument("--workers", type=int, default=0, help="DataLoader worker processes (default 0)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's choice)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    import torch

    from ..ml.train import TrainConfig, train_on_corpora

    if args.threads is not None:
        if args.threads < 1:
            from ..errors import ConfigError

            raise ConfigError(f"--threads {args.threads}: must be at least 1")
        torch.set_num_threads(args.threads)
    cfg = TrainConfig(epochs=args.epochs, batch_size=args.batch_size, lr=args.lr, weight_decay=args.weight_decay,
                      seed=args.seed, window=args.window, stride=args.stride, channels=args.channels,
                      transform=args.transform, val_fraction=args.val_fraction, group_by=args.group_by,
                      class_weights="none" if args.no_class_weights else "balanced", num_workers=args.workers)
    ckpt = train_on_corpora(args.data, args.out, cfg, progress=not args.quiet)
    last = ckpt["history"][-1]
    print(f"wrote {args.out}: {ckpt['arch']['name']} ({ckpt['n_parameters']} parameters), classes "
          f"{', '.join(ckpt['classes'])}, window {ckpt['window']} at {ckpt['fs_hz']:g} Hz, final accuracy "
          f"{last['accuracy']:.3f}" + (f", validation {last['val_accuracy']:.3f}" if "val_accuracy" in last else "")
          + f", config {ckpt['config_sha256'][:12]}")
    return 0
