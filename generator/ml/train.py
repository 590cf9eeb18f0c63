"""Training the baseline classifier, and the model file that carries everything needed to apply it.

``fit(ds, train_idx, val_idx, config)`` trains on any :class:`generator.ml.dataset.WindowDataset`
(synthetic shards or CWRU records alike); ``train_on_corpora`` is what ``faultgen train`` runs:
open the corpora, split by record, fit, save.  Determinism: everything random (initial weights,
dropout, shuffling) comes from ``config.seed``; the global torch RNG is forked, not reseeded, so the
caller's random state is left as it was.

Model file (``torch.save`` of a plain dict, loadable with ``weights_only=True``): ``format`` =
"faultgen-model", ``format_version``, ``classes``, ``window``, ``stride``, ``fs_hz``, ``channels``,
``transform`` (spec list), ``input_length``, ``arch``, ``state_dict``, ``bearing`` (presets and
geometry of the training data), ``train_config``, ``config_sha256`` (of the training config and the
data's identity), ``data``, ``history``, ``generator_version``, ``torch_version``.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import torch
from torch import nn

from .. import __version__
from ..errors import ConfigError
from . import CLASSES
from .dataset import WindowDataset, corpus_files, open_sources
from .loader import make_loader
from .splits import split_records
from .model import arch_for, build_model, n_parameters

MODEL_FORMAT = "faultgen-model"
MODEL_FORMAT_VERSION = 1


@dataclass
class TrainConfig:
    epochs: int = 10
    batch_size: int = 64
    lr: float = 1e-3
    weight_decay: float = 1e-4
    seed: int = 0
    window: int = 2048
    stride: int | None = None  # None: window (no overlap)
    channels: list[str] | None = None  # None: "y" if the data has it, else its first channel
    transform: str = "normalize"
    val_fraction: float = 0.2
    group_by: list[str] | None = None
    class_weights: str = "balanced"  # or "none"
    num_workers: int = 0
    classes: list[str] = field(default_factory=lambda: list(CLASSES))

    def check(self) -> None:
        for name in ("epochs", "batch_size", "window"):
            if getattr(self, name) < 1:
                raise ConfigError(f"--{name.replace('_', '-')} {getattr(self, name)}: must be at least 1")
        if self.stride is not None and self.stride < 1:
            raise ConfigError(f"--stride {self.stride}: must be at least 1")
        if not 0 <= self.val_fraction < 1:
            raise ConfigError(f"--val-fraction {self.val_fraction}: must be in [0, 1)")
        if self.lr <= 0:
            raise ConfigError(f"--lr {self.lr}: must be positive")
        if self.class_weights not in ("balanced", "none"):
            raise ConfigError(f"class_weights {self.class_weights!r}: use 'balanced' or 'none'")
        if self.num_workers < 0:
            raise ConfigError(f"--workers {self.num_workers}: must be >= 0")


def config_sha256(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def class_weight_tensor(targets: np.ndarray, n_classes: int, mode: str) -> torch.Tensor | None:
    if mode == "none":
        return None
    counts = np.bincount(targets[targets >= 0], minlength=n_classes).astype(float)
    present = counts > 0
    w = np.zeros(n_classes)
    w[present] = counts.sum() / (present.sum() * counts[present])
    return torch.tensor(w, dtype=torch.float32)


@torch.no_grad()
def predict(model: nn.Module, ds: WindowDataset, indices=None, batch_size: int = 256,
            num_workers: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(probabilities [N, K], window indices [N], records [N]) of the windows ``indices`` (default all)."""
    model.eval()
    idx = np.arange(len(ds)) if indices is None else np.asarray(indices, dtype=np.int64)
    probs, order = [], []
    for batch in make_loader(ds, idx, batch_size=batch_size, num_workers=num_workers):
        probs.append(torch.softmax(model(batch["x"]), dim=1).numpy())
        order.append(batch["index"].numpy())
    if not probs:
        return np.zeros((0, model.head[-1].out_features)), idx, ds.window_records(idx)
    order = np.concatenate(order)
    return np.concatenate(probs), order, ds.window_records(order)


