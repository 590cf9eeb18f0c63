"""Few-shot fine-tuning on a few labelled target records (``faultgen train --finetune``; see
:mod:`generator.ml.adapt`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ...errors import ConfigError, warn
from ...io.hashing import file_sha256
from ...realdata.index import IndexRow, RecordIndex, read_index
from ...validation import refuse
from .common import ADAPT_KEY, _warn_inputs, derived_model_file, members, relative_path, warn_retired


def choose_shots(rows: Sequence[IndexRow], classes: Sequence[str], shots: int | None, seed: int) -> list[IndexRow]:
    """``shots`` rows per class (all when None or fewer): rows sorted by path, a seeded choice per class;
    returned in path order."""
    out = []
    for ci, c in enumerate(classes):
        mine = sorted((r for r in rows if r.label == c), key=lambda r: r.path)
        if shots is not None and len(mine) > shots:
            rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(ADAPT_KEY, 0x5407, ci)))
            mine = [mine[i] for i in sorted(rng.choice(len(mine), shots, replace=False).tolist())]
        out += mine
    return sorted(out, key=lambda r: r.path)


FINETUNE_DEFAULTS = {"windows_per_record": 32}
"""Options of the model's recipe a fine-tune replaces (and the learning rate: a tenth of the recipe's)."""
FINETUNE_KEEPS = ("members", "channels", "transform", "window", "classes", "coord")
"""Options a fine-tune takes from the model file (an override is refused)."""
FINETUNE_SAMPLER = ("val_fraction", "windows", "stride", "group_by")
"""Options of the window sampler and the split a fine-tune has none of (an override is refused): it draws
``windows_per_record`` random windows from every given record."""


def finetune(model_path: str | Path, index, out: str | Path | None, shots: int | None = None, seed: int = 0,
             overrides: Mapping[str, tuple[Any, str]] | None = None, progress: bool = True,
             log: Callable[[str], None] = print) -> dict[str, Any]:
    """Fine-tune the model file ``model_path`` on ``shots`` labelled records per class of ``index`` (a CSV
    path or a :class:`RecordIndex`) through :func:`generator.ml.train.fit`; write ``out`` and return its dict.
    ``overrides``: {option key: (value, as written)} on top of the fine-tune's config."""
    from ...realdata.source import IndexSource
    from .. import transforms as T
    from ..dataset import WindowDataset
    from ..evaluate import check_model_input
    from ..options import TrainConfig, flag_of
    from ..modelfile import load_checkpoint
    from ..train import Corpus, RandomWindows, class_weight_tensor, fit

    if shots is not None and (isinstance(shots, bool) or shots < 1):
        raise refuse("--shots", shots, "an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"--seed {seed}: must be an integer >= 0")
    ckpt, model = load_checkpoint(model_path)
    check_model_input(ckpt, model_path)
    warn_retired(ckpt, model_path)
    idx = index if isinstance(index, RecordIndex) else read_index(index)
    classes = list(ckpt["classes"])
    for r in idx.rows:
        if r.label not in classes:
            raise ConfigError(f"{r.where}: class {r.label!r} is not one of the model's ({', '.join(classes)})")
    rows = choose_shots(idx.rows, classes, shots, seed)
    if not rows:
        raise ConfigError(f"{idx.name}: no records")
    absent = [c for c in classes if not any(r.label == c for r in rows)]
    if absent:
        warn(f"{idx.name}: no record of {', '.join(absent)}: the fine-tune shows the model none of "
             f"{'that class' if len(absent) == 1 else 'these classes'} (what it knows of "
             f"{'it' if len(absent) == 1 else 'them'} may fade)")
    if shots is not None:
        few = {c: n for c in classes if 0 < (n := sum(r.label == c for r in rows)) < shots}
        if few:
            warn(f"{idx.name}: fewer records than --shots {shots} for " + ", ".join(
                f"{c} ({n})" for c, n in few.items()) + ": all of them are used (the model file lists them)")
    chosen = RecordIndex(rows, idx.base, idx.name)
    nets = members(model)
    cfg = TrainConfig.from_dict(ckpt["train_config"])
    cfg = dataclasses.replace(cfg, augment_kind="none", val_fraction=0.0, windows="random", stride=None,
                              group_by=None, seed=seed, lr=cfg.lr / 10, channels=list(ckpt["channels"]),
                              members=len(nets), **FINETUNE_DEFAULTS)
    for key, (value, written) in (overrides or {}).items():
        if key in FINETUNE_KEEPS:
            raise ConfigError(f"{written}: a fine-tune keeps the model's {key}")
        if key in FINETUNE_SAMPLER:
            raise ConfigError(f"{written}: a fine-tune draws random windows from every given record (no "
                              f"validation split, no grid windows; {flag_of('windows_per_record')} sets how many)")
        cfg.set(key, value, written)
    cfg.check()
    src = IndexSource(chosen, fs_hz=float(ckpt["fs_hz"]), channel_name=ckpt["channels"][0])
    _warn_inputs(ckpt, src)
    WindowDataset([src], window=cfg.window, classes=classes).close()  # metadata only: a short record names its row
    src.load_all()
    corpus = Corpus([src])
    memory = corpus.in_memory(tuple(ckpt["channels"]), classes)
    sampler = RandomWindows(memory, np.arange(len(memory)), cfg, T.from_spec(ckpt["transform"]), None)
    targets = sampler.targets()
    weights = class_weight_tensor(targets, len(classes), cfg.class_weights)
    arch = dict(ckpt["arch"]["members"][0]) if ckpt["arch"].get("name") == "ensemble" else dict(ckpt["arch"])
    counts = np.bincount(memory.labels, minlength=len(classes))
    log(f"fine-tuning {len(nets)} model(s) on {len(rows)} records (" + ", ".join(
        f"{c} {n}" for c, n in zip(classes, counts)) + f"), {cfg.windows_per_record} random windows each per "
        f"epoch, {cfg.epochs} epochs, lr {cfg.lr:g}")
    tuned, history = fit(sampler, cfg, arch, weights, progress=progress, log=log,
                         init=[n.state_dict() for n in nets])
    records = [{"path": relative_path(r, chosen.base), "label": r.label, "sha256": file_sha256(f),
                "fs_hz": float(r.fs_hz), "speed_rpm": float(r.speed_rpm), "variable": v}
               for r, f, v in zip(rows, src.files, src.variables)]
    entry = {"from": {"model_sha256": file_sha256(model_path), "config_sha256": ckpt.get("config_sha256")},
             "shots": shots, "seed": seed, "train_config": cfg.identity(), "records": records, "history": history}
    return derived_model_file(ckpt, tuned, "finetunes", entry,
                              {k: entry[k] for k in ("from", "shots", "seed", "train_config", "records")}, out)


