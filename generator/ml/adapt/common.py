"""What every adaptation method shares: the options (:class:`AdaptConfig`), the target records without their
labels (:func:`target_index`, :func:`load_target`), the members of an ensemble, the optimiser steps, the seeds,
and the adapted model file (:func:`derived_model_file`).  See :mod:`generator.ml.adapt`."""

from __future__ import annotations

import csv
import io
import json
import os
import sys
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
import torch
from torch import nn

from ...errors import ConfigError, warn
from ...validation import Option, Table, refuse
from ...io.hashing import canonical_sha256, file_sha256
from ...realdata.index import IndexRow, RecordIndex, read_index
from ..options import ADAPT_METHODS as METHODS, DEFAULT_ADAPT_METHOD as DEFAULT_METHOD
from .guard import GUARD_AGREEMENT, GUARD_CHANGES, GUARD_CONFIDENCE

UNLABELLED = "unlabelled"
"""The one label every target row gets before it is parsed: what the label column said is gone."""
TARGET_COLUMNS = ("path", "fs_hz", "speed_rpm", "variable", "channel", "scale", "bearing")
"""The only columns of a target index that adapt reads."""
ADAPT_KEY = 0xADA  # spawn key of every seed adapt derives
SOURCE_EPOCH = 1_000_000  # epoch keys of the source windows coral draws (apart from the training's epochs)


def _a(default, kind: str, help: str, flag: str | None = None, **kw):
    """A field of :class:`AdaptConfig` with its declaration (:class:`generator.validation.Option`)."""
    return field(default=default, metadata={"spec": dict(kind=kind, help=help, flag=flag, **kw)})


