"""Adapting a sim-trained model to a target machine: unlabelled records (``faultgen adapt``) and a few
labelled ones (``faultgen train --finetune``).

One module per method (:mod:`.adabn`, :mod:`.cbst`, :mod:`.coral`, :mod:`.finetune`), the pieces they
share (:mod:`.common`), the label-shift estimate (:mod:`generator.ml.labelshift`) and the guard (:mod:`.guard`).
:func:`adapt` runs, in order: the source model's probabilities on the target windows; the target's class
shares (EM of Saerens et al. 2002 by default, BBSE of Lipton et al. 2018 with ``prior="bbse"``) and the
classes that drop out (or ``--classes``); the method, pseudo-labelling only the kept classes (coral: the
source windows of the kept classes only, the partial-set idea of PADA, Cao et al. 2018); the guard, which
keeps the source model's weights when the adapted model drops too many of the source model's confident calls
or changes a record call; one line saying what was estimated and decided. The kept classes are the model
file's decision: ``faultgen evaluate`` masks the others out.

Unsupervised adaptation (:func:`adapt`) changes a model file's weights using the target records'
signals only.  **The labels of the target records are never read**: :func:`target_index` keeps the
columns ``path``, ``fs_hz``, ``speed_rpm``, ``variable``, ``channel``, ``scale`` and ``bearing`` of an
index (``label``, ``group`` and every other column are dropped before the rows are parsed; an index
without a ``label`` column is accepted), and the rows of ``--cwru`` lose their label, group and
registry columns the same way.  Each record is cut into the windows evaluation uses (the model's
window, no overlap) and transformed as the model file says.  Methods (``--method``):

``adabn``
    Adaptive batch normalisation: Li, Wang, Shi, Liu & Hou, "Revisiting batch normalization for
    practical domain adaptation", ICLR workshop 2017 (arXiv 1603.04779; Pattern Recognition 80, 2018).
    Every BatchNorm layer's running mean and variance are replaced by the target's: the statistics are
    reset, ``momentum = None`` (a cumulative average), the network is put in training mode with its
    dropout off, and all target windows go through it in one full batch under ``no_grad``, so each
    layer's statistics are the exact population statistics of the target windows (the earlier layers
    already normalised with the target's).  Nothing else changes.  Per ensemble member.
    (UDTL's ``--adabn`` in Zhao et al., IEEE TIM 2021, ZhaoZhibin/UDTL, does a few passes at the
    default momentum, which leaves part of the source statistics in; we checked the idea there.)

``cbst`` (the default)
    AdaBN, then class-balanced self-training: Zou, Yu, Vijaya Kumar & Wang, "Unsupervised domain
    adaptation for semantic segmentation via class-balanced self-training", ECCV 2018 (policy of the
    authors' code yzou2/CBST: portion 0.2, +0.05 per round, at most 0.5).  A record is one machine state,
    so pseudo-labels are **per record**, from the ensemble's record-mean probability ``P_r``: for every
    class ``k`` the threshold ``lambda_k`` is the confidence of the record at the top ``portion`` of the
    records predicted as ``k`` (at least one), and record ``r`` is labelled ``argmax_k P_rk / lambda_k``
    when that ratio is at least 1, else left out (:func:`cbst_select`).  Class-balanced thresholds keep a
    large, confident class from taking every pseudo-label.  Every member is then fine-tuned on all
    windows of the labelled records (cross-entropy weighted by inverse pseudo-label frequency, Adam,
    ``lr``, BatchNorm statistics frozen at the target's, dropout on), AdaBN runs again, and the next
    round grows the portion.  Source-free: it needs the model file and the target records only.

``coral``
    AdaBN, then Deep CORAL: Sun & Saenko, "Deep CORAL: correlation alignment for deep domain
    adaptation", ECCV 2016 workshops (LNCS 9915); CORAL: Sun, Feng & Saenko, AAAI 2016.  Loss
    ``CE(source) + coral_lambda * ||C_S - C_T||_F^2 / (4 d^2)`` with ``C`` the covariance of a batch's
    ``d``-dimensional features at the pooled layer (``head.1``, d = 64), source and target windows in
    one batch (:func:`coral_loss`; the same formula as UDTL's ``loss/CORAL.py`` and skada's
    ``deepcoral_loss``, which we checked against).  It needs source data: the training corpus recorded
    in the model file (its ``data`` paths) or ``--data DIR``, at the model's rate, with its channel, records of
    its classes at least one window long (:func:`check_source_corpus`); the source windows are drawn and augmented
    by the model's own recipe (:class:`generator.ml.train.RandomWindows`, an epoch key of its own), once
    per epoch of the adaptation.  AdaBN on the target ends it.

Not skada (scikit-adaptation, BSD-3): it has no AdaBN and no deep self-training, its default DANN
domain classifier ends in a softmax over one output (a constant, so no gradient, in 0.6.0), and it
draws from torch's global random state.  Label shift is the pitfall of every method here: a target
whose classes are far from balanced (CWRU's drive end: 1 normal record in 46) moves the target
statistics toward its large classes; the class-balanced thresholds are CBST's answer to it.

Determinism: all randomness (dropout, batch order, source windows) comes from
``numpy.random.SeedSequence(seed, spawn_key=(0xADA, member, round))`` inside
``torch.random.fork_rng``; the same model, target files (in the same row order), method, options,
seed and torch thread count give the same model file bytes, whatever the columns adapt does not read
hold (``tests/test_adapt.py::test_labels_are_never_read``).

The adapted model file is the source model file with new weights, a new ``config_sha256`` and one more
entry in ``adaptations``: ``method``, ``citation``, ``options`` (:class:`AdaptConfig`), ``seed``,
``from`` (sha256 of the input model file and its ``config_sha256``), ``records`` (per target record:
path relative to the index's folder, sha256 of the signal file, fs_hz, speed_rpm, variable, channel,
scale, bearing, windows), ``source_data`` (the corpus identity, coral only) and ``history`` (per round:
thresholds, pseudo-labelled records per class, losses; no wall times).  ``faultgen evaluate`` reads it
like any model file.

Few-shot fine-tuning (:func:`finetune`, ``faultgen train --finetune M.pt --index I.csv [--shots K]``):
K labelled records per class (records sorted by path, a seeded choice per class; all the index holds
when K is not given) train every member further through :func:`generator.ml.train.fit`, the one
training loop, from the model's weights, with the model's recipe (window, transform, batch size,
optimiser, class weights, ensemble) except: no sim-to-real augmentation (the records are real: they
carry what it imitates), the learning rate a tenth of the recipe's, and 32 random windows per record
and epoch (a record or two per class would otherwise give one batch per epoch).  Flags and ``--set``
override these; the options the model fixes (:data:`FINETUNE_KEEPS`) and those of a split or of grid
windows (:data:`FINETUNE_SAMPLER`: there is no validation split, every given record is drawn from) are
refused with one line.  The file records the records used (with their labels and sha256) in ``finetune``.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import torch
from torch import nn

from ...errors import ConfigError
from ...io.hashing import file_sha256
from ...realdata.index import RecordIndex
from .. import labelshift
from .adabn import _adabn_all, adabn
from .cbst import _cbst, cbst_select
from .common import (ADAPT_KEY, METHODS, SOURCE_EPOCH, TARGET_COLUMNS, UNLABELLED, AdaptConfig, Target, batch_norms,
                     derived_model_file, embedding, load_target, members, record_probabilities, relative_path,
                     seed_of, target_index, unlabelled_text, warn_retired)
from .coral import (_coral, check_source_corpus, coral_loss, partial_class_weights, recorded_corpus, source_data_paths,
                    source_windows)
from .finetune import FINETUNE_DEFAULTS, FINETUNE_KEEPS, FINETUNE_SAMPLER, choose_shots, finetune
from .guard import GUARD_AGREEMENT, GUARD_CHANGES, GUARD_CONFIDENCE, GuardResult, guard_line, judge, record_calls
from ..labelshift import bbse_priors, check_classes, em_priors, mask_probabilities, present_classes

__all__ = ["ADAPT_KEY", "FINETUNE_DEFAULTS", "FINETUNE_KEEPS", "FINETUNE_SAMPLER", "GUARD_AGREEMENT", "GUARD_CHANGES",
           "GUARD_CONFIDENCE", "METHODS", "SOURCE_EPOCH", "TARGET_COLUMNS", "UNLABELLED", "AdaptConfig", "GuardResult",
           "Target", "adabn", "adapt", "batch_norms", "bbse_priors", "cbst_select", "check_classes",
           "check_source_corpus", "choose_shots", "coral_loss", "derived_model_file", "em_priors", "embedding",
           "finetune", "guard_line", "judge", "load_target", "mask_probabilities", "members", "partial_class_weights",
           "present_classes", "record_probabilities", "relative_path", "seed_of", "source_confusion",
           "source_data_paths", "source_windows", "target_index", "unlabelled_text", "warn_retired",
           "window_probabilities"]


def adapt(model_path: str | Path, target_idx: RecordIndex, config: AdaptConfig, out: str | Path | None = None,
          data: Sequence[str | Path] | None = None, log: Callable[[str], None] = print,
          loaded: tuple | None = None, say: Callable[[str], None] | None = None, verify: bool = True,
          allow_incomplete: bool = False) -> dict[str, Any]:
    """Adapt the model file ``model_path`` to the records of ``target_idx`` (see :func:`target_index`) by
    ``config.method``; write the adapted model file to ``out`` (None: do not) and return its dict.
    ``say``: where the guard's one line goes (default ``log``).  A source corpus (``coral``, ``bbse``) is opened
    as one verified snapshot (``verify``: each shard's sha256 against its manifest; an unfinished sweep's corpus
    refused unless ``allow_incomplete``)."""
    from ..evaluate import check_model_input
    from ..modelfile import load_checkpoint

    config.check()
    ckpt, model = loaded or load_checkpoint(model_path)
    check_model_input(ckpt, model_path)
    warn_retired(ckpt, model_path)
    classes = list(ckpt["classes"])
    given = check_classes(config.classes, classes)
    if any(r.label != UNLABELLED for r in target_idx.rows):  # the rows must come from target_index
        raise ValueError("adapt takes the rows of target_index (labels removed)")
    corpus = source_identity = None
    if config.method == "coral" or config.prior == "bbse":
        from ..train import Corpus

        corpus = Corpus(source_data_paths(ckpt, data, model_path), verify=verify, allow_incomplete=allow_incomplete)
        source_identity = corpus.identity()
        if not data:  # the model file's own corpus, found by its recorded path: it must be the corpus it recorded
            recorded = {str(p): (want, where) for p, want, where in recorded_corpus(ckpt, model_path)}
            for entry in source_identity:
                want, where = recorded.get(entry.get("path"), (None, ""))
                got = entry.get("manifest_sha256")
                if want and got != want:
                    raise ConfigError(f"{entry['path']}: its manifest sha256 {str(got)[:12]} is not the "
                                      f"{want[:12]} the model file {model_path} was trained on (another corpus at "
                                      f"that path, read from {where}): give --data DIR")
        check_source_corpus(ckpt, corpus)
    target = load_target(target_idx, ckpt)
    log(f"adapting {len(members(model))} model(s) by {config.method} to {target.n_records} records "
        f"({len(target.x)} windows)")
    source_state = copy.deepcopy(model.state_dict())
    with torch.random.fork_rng(devices=[]):
        source_prob = window_probabilities(model, target.x)
        confusion = source_confusion(model, ckpt, corpus, config.seed) if config.prior == "bbse" else None
        shift = labelshift.estimate(source_prob, target.record, classes, config.prior, given, confusion)
        keep = labelshift.keep_mask(shift, classes)
        _adabn_all(model, target)
        if config.method == "cbst":
            history = _cbst(model, target, config, classes, log, keep)
        elif config.method == "coral":
            history = _coral(model, target, config, ckpt, corpus, classes, log, keep)
        else:
            history = []
    model.eval()
    verdict = None
    if config.guard:
        adapted_prob = window_probabilities(model, target.x)
        verdict = judge(labelshift.mask_probabilities(source_prob, keep),
                        labelshift.mask_probabilities(adapted_prob, keep), target.record,
                        config.guard_confidence, config.guard_agreement, config.guard_changes)
        if not verdict.keep_adapted:
            model.load_state_dict(source_state)
    drop_changes = None
    if keep is not None:
        calls = record_calls(source_prob, target.record, target.n_records)
        masked = record_calls(labelshift.mask_probabilities(source_prob, keep), target.record, target.n_records)
        drop_changes = (int((calls != masked).sum()), target.n_records)
    (say or log)(guard_line(config.method, shift, verdict, classes, drop_changes))
    entry = {"method": config.method, "citation": METHODS[config.method], "seed": config.seed,
             "options": dataclasses.asdict(config),
             "from": {"model_sha256": file_sha256(model_path), "config_sha256": ckpt.get("config_sha256")},
             "records": target.records, "source_data": source_identity, "history": history,
             "decision": shift, "guard": None if verdict is None else verdict.as_dict()}
    return derived_model_file(ckpt, model, "adaptations", entry,
                              {"from": entry["from"], "method": entry["method"], "options": entry["options"],
                               "records": entry["records"], "source_data": source_identity}, out)


@torch.no_grad()
def window_probabilities(model: nn.Module, x: np.ndarray, chunk: int = 1024) -> np.ndarray:
    """The model's class probabilities of every window [N, K] (float64)."""
    model.eval()
    return np.concatenate([torch.softmax(model(torch.as_tensor(x[i:i + chunk])), 1).double().numpy()
                           for i in range(0, len(x), chunk)]) if len(x) else np.zeros((0, 0))


@torch.no_grad()
def source_confusion(model: nn.Module, ckpt: Mapping[str, Any], corpus, seed: int) -> np.ndarray:
    """BBSE's joint confusion ``C[predicted, true]`` of the (unadapted) model on one epoch of labelled source
    windows drawn by the model's recipe (an epoch key apart from coral's)."""
    xs, ys = source_windows(ckpt, corpus, seed, SOURCE_EPOCH - 1)
    pred = window_probabilities(model, xs).argmax(1)
    k = len(ckpt["classes"])
    c = np.zeros((k, k))
    np.add.at(c, (pred, ys.astype(np.int64)), 1)
    return c
