"""Probabilities a user can read, how well they match accuracy, and abstention.

* **Record probability** (:func:`record_probabilities`): the record's mean over its windows of the
  model's class probabilities (``record_probability = "mean"``, the default), optionally after temperature
  scaling (Guo, Pleiss, Sun & Weinberger, "On calibration of modern neural networks", ICML 2017): each
  window's log-probabilities divided by ``T`` and renormalised.  The default ``T`` =
  :data:`DEFAULT_TEMPERATURE` = 1 (no scaling) was chosen on the 16 CWRU drive-end records at 1797 rpm among
  the mean at ``T = 1``, at ``T = 2`` (the earlier default), at a fitted ``T``, the tempered product of the
  window probabilities (:func:`record_product`), the smoothed vote share (:func:`record_vote_share`), one-,
  two- and three-parameter Platt and Beta maps (:func:`platt`, :func:`beta_map`) and maps that add the
  record's kinematic-line evidence (:func:`line_evidence`), by the leave-one-record-out log loss of the
  call's probability against its correctness (docs/predictions.md).  It is a fixed default: a user's
  records' labels are never read.  A model file may carry its own (``calibration.temperature``);
  ``faultgen evaluate --temperature`` overrides both, ``--record-probability`` picks the rule.
* **Confidence** (:func:`confidence_signals`): ``1 - H(p) / ln K`` of the record's mean probability at
  ``T = 1`` (``"entropy"``, the default), the signal that ranked the records best on the same 1797 rpm
  records (by record accuracy at 70 % coverage, then the area under the accuracy-coverage curve) among the
  majority's vote share, the margin, the windows' agreement, the mean probability of the call, the
  ensemble members' agreement and mutual information, and the kinematic-line signals (``"line-first"``,
  ``"line-prominence"``).  It orders records for abstention and the risk-coverage curve
  (``faultgen evaluate --confidence`` picks another).
* **Expected calibration error** (:func:`ece_sweep`, the one reported): ``sum_b n_b / n * |acc_b -
  conf_b|`` over bins of the probability given to the call, the bins equal-mass (sorted by probability,
  as equal in count as can be) and as many as possible while the bins' accuracies stay non-decreasing
  (the monotone sweep of Roelofs, Cain, Shlens & Mozer, "Mitigating bias in calibration error
  estimation", AISTATS 2022, the least biased of the binned estimators they measure; a few records per
  bin make the 10 equal-width bins' figure mostly sampling noise, which only adds).  Guo et al.'s 10
  equal-width bins (:func:`expected_calibration_error`) are reported beside it and are the reliability
  diagram (:func:`reliability`).
* **Risk-coverage** (:func:`risk_coverage`): selective classification (Geifman & El-Yaniv, "Selective
  classification for deep neural networks", NeurIPS 2017): records sorted by confidence, the accuracy
  of the first ``k`` against the share ``k / n`` called.

The maps fitted on labelled records (:func:`platt`, :func:`beta_map`: Platt 1999; Kull, Silva Filho &
Flach, "Beyond sigmoids", EJS 2017) are fitted by :func:`fit_log_loss` (scipy's Nelder-Mead on the mean
log loss); they are how the benchmark measures what a fitted calibration would give, not a default.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

DEFAULT_TEMPERATURE = 1.0
"""Temperature of the reported probabilities (chosen on the 1797 rpm CWRU records; see the module docstring)."""
RECORD_PROBABILITIES = ("mean", "product", "vote-share")
"""Rules for a record's probability from its windows' (:func:`record_probability_rule`)."""
DEFAULT_RECORD_PROBABILITY = "mean"
CONFIDENCES = ("entropy", "vote-share", "margin", "window-agreement", "mean-probability", "line-first",
               "line-prominence")
"""Record confidence signals :func:`confidence_signals` computes (the ``line-`` ones need the records'
kinematic lines)."""
LINE_CONFIDENCES = ("line-first", "line-prominence")
DEFAULT_CONFIDENCE = "entropy"
LINE_THRESHOLD = 4.0
"""Height over its background at which a kinematic line counts as standing (that of
:data:`generator.realdata.signatures.THRESHOLD`)."""
ECE_BINS = 10
COVERAGES = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
"""Coverages the risk-coverage table prints."""


def temper(prob: np.ndarray, temperature: float) -> np.ndarray:
    """Window probabilities [N, K] with their log divided by ``temperature``, renormalised (a zero, e.g. a
    class masked out, stays zero)."""
    prob = np.asarray(prob, dtype=np.float64)
    if temperature == 1.0:
        return prob
    pos = prob > 0
    logp = np.where(pos, np.log(np.where(pos, prob, 1.0)), -np.inf) / temperature
    logp -= logp.max(1, keepdims=True)
    q = np.where(pos, np.exp(logp), 0.0)
    return q / q.sum(1, keepdims=True)


def record_probabilities(prob: np.ndarray, records: np.ndarray, temperature: float = 1.0) -> tuple[np.ndarray,
                                                                                                   np.ndarray]:
    """(record ids in sorted order, mean tempered window probability [R, K]) of window probabilities."""
    records = np.asarray(records)
    ids, inv = np.unique(records, return_inverse=True)
    q = temper(prob, temperature)
    out = np.zeros((len(ids), q.shape[1]))
    np.add.at(out, inv, q)
    return ids, out / np.bincount(inv, minlength=len(ids))[:, None]


def record_confidence(mean_prob: np.ndarray) -> np.ndarray:
    """``1 - H(p) / ln K`` of each row of ``mean_prob`` [R, K] (1: all mass on one class, 0: uniform)."""
    p = np.clip(np.asarray(mean_prob, dtype=np.float64), 1e-300, 1.0)
    k = p.shape[1]
    h = -(p * np.log(p)).sum(1)
    return np.clip(1.0 - h / np.log(k), 0.0, 1.0) if k > 1 else np.ones(len(p))


def record_votes(prob: np.ndarray, records: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(record ids in sorted order, window votes [R, K]: how many of each record's windows have each class as
    their most probable) of window probabilities."""
    prob = np.asarray(prob)
    ids, inv = np.unique(np.asarray(records), return_inverse=True)
    votes = np.zeros((len(ids), prob.shape[1]), dtype=np.int64)
    np.add.at(votes, (inv, prob.argmax(1)), 1)
    return ids, votes


