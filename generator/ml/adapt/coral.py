"""Deep CORAL with the source corpus (Sun & Saenko 2016; see :mod:`generator.ml.adapt`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import torch
from torch import nn

from ...errors import ConfigError
from .adabn import adabn
from .common import (SOURCE_EPOCH, AdaptConfig, Target, _balanced_weights, _batches, _optimise, embedding, members,
                     seed_of)


def coral_loss(fs: torch.Tensor, ft: torch.Tensor) -> torch.Tensor:
    """Deep CORAL: ``||C_S - C_T||_F^2 / (4 d^2)``, C the (unbiased) covariance of [n, d] features."""
    d = fs.shape[1]
    cs, ct = torch.cov(fs.T), torch.cov(ft.T)
    return ((cs - ct) ** 2).sum() / (4.0 * d * d)



def recorded_corpus(ckpt: Mapping[str, Any], model_path: str | Path | None = None) -> list[tuple[Path, str | None, str]]:
    """The training corpus the model file records, each path found: (path, its recorded manifest sha256, where it
    was found).  A relative path is as the training command was given it: it is looked for in the folder this
    command runs in, then in the model file's folder (a model trained beside its corpus and used from another
    folder); where both hold one, the one whose manifest is the recorded one.  Neither: a ConfigError naming
    both folders."""
    from ...io.snapshot import open_corpus

    out = []
    for e in ckpt.get("data") or []:
        if not (isinstance(e, dict) and e.get("path")):
            continue
        p, want = Path(e["path"]), e.get("manifest_sha256")
        places = [(p, "the folder this command runs in")]
        if not p.is_absolute() and model_path is not None:
            beside = Path(model_path).parent / p
            if beside.resolve() != p.resolve():
                places.append((beside, f"the model file's folder {Path(model_path).parent}"))
        found = [(q, where) for q, where in places if q.exists()]
        if not found:
            folders = " nor in ".join(["the folder this command runs in"] + [w for _, w in places[1:]])
            raise ConfigError(f"{p}: not found in {folders} (the model file's training corpus; --method coral "
                              "needs the source corpus: give --data DIR)")
        if want and len(found) > 1:
            def manifest(q: Path) -> str | None:
                try:
                    return open_corpus(q, verify=False).identity().get("manifest_sha256")
                except ConfigError:
                    return None
            found = [f for f in found if manifest(f[0]) == want] or found
        out.append((found[0][0], want, found[0][1]))
    return out


def source_data_paths(ckpt: Mapping[str, Any], data: Sequence[str | Path] | None,
                      model_path: str | Path | None = None) -> list[Path]:
    """The corpus coral draws source windows from: ``data`` (``--data``), else the model file's ``data``
    (:func:`recorded_corpus`)."""
    if not data:
        paths = [p for p, _, _ in recorded_corpus(ckpt, model_path)]
        if not paths:
            raise ConfigError("--method coral needs source data: the model file names no corpus (give --data DIR)")
        return paths
    paths = [Path(p) for p in data]
    for p in paths:
        if not p.exists():
            raise ConfigError(f"{p}: not found (--data; --method coral needs the source corpus: give --data DIR)")
    return paths


def check_source_corpus(ckpt: Mapping[str, Any], corpus) -> None:
    """One line naming the shard when the source corpus cannot give the model's input: another sample rate,
    no channel the model reads, no record of its classes, records shorter than its window, no speed_rpm
    column for an order-domain transform."""
    from .. import transforms as T
    from ..dataset import refuse_missing_speed

    fs, window, classes = float(ckpt["fs_hz"]), int(ckpt["window"]), list(ckpt["classes"])
    transform = T.from_spec(ckpt["transform"])
    if transform.needs_speed:  # the source windows go through the model's transform: each record's speed
        refuse_missing_speed(corpus.sources, transform.chain)
    usable = 0
    for s in corpus.sources:
        if abs(s.fs_hz - fs) > 1e-9 * fs:
            raise ConfigError(f"{s.name}: source corpus at fs_hz {s.fs_hz:g}, the model's is {fs:g} (--method coral "
                              "needs a corpus like the model's training corpus)")
        missing = [c for c in ckpt["channels"] if c not in s.channels]
        if missing:
            raise ConfigError(f"{s.name}: source corpus has no channel {missing[0]!r} (has {', '.join(s.channels)}), "
                              f"the model reads {', '.join(ckpt['channels'])}")
        mine = np.asarray([s.classes[i] in classes for i in s.labels], dtype=bool)
        shortest = int(np.asarray(s.lengths)[mine].min()) if mine.any() else window
        if shortest < window:
            raise ConfigError(f"{s.name}: source records of {shortest} samples, shorter than the model's "
                              f"{window}-sample window")
        usable += int(mine.sum())
    if not usable:
        names = ", ".join(map(str, corpus.paths or [s.name for s in corpus.sources]))
        raise ConfigError(f"{names}: no source records of the model's classes ({', '.join(classes)})")


def source_windows(ckpt: Mapping[str, Any], corpus, seed: int, epoch: int) -> tuple[np.ndarray, np.ndarray]:
    """One epoch of source windows as the model's recipe draws them (its sampler, augmentation and
    transform), from the adaptation's own seed."""
    from .. import transforms as T
    from ..options import TrainConfig
    from ..train import RandomWindows, augmentation

    cfg = dataclasses.replace(TrainConfig.from_dict(ckpt["train_config"]), seed=seed)
    read = tuple(ckpt["channels"])
    memory = corpus.in_memory(read, ckpt["classes"])
    sampler = RandomWindows(memory, np.arange(len(memory)), cfg, T.from_spec(ckpt["transform"]),
                            augmentation(cfg))
    return sampler.features(epoch)