def fit(ds: WindowDataset, train_idx, val_idx, config: TrainConfig, progress: bool = True,
        log: Callable[[str], None] = print) -> tuple[nn.Module, list[dict]]:
    """Train a fresh model on windows ``train_idx`` of ``ds``; per-epoch validation on ``val_idx``."""
    from tqdm import tqdm

    train_idx = np.asarray(train_idx, dtype=np.int64)
    val_idx = np.asarray(val_idx if val_idx is not None else [], dtype=np.int64)
    if not len(train_idx):
        raise ConfigError("no training windows (records shorter than the window?)")
    k = len(ds.classes)
    arch = arch_for(len(ds.channels), k, ds.out_length)
    weights = class_weight_tensor(ds.targets(train_idx), k, config.class_weights)
    history: list[dict] = []
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)
        model = build_model(arch)
        model.arch = arch
        opt = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
        loader = make_loader(ds, train_idx, batch_size=config.batch_size, shuffle=True, seed=config.seed,
                             num_workers=config.num_workers)
        sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=config.lr, total_steps=config.epochs * len(loader))
        loss_fn = nn.CrossEntropyLoss(weight=weights)
        for epoch in range(config.epochs):
            model.train()
            total, correct, loss_sum = 0, 0, 0.0
            bar = tqdm(loader, desc=f"epoch {epoch + 1}/{config.epochs}", unit="batch", leave=False,
                       disable=not progress, file=sys.stderr)
            for batch in bar:
                x, y = batch["x"], batch["y"]
                logits = model(x)
                loss = loss_fn(logits, y)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                sched.step()
                n = len(y)
                total += n
                loss_sum += loss.item() * n
                correct += int((logits.argmax(1) == y).sum())
                bar.set_postfix(loss=f"{loss_sum / total:.3f}", acc=f"{correct / total:.3f}")
            entry = {"epoch": epoch + 1, "loss": loss_sum / total, "accuracy": correct / total}
            if len(val_idx):
                prob, order, _ = predict(model, ds, val_idx, num_workers=0)
                entry["val_accuracy"] = float((prob.argmax(1) == ds.targets(order)).mean())
            history.append(entry)
            log(f"epoch {epoch + 1}/{config.epochs}: loss {entry['loss']:.4f}, accuracy {entry['accuracy']:.3f}"
                + (f", validation accuracy {entry['val_accuracy']:.3f}" if "val_accuracy" in entry else ""))
    model.eval()
    return model, history


def bearing_info(ds: WindowDataset) -> dict[str, Any]:
    """Bearing presets and geometry of the training records (from their ``bearing`` column)."""
    from ..bearing import PRESETS

    names = sorted({str(b) for b in ds.records.get("bearing", []) if b is not None})
    info: dict[str, Any] = {"presets": names,
                            "geometry": {n: PRESETS[n].to_dict() for n in names if n in PRESETS}}
    overrides = {}
    for col in ("n_balls", "ball_diameter_mm", "pitch_diameter_mm", "outer_diameter_mm", "contact_angle_deg"):
        vals = ds.records.get(col)
        if vals is not None and vals.dtype.kind in "fiu":
            vals = np.unique(vals[np.isfinite(vals.astype(float))])
            if len(vals):
                overrides[col] = vals.tolist()
    if overrides:
        info["overrides"] = overrides
    return info


def make_checkpoint(model: nn.Module, ds: WindowDataset, config: TrainConfig, history: list[dict],
                    data: list[dict], split: dict[str, int]) -> dict[str, Any]:
    train_config = asdict(config)
    # execution details that do not change the result stay out of the hash
    identity = {"train_config": {k: v for k, v in train_config.items() if k != "num_workers"}, "data": data}
    meta = {
        "format": MODEL_FORMAT, "format_version": MODEL_FORMAT_VERSION,
        "classes": list(ds.classes), "window": ds.window, "stride": ds.stride, "fs_hz": ds.fs_hz,
        "channels": list(ds.channels), "transform": ds.transform.spec(), "input_length": ds.out_length,
        "arch": dict(model.arch),
        "bearing": bearing_info(ds), "train_config": train_config, "config_sha256": config_sha256(identity),
        "data": data, "split": split, "history": history, "n_parameters": n_parameters(model),
        "generator_version": __version__, "torch_version": str(torch.__version__),
    }
    # plain JSON types only, so the file loads with torch.load(weights_only=True)
    meta = json.loads(json.dumps(meta, default=_json_default))
    meta["state_dict"] = model.state_dict()
    return meta


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def save_checkpoint(path: str | Path, checkpoint: dict[str, Any]) -> Path:
    from ..shards import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        torch.save(checkpoint, tmp)
    return path


