"""Scoring a predictor on truncated runs: the oracle scores 1, a constant scores what the baselines say."""

from __future__ import annotations

import numpy as np
import pytest

from generator.errors import ConfigError
from generator.life import baselines, evaluate
from generator.life.runs import Run


def _runs():
    rng = np.random.default_rng(0)
    out = []
    for name, n in (("a", 50), ("b", 80), ("c", 120)):
        growth = 1 + np.linspace(0, 1, n) ** 4
        acc = (rng.standard_normal((n, 2, 64)) * growth[:, None, None]).astype(np.float32)
        out.append(Run(name, np.arange(n) * 10.0, acc, 25600.0, ("horizontal", "vertical")))
    return out


def test_oracle_and_constant():
    runs = _runs()
    runs_by_id = {r.run_id: r for r in runs}
    oracle = evaluate.evaluate(runs, lambda r: (runs_by_id[r.run_id].life_s - r.t_s))
    assert oracle["phm2012_score"] == pytest.approx(1.0) and oracle["mape"] == pytest.approx(0.0)
    assert oracle["alpha_lambda_accuracy"] == 1.0
    assert len(oracle["runs"]) == 3 * len(baselines.CUT_FRACTIONS)
    const = evaluate.evaluate(runs, lambda r: np.full(r.n_snapshots, 400.0))
    assert const["phm2012_score"] == pytest.approx(baselines.score_cuts(baselines.all_cuts(runs), [400.0] * 27))
    # a constant 400 s is inside the 20 % cone of the true RUL only where 333 <= RUL <= 500
    assert 0 < const["alpha_lambda_accuracy"] < 1
    assert 0 <= const["hi_monotonicity"] <= 1


def test_truth_file(tmp_path):
    runs = _runs()
    f = tmp_path / "truth.csv"
    f.write_text("run,actual_rul_s\na,100\nb,200\nc,50\n")
    truth = evaluate.read_truth(f)
    assert truth == {"a": 100.0, "b": 200.0, "c": 50.0}
    # predicting exactly the truth at the last snapshot, and truth + elapsed before it
    res = evaluate.evaluate(runs, lambda r: truth[r.run_id] + r.t_s[-1] - r.t_s, truth=truth)
    assert res["phm2012_score"] == pytest.approx(1.0) and res["alpha_lambda_accuracy"] == 1.0
    late = evaluate.evaluate(runs, lambda r: np.full(r.n_snapshots, truth[r.run_id] * 1.05), truth=truth)
    assert late["phm2012_score"] == pytest.approx(0.5)


def test_refusals(tmp_path):
    runs = _runs()
    bad = tmp_path / "bad.csv"
    bad.write_text("name,rul\na,1\n")
    with pytest.raises(ConfigError, match="column 'name' is not one of run, actual_rul_s"):
        evaluate.read_truth(bad)
    bad.write_text("run,actual_rul_s\na,x\n")
    with pytest.raises(ConfigError, match="line 2: actual_rul_s 'x' is not a number"):
        evaluate.read_truth(bad)
    bad.write_text("run,actual_rul_s\na,1\na,2\n")
    with pytest.raises(ConfigError, match="line 3: run a listed twice"):
        evaluate.read_truth(bad)
    with pytest.raises(ConfigError, match="truth file has no actual_rul_s for run b"):
        evaluate.evaluate(runs, lambda r: np.ones(r.n_snapshots), truth={"a": 1.0})
    with pytest.raises(ConfigError, match="one finite RUL per snapshot"):
        evaluate.evaluate(runs, lambda r: np.ones(3))