def partial_class_weights(prior: Sequence[float] | None, keep: np.ndarray | None, n_classes: int) -> np.ndarray:
    """PADA's class weights (Cao, Ma, Long & Wang, "Partial adversarial domain adaptation", ECCV 2018): each
    source class weighed by its estimated target share over the largest, 0 for a class that dropped out."""
    p = np.ones(n_classes) if prior is None else np.asarray(prior, dtype=np.float64)
    if keep is not None:
        p = p * np.asarray(keep, dtype=bool)
    return p / p.max() if p.max() > 0 else np.ones(n_classes)


def _coral(model: nn.Module, target: Target, config: AdaptConfig, ckpt, corpus, classes, log,
           keep: np.ndarray | None = None, prior: Sequence[float] | None = None) -> list[dict]:
    """Deep CORAL on ``model`` (in place).  Partial-set: source windows of a class that dropped out
    (``keep`` False) are left out of both losses, and the cross-entropy weighs each kept class by
    :func:`partial_class_weights`."""
    xt_all = torch.from_numpy(target.x)
    history = []
    feats = {}
    for e in range(config.coral_epochs):
        xs, ys = source_windows(ckpt, corpus, config.seed, SOURCE_EPOCH + e)
        if keep is not None:
            mine = np.asarray(keep, dtype=bool)[ys]
            xs, ys = xs[mine], ys[mine]
        feats[e] = (torch.from_numpy(xs), torch.from_numpy(ys.astype(np.int64)))
    gamma = torch.as_tensor(partial_class_weights(prior, keep, len(classes)), dtype=torch.float32)
    loss_ce = nn.CrossEntropyLoss(weight=_balanced_weights(feats[0][1].numpy(), len(classes)) * gamma)
    parts = []

    def steps(epoch, gen):
        xs, ys = feats[epoch]
        tb = _batches(len(xt_all), config.batch_size, gen)
        sb = _batches(len(ys), config.batch_size, gen)
        for i, t in enumerate(tb):
            s = sb[i % len(sb)]
            if len(t) < 2 or len(s) < 2:
                continue
            logits, f = embedding(net, torch.cat([xs[s], xt_all[t]]))
            ce, cl = loss_ce(logits[:len(s)], ys[s]), coral_loss(f[:len(s)], f[len(s):])
            parts.append((float(ce.detach()), float(cl.detach())))
            yield ce + config.coral_lambda * cl

    for j, net in enumerate(members(model)):
        parts.clear()
        losses = _optimise(net, steps, config.coral_epochs, config.lr, seed_of(config, j, 0), bn_train=True)
        adabn(net, target.x)
        ce, cl = np.mean(parts, axis=0) if parts else (float("nan"), float("nan"))
        history.append({"member": j + 1, "loss": losses, "mean_ce": float(ce), "mean_coral": float(cl)})
        log(f"member {j + 1}: loss per epoch " + ", ".join(f"{v:.4f}" for v in losses))
    return history


