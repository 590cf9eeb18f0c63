"""Record confidence signals, record-probability rules and the fitted calibration maps of
generator.ml.calibration, on constructed inputs whose answers are worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from generator.errors import ConfigError
from generator.ml import calibration as cal
from generator.ml.evaluate import metrics, rank_records

CLASSES = ("normal", "outer_race", "inner_race", "ball")


def test_votes_and_window_agreement_count_windows_calling_alike():
    prob = np.array([[0.9, 0.1], [0.8, 0.2], [0.6, 0.4], [0.3, 0.7], [0.2, 0.8]])
    ids, votes = cal.record_votes(prob, np.array([4, 4, 4, 4, 9]))
    assert ids.tolist() == [4, 9] and votes.tolist() == [[3, 1], [0, 1]]
    # record 4: 3 of its 4 windows call class 0: pairs alike 3*2 of 4*3; one window: 1
    np.testing.assert_allclose(cal.window_agreement(votes), [0.5, 1.0])
    np.testing.assert_allclose(cal.window_agreement(np.array([[2, 2, 0, 0]])), [4 / 12])


def test_margin_is_the_call_over_the_strongest_other_class():
    p = np.array([[0.5, 0.3, 0.2], [0.5, 0.3, 0.2]])
    np.testing.assert_allclose(cal.call_margin(p, np.array([0, 1])), [0.2, -0.2])  # a vote need not be the argmax


def test_confidence_signals_on_a_record_of_known_votes():
    mean = np.array([[0.25, 0.25, 0.25, 0.25], [0.7, 0.1, 0.1, 0.1]])
    votes = np.array([[1, 1, 1, 1], [3, 1, 0, 0]])
    s = cal.confidence_signals(mean, votes, np.array([0, 0]))
    assert set(s) == set(cal.CONFIDENCES) - set(cal.LINE_CONFIDENCES)
    np.testing.assert_allclose(s["entropy"], [0.0, cal.record_confidence(mean[1:])[0]], atol=1e-12)
    np.testing.assert_allclose(s["vote-share"], [0.25, 0.75])
    np.testing.assert_allclose(s["margin"], [0.5, 0.8])  # (1 + 0) / 2, (1 + 0.6) / 2
    np.testing.assert_allclose(s["window-agreement"], [0.0, 0.5])
    np.testing.assert_allclose(s["mean-probability"], [0.25, 0.7])
    lined = cal.confidence_signals(mean, votes, np.array([0, 0]), evidence=np.array([np.log(2), 0.0]),
                                   visible=np.array([True, False]))
    np.testing.assert_allclose(lined["line-first"], [0.5, s["entropy"][1] / 2])  # visible ones rank first
    np.testing.assert_allclose(lined["line-prominence"], [2 / 3, 0.5])  # h / (h + threshold), h = 2 threshold


def test_line_evidence_reads_the_called_class_line_or_the_absence_of_every_line():
    snr = [{"outer_race": 1.0, "inner_race": 8.0, "ball": 2.0}, {"outer_race": 2.0, "inner_race": 1.0, "ball": 1.5},
           {"outer_race": 16.0, "inner_race": 1.0, "ball": 1.0}]
    z = cal.line_evidence(["inner_race", "normal", "normal"], snr, threshold=4.0)
    np.testing.assert_allclose(z, [np.log(2), np.log(2), np.log(0.25)])


def test_members_agreement_and_mutual_information():
    np.testing.assert_allclose(cal.member_agreement(np.array([[0, 1], [0, 0], [1, 1]]), np.array([0, 1])),
                               [2 / 3, 2 / 3])
    same = np.array([[[0.7, 0.3], [0.4, 0.6]]] * 3)  # three identical members: no disagreement
    ids, mi = cal.mutual_information(same, np.array([0, 0]))
    assert ids.tolist() == [0] and mi[0] == pytest.approx(0.0, abs=1e-12)
    split = np.array([[[1.0, 0.0]], [[0.0, 1.0]]])  # two sure members, opposite: H(mean) = ln 2, mean H = 0
    assert cal.mutual_information(split, np.array([5]))[1][0] == pytest.approx(np.log(2))


def test_record_product_is_the_tempered_geometric_mean():
    prob = np.array([[0.8, 0.2], [0.5, 0.5], [0.6, 0.4]])
    rec = np.array([1, 1, 2])
    ids, p = cal.record_product(prob, rec)
    # record 1: sqrt(0.4) : sqrt(0.1) = 2 : 1
    np.testing.assert_allclose(p, [[2 / 3, 1 / 3], [0.6, 0.4]])
    np.testing.assert_allclose(cal.record_product(prob, rec, 0.5)[1][0], [0.8, 0.2])  # 0.4 : 0.1
    masked = np.array([[0.5, 0.5, 0.0], [0.2, 0.8, 0.0]])
    np.testing.assert_allclose(cal.record_product(masked, np.array([0, 0]))[1][0], [1 / 3, 2 / 3, 0.0])  # masked
    hard = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])  # a zero in some windows: near zero, not impossible
    np.testing.assert_allclose(cal.record_product(hard, np.array([0, 0, 0]))[1][0], [1.0, 0.0], atol=1e-12)
    _, v = cal.record_vote_share(prob, rec)
    np.testing.assert_allclose(v, [[0.75, 0.25], [2 / 3, 1 / 3]])  # votes (2, 0) and (1, 0), one added to each
    for rule in cal.RECORD_PROBABILITIES:
        np.testing.assert_allclose(cal.record_probability_rule(prob, rec, rule)[1].sum(1), 1.0)
    np.testing.assert_allclose(cal.record_probability_rule(prob, rec, "mean")[1][0], [0.65, 0.35])
    with pytest.raises(ValueError, match="record probability 'median'"):
        cal.record_probability_rule(prob, rec, "median")


def test_platt_beta_and_the_scores():
    p = np.array([0.75, 0.5, 0.2])
    np.testing.assert_allclose(cal.platt(p, 0.0, 1.0), p)
    np.testing.assert_allclose(cal.platt([0.75], 0.0, 2.0), [0.9])  # odds 3 -> 9
    np.testing.assert_allclose(cal.beta_map(p, 1.0, 1.0, 0.0), p)
    assert cal.log_loss([0.9, 0.2], [True, False]) == pytest.approx(-(np.log(0.9) + np.log(0.8)) / 2)
    assert cal.brier([0.9, 0.2], [True, False]) == pytest.approx((0.01 + 0.04) / 2)


def test_fitted_maps_recover_the_frequencies_of_constructed_records():
    # 20 records at probability 0.75, 18 of them right: the maximum-likelihood scale maps 0.75 to 0.9 (b = 2)
    p = np.full(20, 0.75)
    ok = np.arange(20) < 18
    b = cal.fit_log_loss(lambda th: cal.platt(p, 0.0, th[0]), ("bounded", 0.01, 20.0), ok)
    assert b[0] == pytest.approx(np.log(9) / np.log(3), abs=1e-4)
    # two groups, 0.6 right 3 of 4 and 0.9 right 9 of 10: a + b logit p meets both frequencies exactly
    p2 = np.r_[np.full(4, 0.6), np.full(10, 0.9)]
    ok2 = np.r_[np.arange(4) < 3, np.arange(10) < 9]
    a, b = cal.fit_log_loss(lambda th: cal.platt(p2, th[0], th[1]), (0.0, 1.0), ok2)
    np.testing.assert_allclose(cal.platt([0.6, 0.9], a, b), [0.75, 0.9], atol=1e-4)


def test_metrics_rank_by_the_chosen_signal_and_rule():
    # record 0: 3 windows all normal but unsure; record 1: 2 of 3 windows outer race, sure ones
    prob = np.array([[0.4, 0.2, 0.2, 0.2]] * 3 + [[0.0, 1.0, 0.0, 0.0]] * 2 + [[0.0, 0.0, 1.0, 0.0]])
    y = np.array([0, 0, 0, 1, 1, 1])
    rec = np.array([0, 0, 0, 1, 1, 1])
    by_share = metrics(y, prob, rec, CLASSES, confidence="vote-share")
    assert [r["confidence"] for r in by_share["per_record"]] == pytest.approx([1.0, 2 / 3])
    assert by_share["risk_coverage"]["confidence"] == "vote-share"
    assert by_share["risk_coverage"]["curve"][0]["accuracy"] == 1.0
    by_entropy = metrics(y, prob, rec, CLASSES)
    assert by_entropy["risk_coverage"]["confidence"] == cal.DEFAULT_CONFIDENCE
    ent = [r["signals"]["entropy"] for r in by_entropy["per_record"]]
    assert ent[1] > ent[0] and [r["confidence"] for r in by_entropy["per_record"]] == ent
    product = metrics(y, prob, rec, CLASSES, record_probability="product")
    assert product["calibration"]["record_probability"] == "product"
    # record 1: outer race a zero in one window of three, inner race in two: outer race all but certain
    assert product["per_record"][1]["probability"] == pytest.approx(1.0)
    assert product["per_record"][0]["probability"] == pytest.approx(0.4)  # three equal windows: their own 0.4
    plain = metrics(y, prob, rec, CLASSES)
    assert plain["per_record"][1]["probability"] == pytest.approx(2 / 3)
    assert plain["calibration"]["temperature"] == cal.DEFAULT_TEMPERATURE == 1.0
    rank_records(plain, "vote-share", 0.9)  # re-ranked from the signals: record 1 (2 of 3 votes) uncalled
    assert [r["called"] for r in plain["per_record"]] == [True, False]
    assert plain["risk_coverage"]["coverage"] == 0.5
    with pytest.raises(ConfigError, match="--confidence loudness: one of entropy, vote-share"):
        rank_records(plain, "loudness", None)
