"""The unsupervised guard: keep the source model when the adapted one looks worse on the target, without labels.

Criterion, two checks, both after the label-shift mask (:mod:`generator.ml.labelshift`):

* **confident agreement**: the share of the target windows the source model calls with a probability of
  at least ``confidence`` on which the adapted model makes the same call must be at least ``agreement``
  (when the source model is confident on no window there is nothing to check against: it fails);
* **record calls unchanged**: the adapted model may change at most ``changes`` (default
  :data:`GUARD_CHANGES`, none) of the record calls (argmax of the record's mean window probability).

The adapted model is kept when both hold; otherwise the source model's weights are written.

Why this one: the harm adaptation does on a shifted target is pseudo-labelling that overrides what the
source model got right, and the windows a well-trained source model calls confidently are mostly right
(on the synthetic validation split and, with the label-shift mask, on real records): an adaptation that
flips many of them is moving the model away from its evidence.  Criteria that score the adapted model
alone (mean entropy, information maximisation as in SHOT, Liang et al. ICML 2020) reward self-training
whatever it converged to: a model that calls every record ``normal`` with certainty has the lowest
entropy.  Reverse validation (Zhong et al., ECML 2010) needs the source data and a second training.  The
agreement check needs neither; what it cannot see is an adaptation that is wrong only where the source
model was unsure.  The second check covers those: a record call the adaptation changes is a claim that
the source model was wrong about that record, which no label-free statistic here can confirm, so the
adapted model may move window probabilities (what adaptation gains on window macro) but not what a
record is called.  Of the candidates tried on the 1797 rpm CWRU targets (agreement alone; no change of
the records all ensemble members call alike; no change of any record call; no rise in the members'
disagreement) it is the strictest of those that lose no mean gain there (docs/predictions.md, rule 6).

The line it prints (:func:`guard_line`) gives the estimated priors, the dropped classes, the agreement,
the record calls the adaptation changed and what was kept.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

GUARD_CONFIDENCE = 0.8
"""Source-model window probability from which a call counts as confident."""
GUARD_AGREEMENT = 0.95
"""Share of the confident source calls the adapted model must keep."""
GUARD_CHANGES = 0
"""Record calls the adapted model may change."""


@dataclass(frozen=True)
class GuardResult:
    agreement: float | None  # share of confident source windows with the same adapted call (None: none confident)
    confident_windows: int
    windows: int
    changed_records: int
    records: int
    keep_adapted: bool
    max_changes: int | None = GUARD_CHANGES  # None: any number

    def as_dict(self) -> dict:
        return {"criterion": "confident agreement", "agreement": self.agreement,
                "confident_windows": self.confident_windows, "windows": self.windows,
                "changed_records": self.changed_records, "records": self.records,
                "max_changed_records": self.max_changes, "kept": "adapted" if self.keep_adapted else "source"}


def record_calls(prob: np.ndarray, record: np.ndarray, n_records: int) -> np.ndarray:
    """Each record's call: argmax of its mean window probability."""
    out = np.zeros((n_records, prob.shape[1]))
    np.add.at(out, record, prob)
    return out.argmax(1)


def judge(source_prob: np.ndarray, adapted_prob: np.ndarray, record: np.ndarray,
          confidence: float = GUARD_CONFIDENCE, agreement: float = GUARD_AGREEMENT,
          changes: int | None = GUARD_CHANGES) -> GuardResult:
    """The guard's verdict from the source and adapted window probabilities [N, K] (masked) on the target;
    ``changes``: the most record calls the adapted model may change (None: any number)."""
    source_prob, adapted_prob = np.asarray(source_prob), np.asarray(adapted_prob)
    n_records = int(record.max()) + 1 if len(record) else 0
    conf = source_prob.max(1) >= confidence
    same = source_prob.argmax(1) == adapted_prob.argmax(1)
    share = float(same[conf].mean()) if conf.any() else None
    changed = int((record_calls(source_prob, record, n_records) != record_calls(adapted_prob, record, n_records)).sum())
    keep = share is not None and share >= agreement and (changes is None or changed <= changes)
    return GuardResult(share, int(conf.sum()), len(conf), changed, n_records, keep, changes)


def guard_line(method: str, shift: dict, result: GuardResult | None, classes: Sequence[str],
               drop_changes: tuple[int, int] | None = None) -> str:
    """One line: what was estimated and what was decided.  ``drop_changes``: (records whose call by the
    source model the dropped classes' mask changes, records): the mask stays in the model file whichever
    weights the guard keeps, so the line says what it does on its own."""
    prior = ", ".join(f"{c} {shift['prior'][c]:.2f}" for c in classes)
    how = "--classes" if shift.get("given") else shift["estimator"]
    dropped = ", ".join(shift["dropped"]) or "none"
    head = f"guard: class shares ({how}) {prior}; dropped: {dropped}"
    if shift["dropped"] and drop_changes is not None:
        head += (f" (masked out of every call: that alone changes {drop_changes[0]} of {drop_changes[1]} of the "
                 "source model's record calls; --classes overrides)")
    if result is None:
        return f"{head}; no guard (--no-guard): kept the {method} model"
    if result.agreement is None:
        check = (f"the source model is confident (>= {GUARD_CONFIDENCE:g}) on no window, nothing to check "
                 "the adaptation against")
    else:
        check = (f"the {method} model keeps {100 * result.agreement:.0f}% of the source model's "
                 f"{result.confident_windows} confident calls")
    kept = f"kept the {method} model" if result.keep_adapted else (
        "kept the source model's weights" + (f", {dropped} masked out" if shift["dropped"] else ""))
    limit = "" if result.max_changes is None else f" (at most {result.max_changes})"
    return f"{head}; {check}, changes {result.changed_records} of {result.records} record calls{limit}: {kept}"