def load_checkpoint(path: str | Path) -> tuple[dict[str, Any], nn.Module]:
    """(checkpoint dict, model in eval mode); ConfigError if ``path`` is not a faultgen model file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: model file not found")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise ConfigError(f"{path}: not a faultgen model ({type(exc).__name__})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != MODEL_FORMAT:
        raise ConfigError(f"{path}: not a faultgen model (no format tag {MODEL_FORMAT!r})")
    if ckpt.get("format_version", 0) > MODEL_FORMAT_VERSION:
        raise ConfigError(f"{path}: model format {ckpt['format_version']} is newer than this faultgen reads")
    try:
        model = build_model(ckpt["arch"])
        model.arch = dict(ckpt["arch"])
        model.load_state_dict(ckpt["state_dict"])
    except (KeyError, ValueError, RuntimeError, TypeError) as exc:
        raise ConfigError(f"{path}: damaged faultgen model ({exc})".splitlines()[0]) from None
    model.eval()
    return ckpt, model


def data_identity(paths: Sequence[str | Path]) -> list[dict]:
    """What the training data was: per corpus path, its shards, record count, manifest hash, config hashes."""
    out = []
    for p in paths:
        p = Path(p)
        files = corpus_files(p)
        manifest = p / "manifest.json" if p.is_dir() else None
        entry = {"path": str(p), "shards": [f.name for f in files]}
        if manifest is not None and manifest.is_file():
            entry["manifest_sha256"] = hashlib.sha256(manifest.read_bytes()).hexdigest()
        out.append(entry)
    return out


def default_channels(ds_channels: Sequence[str]) -> list[str]:
    return ["y"] if "y" in ds_channels else [ds_channels[0]]


def train_on_corpora(paths: Sequence[str | Path], out: str | Path, config: TrainConfig, progress: bool = True,
                     log: Callable[[str], None] = print) -> dict[str, Any]:
    """Open corpora, split by record (seeded), fit, save the model file; returns the checkpoint."""
    config.check()
    sources = open_sources(paths)
    channels = config.channels or default_channels(sources[0].channels)
    config.channels = list(channels)
    ds = WindowDataset(sources, window=config.window, stride=config.stride, channels=channels,
                       transform=config.transform, classes=config.classes, other="skip")
    if ds.n_skipped:
        log(f"left out {ds.n_skipped} record(s) of classes other than {', '.join(ds.classes)}")
    if config.val_fraction > 0:
        parts = split_records(ds, (1 - config.val_fraction, config.val_fraction), seed=config.seed,
                              group_by=config.group_by)
    else:
        parts = {"train": np.arange(ds.n_records), "val": np.zeros(0, dtype=np.int64)}
    train_idx, val_idx = ds.record_windows(parts["train"]), ds.record_windows(parts["val"])
    counts = np.bincount(ds.targets(train_idx), minlength=len(ds.classes)) if len(train_idx) else []
    log(f"training on {len(parts['train'])} records ({len(train_idx)} windows: "
        + ", ".join(f"{c} {n}" for c, n in zip(ds.classes, counts)) + f"), validating on {len(parts['val'])} "
        f"records ({len(val_idx)} windows); window {ds.window} at {ds.fs_hz:g} Hz, channels {','.join(ds.channels)}, "
        f"transform {ds.transform.describe()}")
    model, history = fit(ds, train_idx, val_idx, config, progress=progress, log=log)
    split = {"train_records": int(len(parts["train"])), "val_records": int(len(parts["val"])),
             "train_windows": int(len(train_idx)), "val_windows": int(len(val_idx))}
    ckpt = make_checkpoint(model, ds, config, history, data_identity(paths), split)
    save_checkpoint(out, ckpt)
    ds.close()
    return ckpt