def record_product(prob: np.ndarray, records: np.ndarray, temperature: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(record ids, tempered product of the window probabilities [R, K]): ``exp(mean_w log p_w / T)``
    renormalised, the normalised geometric mean at ``T = 1`` (the windows as independent evidence, each
    counting ``1 / (n T)``, so a record's number of windows does not set its sharpness).  A class zero in
    every window of a record (masked out) gets zero; a zero in some windows counts as 1e-300."""
    prob = np.asarray(prob, dtype=np.float64)
    ids, inv = np.unique(np.asarray(records), return_inverse=True)
    logp = np.log(np.clip(prob, 1e-300, 1.0))
    s = np.zeros((len(ids), prob.shape[1]))
    np.add.at(s, inv, logp)
    s /= np.bincount(inv, minlength=len(ids))[:, None] * float(temperature)
    zero = np.ones(s.shape, dtype=bool)
    np.logical_and.at(zero, inv, prob <= 0)
    s = np.where(zero, -np.inf, s)
    s -= s.max(1, keepdims=True)
    q = np.exp(s)
    return ids, q / q.sum(1, keepdims=True)


def record_vote_share(prob: np.ndarray, records: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(record ids, the windows' vote shares with one vote added to every class (Laplace), ``(v_k + 1) /
    (n + K)`` [R, K])."""
    ids, votes = record_votes(prob, records)
    return ids, (votes + 1.0) / (votes.sum(1, keepdims=True) + votes.shape[1])


def record_probability_rule(prob: np.ndarray, records: np.ndarray, rule: str = DEFAULT_RECORD_PROBABILITY,
                            temperature: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(record ids, record probabilities [R, K]) by ``rule`` (:data:`RECORD_PROBABILITIES`): ``mean`` of the
    tempered window probabilities, tempered ``product``, or Laplace-smoothed ``vote-share`` (no
    temperature)."""
    if rule == "mean":
        return record_probabilities(prob, records, temperature)
    if rule == "product":
        return record_product(prob, records, temperature)
    if rule == "vote-share":
        return record_vote_share(prob, records)
    raise ValueError(f"record probability {rule!r}: one of {', '.join(RECORD_PROBABILITIES)}")


def call_margin(mean_prob: np.ndarray, call: np.ndarray) -> np.ndarray:
    """Probability of the call minus the largest other class's, per row of ``mean_prob`` [R, K] (in [-1, 1];
    negative where the call, a majority vote, is not the most probable class)."""
    p = np.asarray(mean_prob, dtype=np.float64)
    call = np.asarray(call, dtype=np.int64)
    rows = np.arange(len(p))
    other = p.copy()
    other[rows, call] = -np.inf
    return p[rows, call] - other.max(1) if p.shape[1] > 1 else np.ones(len(p))


def window_agreement(votes: np.ndarray) -> np.ndarray:
    """Share of a record's pairs of windows that call the same class, ``sum_k v_k (v_k - 1) / (n (n - 1))``
    from its votes [R, K] (1 for a record of one window)."""
    v = np.asarray(votes, dtype=np.float64)
    n = v.sum(1)
    return np.where(n > 1, (v * (v - 1)).sum(1) / np.maximum(n * (n - 1), 1), 1.0)


def member_agreement(member_calls: np.ndarray, call: np.ndarray) -> np.ndarray:
    """Share of an ensemble's members [M, R] whose record call is the ensemble's ``call`` [R]."""
    return (np.asarray(member_calls) == np.asarray(call)[None]).mean(0)


def _entropy(p: np.ndarray) -> np.ndarray:
    p = np.clip(np.asarray(p, dtype=np.float64), 1e-300, 1.0)
    return -(p * np.log(p)).sum(-1)


def mutual_information(member_prob: np.ndarray, records: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(record ids, the record's mean over windows of the members' mutual information ``H(mean_m p_m) -
    mean_m H(p_m)`` (nats; the ensemble's disagreement, 0 when every member gives the same probabilities))
    of members' window probabilities [M, N, K]."""
    member_prob = np.asarray(member_prob, dtype=np.float64)
    ids, inv = np.unique(np.asarray(records), return_inverse=True)
    mi = _entropy(member_prob.mean(0)) - _entropy(member_prob).mean(0)
    return ids, np.bincount(inv, weights=mi, minlength=len(ids)) / np.bincount(inv, minlength=len(ids))


def line_evidence(call: Sequence[str], line_snr: Sequence[Mapping[str, float]],
                  threshold: float = LINE_THRESHOLD) -> np.ndarray:
    """How far each call's kinematic evidence stands, ``z`` (nats): for a fault call, ``ln(h_call /
    threshold)`` with ``h_call`` the height of the called class's envelope-spectrum line over its background
    (positive: the line stands); for a ``normal`` call, ``ln(threshold / max_c h_c)`` (positive: no line
    stands).  ``line_snr``: each record's heights by class (``faultgen evaluate --signatures``' ``line_snr``;
    ``normal`` has no line)."""
    out = []
    for c, snr in zip(call, line_snr):
        heights = {k: float(v) for k, v in snr.items() if k != "normal"}
        if c == "normal":
            out.append(np.log(threshold / max(max(heights.values()), 1e-12)))
        else:
            out.append(np.log(max(heights[c], 1e-12) / threshold))
    return np.array(out, dtype=np.float64)


def confidence_signals(mean_prob: np.ndarray, votes: np.ndarray, call: np.ndarray,
                       evidence: np.ndarray | None = None, visible: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Every record confidence of :data:`CONFIDENCES` in [0, 1] (higher: surer), from the record's mean
    probability at ``T = 1`` [R, K], its window votes [R, K] and its call [R]; the ``line-`` ones only with
    ``evidence`` (:func:`line_evidence`) and ``visible`` (the record's signature is its call):

    * ``entropy``: ``1 - H(p) / ln K``;
    * ``vote-share``: the share of windows voting for the call;
    * ``margin``: :func:`call_margin` mapped to [0, 1] as ``(1 + m) / 2``;
    * ``window-agreement``: :func:`window_agreement`;
    * ``mean-probability``: the mean probability of the call;
    * ``line-first``: ``(visible + entropy) / 2``: calls whose line is visible first, each group by entropy;
    * ``line-prominence``: ``sigmoid(z)`` (``h / (h + threshold)`` for a fault call)."""
    p = np.asarray(mean_prob, dtype=np.float64)
    call = np.asarray(call, dtype=np.int64)
    v = np.asarray(votes, dtype=np.float64)
    ent = record_confidence(p)
    out = {"entropy": ent,
           "vote-share": v[np.arange(len(v)), call] / np.maximum(v.sum(1), 1),
           "margin": (1.0 + call_margin(p, call)) / 2.0,
           "window-agreement": window_agreement(v),
           "mean-probability": p[np.arange(len(p)), call]}
    if evidence is not None and visible is not None:
        out.update(line_confidences(ent, visible, evidence))
    return out


def line_confidences(entropy: np.ndarray, visible: np.ndarray, evidence: np.ndarray) -> dict[str, np.ndarray]:
    """The ``line-first`` and ``line-prominence`` signals of :func:`confidence_signals` from the records'
    ``entropy`` signal, whether the call's line is ``visible`` and its :func:`line_evidence`."""
    return {"line-first": (np.asarray(visible, dtype=np.float64) + np.asarray(entropy, dtype=np.float64)) / 2.0,
            "line-prominence": 1.0 / (1.0 + np.exp(-np.asarray(evidence, dtype=np.float64)))}


def platt(p: np.ndarray, a: float, b: float) -> np.ndarray:
    """``sigmoid(a + b logit p)`` (Platt 1999 on the logit of a probability; ``a = 0``: one-parameter scaling)."""
    p = np.clip(np.asarray(p, dtype=np.float64), 1e-12, 1 - 1e-12)
    return 1.0 / (1.0 + np.exp(-(a + b * (np.log(p) - np.log1p(-p)))))


def beta_map(p: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    """Beta calibration (Kull, Silva Filho & Flach 2017): ``sigmoid(a ln p - b ln(1 - p) + c)``."""
    p = np.clip(np.asarray(p, dtype=np.float64), 1e-12, 1 - 1e-12)
    return 1.0 / (1.0 + np.exp(-(a * np.log(p) - b * np.log1p(-p) + c)))


def log_loss(p: Sequence[float], correct: Sequence[bool], eps: float = 1e-6) -> float:
    """Mean binary log loss of the probabilities ``p`` of calls against their correctness."""
    p = np.clip(np.asarray(p, dtype=np.float64), eps, 1 - eps)
    ok = np.asarray(correct, dtype=bool)
    return float(-np.mean(np.where(ok, np.log(p), np.log1p(-p))))


def brier(p: Sequence[float], correct: Sequence[bool]) -> float:
    """Mean squared gap between the probabilities of calls and their correctness (0 or 1)."""
    return float(np.mean((np.asarray(p, dtype=np.float64) - np.asarray(correct, dtype=np.float64)) ** 2))


def fit_log_loss(predict, x0: Sequence[float], correct: Sequence[bool]) -> np.ndarray:
    """The parameters ``x`` (from ``x0``) that minimise :func:`log_loss` of ``predict(x)`` against ``correct``
    (scipy's Nelder-Mead; one parameter: a bounded scalar search over ``x0``'s ``(lo, hi)`` when ``x0`` is a
    pair given as ``("bounded", lo, hi)``)."""
    from scipy.optimize import minimize, minimize_scalar

    ok = np.asarray(correct, dtype=bool)
    if len(x0) == 3 and x0[0] == "bounded":
        r = minimize_scalar(lambda u: log_loss(predict(np.array([u])), ok), bounds=(x0[1], x0[2]),
                            method="bounded", options={"xatol": 1e-6})
        return np.array([r.x])
    r = minimize(lambda u: log_loss(predict(u), ok), np.asarray(x0, dtype=np.float64), method="Nelder-Mead",
                 options={"xatol": 1e-6, "fatol": 1e-10, "maxiter": 4000})
    return r.x


def reliability(confidence: Sequence[float], correct: Sequence[bool], bins: int = ECE_BINS) -> list[dict]:
    """Equal-width bins of ``confidence`` in [0, 1]: ``{lo, hi, n, confidence, accuracy}`` (None where empty)."""
    c = np.asarray(confidence, dtype=np.float64)
    ok = np.asarray(correct, dtype=bool)
    b = np.minimum((c * bins).astype(np.int64), bins - 1)
    out = []
    for i in range(bins):
        m = b == i
        out.append({"lo": i / bins, "hi": (i + 1) / bins, "n": int(m.sum()),
                    "confidence": float(c[m].mean()) if m.any() else None,
                    "accuracy": float(ok[m].mean()) if m.any() else None})
    return out


def expected_calibration_error(confidence: Sequence[float], correct: Sequence[bool], bins: int = ECE_BINS) -> float | None:
    """Guo et al.'s ECE (None without any item)."""
    n = len(confidence)
    if not n:
        return None
    return float(sum(r["n"] / n * abs(r["accuracy"] - r["confidence"]) for r in reliability(confidence, correct, bins)
                     if r["n"]))


def equal_mass_bins(confidence: Sequence[float], correct: Sequence[bool], bins: int) -> list[dict]:
    """``bins`` bins of the items sorted by ``confidence`` (stable), counts as equal as can be (the first
    ones one larger, as numpy's ``array_split``): ``{n, confidence, accuracy}`` per bin, in increasing
    confidence."""
    n, conf, acc = _equal_mass(*_cumulative(confidence, correct), bins)
    return [{"n": int(a), "confidence": float(b), "accuracy": float(c)} for a, b, c in zip(n, conf, acc)]


def _cumulative(confidence, correct) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative sums (with a leading 0) of the confidences and the correct flags, sorted by confidence."""
    c = np.asarray(confidence, dtype=np.float64)
    order = np.argsort(c, kind="stable")
    ok = np.asarray(correct, dtype=np.float64)[order]
    return np.concatenate([[0.0], np.cumsum(c[order])]), np.concatenate([[0.0], np.cumsum(ok)])


def _equal_mass(cc: np.ndarray, cok: np.ndarray, bins: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(count, mean confidence, accuracy) of ``bins`` equal-mass bins from :func:`_cumulative`'s sums."""
    total = len(cc) - 1
    bins = max(1, min(bins, total))
    q, r = divmod(total, bins)
    i = np.arange(bins + 1)
    edges = i * q + np.minimum(i, r)
    n = np.diff(edges)
    return n, np.diff(cc[edges]) / n, np.diff(cok[edges]) / n


def ece_sweep(confidence: Sequence[float], correct: Sequence[bool]) -> tuple[float | None, int]:
    """(ECE, number of bins) by the equal-mass monotone sweep (Roelofs et al. 2022): the largest ``b`` such
    that every ``b' <= b`` equal-mass bins have non-decreasing accuracies (``b = 1`` always qualifies).
    (None, 0) without any item."""
    total = len(confidence)
    if not total:
        return None, 0
    cc, cok = _cumulative(confidence, correct)
    best = _equal_mass(cc, cok, 1)
    if cok[-1] in (0, total):  # every item right (or every one wrong): any binning is monotone
        best = _equal_mass(cc, cok, total)
    else:
        for b in range(2, total + 1):
            cur = _equal_mass(cc, cok, b)
            if np.any(np.diff(cur[2]) < -1e-12):
                break
            best = cur
    n, conf, acc = best
    return float(np.sum(n * np.abs(acc - conf)) / total), len(n)


def risk_coverage(confidence: Sequence[float], correct: Sequence[bool]) -> list[dict]:
    """``{coverage, accuracy, threshold}`` for k = 1..n records called in order of decreasing confidence (ties
    in the given order)."""
    c = np.asarray(confidence, dtype=np.float64)
    ok = np.asarray(correct, dtype=bool)
    order = np.argsort(-c, kind="stable")
    acc = np.cumsum(ok[order]) / np.arange(1, len(c) + 1)
    return [{"coverage": (k + 1) / len(c), "accuracy": float(acc[k]), "threshold": float(c[order[k]])}
            for k in range(len(c))]


def accuracy_at_coverage(curve: Sequence[dict], coverage: float) -> float | None:
    """Accuracy of the fewest most-confident records that make at least ``coverage`` of them."""
    for point in curve:
        if point["coverage"] >= coverage - 1e-12:
            return point["accuracy"]
    return None


def area_under_curve(curve: Sequence[dict]) -> float | None:
    """Mean accuracy over the coverages 1/n..1 (the area under the accuracy-coverage curve)."""
    return float(np.mean([p["accuracy"] for p in curve])) if curve else None