@dataclass(frozen=True)
class AdaptConfig:
    """How to adapt (see the module docstring); recorded in the adapted model file.  Each field is declared
    with its type, range and help (:data:`TABLE`, the adaptation options' table of the one option registry)."""

    method: str = _a(DEFAULT_METHOD, "str", "adaptation method (generator.ml.adapt)", "--method",
                     choices=tuple(METHODS))
    seed: int = _a(0, "int", "seed of dropout, batch order and source windows", "--seed", low=0, whole_floats=False)
    rounds: int = _a(3, "int", "cbst: self-training rounds", low=1)
    portion: float = _a(0.2, "float", "cbst: portion of each predicted class's records pseudo-labelled in round 1",
                        low=0, low_open=True, high=1)
    portion_step: float = _a(0.05, "float", "cbst: portion added per round", low=0)
    portion_max: float = _a(0.5, "float", "cbst: largest portion (>= portion)", low=0, low_open=True, high=1)
    epochs_per_round: int = _a(2, "int", "cbst: passes over the pseudo-labelled windows per round", low=1)
    lr: float = _a(1e-4, "float", "Adam learning rate of the fine-tuning steps (cbst, coral)", low=0, low_open=True)
    batch_size: int = _a(64, "int", "windows per optimiser step", low=1)
    coral_epochs: int = _a(3, "int", "coral: passes over the target windows", low=1)
    coral_lambda: float = _a(1.0, "float", "coral: weight of the CORAL loss", low=0)
    classes: tuple[str, ...] | None = _a(None, "strs", "the classes the user knows are on the machine (unset: "
                                         "estimated)", "--classes", optional=True)
    prior: str = _a("em", "str", "label-shift estimator: em (source-free) or bbse (needs source data)", "--prior",
                    choices=("em", "bbse"))
    guard: bool = _a(True, "bool", "keep the source model when the guard says the adapted one is worse",
                     "--no-guard")
    guard_confidence: float = _a(GUARD_CONFIDENCE, "float", "source-model window probability from which its call "
                                 "counts as confident (chosen on the 1797 rpm CWRU records: docs/predictions.md)",
                                 "--guard-confidence", low=0, low_open=True, high=1)
    guard_agreement: float = _a(GUARD_AGREEMENT, "float", "share of the confident source calls the adapted model "
                                "must keep", "--guard-agreement", low=0, low_open=True, high=1)
    guard_changes: int | None = _a(GUARD_CHANGES, "int", "record calls the adapted model may change (unset: any)",
                                   "--guard-changes", low=0, optional=True, whole_floats=False)

    def check(self) -> None:
        """Every value against its declaration (named by its flag where it has one), then portion <= max."""
        for option in TABLE:
            option.check(getattr(self, option.key), option.flag if option.key != "guard" else None)
        if self.portion > self.portion_max:
            raise refuse("portion", self.portion, f"<= portion_max = {self.portion_max:g}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "AdaptConfig":
        """From ``{"method": "coral", "rounds": 1, ...}``: each key looked up in :data:`TABLE`, the config checked."""
        for key in values:
            TABLE.lookup(key)
        config = cls(**values)
        config.check()
        return config

    def portions(self) -> list[float]:
        return [min(self.portion_max, self.portion + r * self.portion_step) for r in range(self.rounds)]


TABLE = Table("adaptation", "adaptation option", tuple(
    Option(f.name, f.metadata["spec"]["kind"], f.default, **{k: v for k, v in f.metadata["spec"].items() if k != "kind"})
    for f in fields(AdaptConfig)), title="Adaptation options", intro=(
    "The options of `faultgen adapt` (`generator.adapt`), recorded in the adapted model file; those without a "
    "flag are the Python API's (`generator.ml.adapt.AdaptConfig`)."))
"""The adaptation options as a table of the one option registry (:mod:`generator.validation`)."""



# --- the target: rows without labels, windows as the model sees them ------------------------------------
def target_index(index: str | Path | None = None, cwru: str | Path | None = None,
                 warn: Callable[[str], None] | None = None) -> RecordIndex:
    """The target rows of an index file or a CWRU folder, with :data:`TARGET_COLUMNS` only and every label
    :data:`UNLABELLED`.  Faults name the file and row as the index's own reader does."""
    if (index is None) == (cwru is None):
        raise ConfigError("give the target records with --index INDEX.csv or --cwru DIR")
    if cwru is not None:
        from ...realdata import cwru as registry

        if not Path(cwru).is_dir():
            raise ConfigError(f"{cwru}: no such folder")
        idx = registry.index(cwru, warn=warn)
        rows = [IndexRow(path=r.path, label=UNLABELLED, fs_hz=r.fs_hz, speed_rpm=r.speed_rpm, variable=r.variable,
                         channel=r.channel, scale=r.scale, bearing=r.bearing, where=r.where) for r in idx.rows]
        out = RecordIndex(rows, idx.base, idx.name)
    else:
        out = read_index(index, text_filter=unlabelled_text)
    if not out.rows:
        raise ConfigError(f"{out.name}: no records")
    return out


def unlabelled_text(text: str, name: str) -> str:
    """CSV text of an index keeping :data:`TARGET_COLUMNS` and a constant ``label``, line for line (so the
    index's reader names the same rows)."""
    reader = csv.reader(io.StringIO(text))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise ConfigError(f"{name}: empty index (needs a header with path, fs_hz, speed_rpm)") from None
    for col in ("path", "fs_hz", "speed_rpm"):
        if col not in header:
            raise ConfigError(f"{name}: no {col!r} column (the header needs path, fs_hz, speed_rpm)")
    keep = [c for c in TARGET_COLUMNS if c in header]
    where = [header.index(c) for c in keep]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(keep + ["label"])
    for lineno, cells in enumerate(reader, start=2):
        if not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
            w.writerow([])
            continue
        if len(cells) != len(header):
            raise ConfigError(f"{name} row {lineno}: {len(cells)} cells, the header has {len(header)}")
        w.writerow([cells[i] for i in where] + [UNLABELLED])
    return buf.getvalue()


@dataclass
class Target:
    """The target windows: features [N, channels, bins] (float32), the record of each window, and what
    the model file records of each record."""

    x: np.ndarray
    record: np.ndarray
    records: list[dict]

    @property
    def n_records(self) -> int:
        return len(self.records)


def relative_path(row: IndexRow, base: Path) -> str:
    p = Path(row.path)
    if p.is_absolute():
        p = Path(os.path.relpath(p, base))
    return p.as_posix()


def _warn_inputs(ckpt: Mapping[str, Any], src) -> None:
    """evaluate's warnings on the records (a rate below the model's, a speed or bearing outside its
    training domain), one line each."""
    from ..evaluate import input_warnings

    for line in input_warnings(dict(ckpt), src):
        warn(line)


def load_target(idx: RecordIndex, ckpt: Mapping[str, Any]) -> Target:
    """Every row of ``idx`` at the model's rate, in the model's windows (no overlap) and transform."""
    from ...realdata.source import IndexSource
    from ..dataset import WindowDataset

    src = IndexSource(idx, fs_hz=float(ckpt["fs_hz"]), channel_name=ckpt["channels"][0])
    _warn_inputs(ckpt, src)
    ds = WindowDataset([src], window=int(ckpt["window"]), stride=int(ckpt["window"]), transform=ckpt["transform"],
                       classes=(UNLABELLED,))  # a record shorter than one window: one line naming its row
    try:
        src.load_all()
        batch = ds.get_batch(np.arange(len(ds)), as_numpy=True)
        records = []
        for i, r in enumerate(idx.rows):
            records.append({"path": relative_path(r, idx.base), "sha256": file_sha256(src.files[i]),
                            "fs_hz": float(r.fs_hz), "speed_rpm": float(r.speed_rpm), "variable": src.variables[i],
                            "channel": r.channel, "scale": float(r.scale), "bearing": r.bearing,
                            "windows": int(ds.records["n_windows"][i])})
        return Target(np.ascontiguousarray(batch["x"], dtype=np.float32), np.asarray(batch["record"], np.int64),
                      records)
    finally:
        ds.close()


# --- the pieces of the methods ------------------------------------------------------------------------
def members(model: nn.Module) -> list[nn.Module]:
    from ..model import Ensemble

    return list(model.members) if isinstance(model, Ensemble) else [model]


def batch_norms(net: nn.Module) -> list[nn.modules.batchnorm._BatchNorm]:
    return [m for m in net.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]


def _train_mode(net: nn.Module, bn: bool, dropout: bool) -> None:
    net.train()
    for m in net.modules():
        if isinstance(m, nn.modules.batchnorm._BatchNorm) and not bn:
            m.eval()
        if isinstance(m, nn.Dropout) and not dropout:
            m.eval()


@torch.no_grad()
def record_probabilities(model: nn.Module, x: np.ndarray, record: np.ndarray, n_records: int,
                         chunk: int = 1024) -> np.ndarray:
    """Mean class probability over each record's windows, [records, classes] (float64)."""
    model.eval()
    prob = np.concatenate([torch.softmax(model(torch.as_tensor(x[i:i + chunk])), 1).double().numpy()
                           for i in range(0, len(x), chunk)])
    out = np.zeros((n_records, prob.shape[1]))
    np.add.at(out, record, prob)
    return out / np.maximum(np.bincount(record, minlength=n_records), 1)[:, None]


def embedding(net: nn.Module, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(logits, pooled features at ``head.1``) of one network."""
    store: list[torch.Tensor] = []
    hook = net.head[1].register_forward_hook(lambda m, i, o: store.append(o))
    try:
        logits = net(x)
    finally:
        hook.remove()
    return logits, store[0]


def seed_of(config: AdaptConfig, member: int, round_: int) -> int:
    ss = np.random.SeedSequence(config.seed, spawn_key=(ADAPT_KEY, member, round_))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def _optimise(net: nn.Module, steps: Callable[[int, torch.Generator], Any], epochs: int, lr: float, seed: int,
              bn_train: bool) -> list[float]:
    """The adaptation's optimiser steps on one network: for each epoch, Adam on the losses that ``steps(epoch,
    generator)`` yields; returns the mean loss per epoch."""
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    out = []
    for epoch in range(epochs):
        _train_mode(net, bn=bn_train, dropout=True)
        total, n = 0.0, 0
        for loss in steps(epoch, gen):
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += float(loss.detach())
            n += 1
        out.append(total / max(n, 1))
    net.eval()
    return out


def _batches(n: int, batch_size: int, gen: torch.Generator):
    perm = torch.randperm(n, generator=gen)
    return [perm[i:i + batch_size] for i in range(0, n, batch_size)]


def _balanced_weights(y: np.ndarray, n_classes: int) -> torch.Tensor:
    from ..train import class_weight_tensor

    return class_weight_tensor(y, n_classes, "balanced")


def warn_retired(ckpt: Mapping[str, Any], model_path) -> None:
    """One line when the model file names training options this version no longer has
    (:data:`generator.ml.options.RETIRED`): its source windows are drawn with today's augmentation."""
    from ..options import retired_options

    old = retired_options(ckpt["train_config"])
    if old:
        print(f"faultgen: warning: {model_path}: trained with augmentation options this version no longer has "
              f"({', '.join(old)}: the training-time physics, now in the corpus); its source windows are drawn "
              "with today's augmentation", file=sys.stderr)



def derived_model_file(ckpt: dict, model, history_key: str, entry: dict, identity: dict, out) -> dict:
    """The model file of ``model`` derived from the model file ``ckpt``: its fields, ``entry`` appended to
    its ``history_key`` list (``adaptations``, ``finetunes``), a config hash of ``identity``, the new
    weights and their checksum; written to ``out`` unless None."""
    from ..._version import __version__
    from ..modelfile import json_default as _json_default, save_checkpoint, weights_sha256

    doc = {k: v for k, v in ckpt.items() if k not in ("state_dict", "weights_sha256")}
    doc[history_key] = list(ckpt.get(history_key) or []) + [entry]
    doc["config_sha256"] = canonical_sha256(identity)
    doc["generator_version"], doc["torch_version"] = __version__, str(torch.__version__)
    doc = json.loads(json.dumps(doc, default=_json_default))
    doc["state_dict"] = model.state_dict()
    doc["weights_sha256"] = weights_sha256(doc["state_dict"])
    if out is not None:
        save_checkpoint(out, doc)
    return doc

