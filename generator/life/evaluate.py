"""Scoring a RUL predictor on run-to-failure data, as the PHM 2012 challenge scored its test runs.

A predictor is a function ``predict(run) -> predicted RUL (s) at every snapshot of run``, where the value
at snapshot k may use snapshots 0..k only (the evaluation cannot check this; a predictor that looks
ahead scores what it cannot know).

* Complete runs (no truth file): each run is cut at ``CUT_FRACTIONS`` of its life (the protocol of
  :mod:`generator.life.baselines`); the estimate at a cut is the last value of ``predict`` on the run up
  to the cut.
* Runs already cut (a truth file with columns ``run,actual_rul_s``): the estimate is the last value of
  ``predict`` on the whole run, scored against the file's RUL; the true RUL at an earlier snapshot is
  that RUL plus the time from the snapshot to the run's last one.

Reported (:func:`evaluate`): the PHM 2012 score (each cut's percent error and accuracy A_i, their mean)
and MAPE over all estimates; the alpha-lambda accuracy (Saxena et al. 2010) of each run's per-snapshot
predictions (on a cut run, only the lambdas whose time is not after its last snapshot) and the fraction of
snapshots inside the alpha cone, averaged over runs; the monotonicity of a
health indicator (default: the RMS of each snapshot over both channels) and, on complete runs, its
trendability across runs (Coble & Hines 2009) and per run its correlation with time (Javed et al. 2015).

:func:`load_inputs` and :func:`evaluate_model` are what ``faultgen evaluate`` runs for a model file of
``faultgen train --task rul`` and what ``benchmarks/rul_pronostia.py`` prints: the model's scores beside the
best constant-RUL and the best RUL-proportional-to-age predictors of the same cuts
(:mod:`generator.life.baselines`, tuned on the answers), each scored by :func:`evaluate` too;
:func:`format_rul_evaluation` is the text the command prints.
"""

from __future__ import annotations

import csv
import hashlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from . import baselines, features, metrics
from .baselines import CUT_FRACTIONS, Cut, cuts
from .runs import Run

Predictor = Callable[[Run], np.ndarray]
LAMBDAS: tuple[float, ...] = (0.25, 0.5, 0.75)
TRUTH_COLUMNS = ("run", "actual_rul_s")


def read_truth(path: str | Path) -> dict[str, float]:
    """``{run id: actual RUL s}`` from a CSV file with a header ``run,actual_rul_s`` (the RUL at each run's
    last snapshot, > 0); every fault is one :class:`ConfigError` naming the file, and the line or column."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"--truth {path}: cannot read ({type(exc).__name__})") from None
    reader = csv.DictReader(text.splitlines())
    header = [(h or "").strip() for h in (reader.fieldnames or [])]
    if not header:
        raise ConfigError(f"--truth {path}: empty; expected a header 'run,actual_rul_s' and one row per run")
    for name in header:
        if name not in TRUTH_COLUMNS:
            raise ConfigError(f"--truth {path}: column {name!r} is not one of run, actual_rul_s")
    for name in TRUTH_COLUMNS:
        if name not in header:
            raise ConfigError(f"--truth {path}: no column {name!r} (the header is 'run,actual_rul_s')")
    if len(set(header)) != len(header):
        raise ConfigError(f"--truth {path}: a column named twice in the header {','.join(header)}")
    reader.fieldnames = header
    out: dict[str, float] = {}
    for row in reader:
        line = reader.line_num
        if None in row:
            raise ConfigError(f"--truth {path}: line {line}: more fields than the header's two")
        run = (row["run"] or "").strip()
        value = (row["actual_rul_s"] or "").strip()
        if not run:
            raise ConfigError(f"--truth {path}: line {line}: no run name")
        try:
            rul = float(value)
        except ValueError:
            raise ConfigError(f"--truth {path}: line {line}: actual_rul_s {value!r} is not a number") from None
        if not (math.isfinite(rul) and rul > 0):
            raise ConfigError(f"--truth {path}: line {line}: actual_rul_s {value} of run {run} must be a finite "
                              "number of seconds > 0 (the RUL at the run's last snapshot)")
        if run in out:
            raise ConfigError(f"--truth {path}: line {line}: run {run} listed twice")
        out[run] = rul
    if not out:
        raise ConfigError(f"--truth {path}: no row (one per run: run,actual_rul_s)")
    return out


def _prefix(run: Run, last: int) -> Run:
    return replace(run, t_s=run.t_s[:last + 1], acc=run.acc[:last + 1],
                   clock_s=None if run.clock_s is None else run.clock_s[:last + 1])


def _predictions(predict: Predictor, run: Run) -> np.ndarray:
    p = np.asarray(predict(run), dtype=np.float64).ravel()
    if p.shape != (run.n_snapshots,) or not np.all(np.isfinite(p)):
        raise ConfigError(f"{run.run_id}: the predictor must give one finite RUL per snapshot "
                          f"({run.n_snapshots}), got shape {p.shape}")
    return p


def rms_indicator(run: Run) -> np.ndarray:
    return features.rms(run.acc.reshape(run.n_snapshots, -1))


def check_runs(runs: Sequence[Run], truth: dict[str, float] | None) -> None:
    """Refuse what cannot be scored: no run, a run the truth file lacks, a complete run of one snapshot
    (its life, the last snapshot's time plus the interval, is unknown)."""
    if not runs:
        raise ConfigError("no run to evaluate")
    if truth is not None:
        missing = [r.run_id for r in runs if r.run_id not in truth]
        if missing:
            raise ConfigError(f"truth file has no actual_rul_s for run {missing[0]}"
                              + (f" (nor for {len(missing) - 1} other)" if len(missing) > 1 else ""))
    else:
        short = [r.run_id for r in runs if r.n_snapshots < 2]
        if short:
            raise ConfigError(f"run {short[0]}: one snapshot; a complete run needs two or more (its life is the "
                              "last snapshot's time plus the interval), or give --truth for runs already cut")


def scored_cuts(runs: Sequence[Run], truth: dict[str, float] | None = None,
                fractions: Sequence[float] = CUT_FRACTIONS) -> list[Cut]:
    """The cuts scored: the protocol's (no truth), or one per run at its last snapshot with the truth's RUL."""
    if truth is None:
        return baselines.all_cuts(runs, fractions)
    return [Cut(r.run_id, float("nan"), r.n_snapshots - 1, float(r.t_s[-1]), truth[r.run_id]) for r in runs]


SPACING_TOLERANCE = 0.05
"""How far (a fraction of the median) an interval between snapshots may lie from the median interval before a
run counts as unevenly spaced."""


def sampling_note(run: Run, fractions: Sequence[float] | None) -> dict:
    """How a run's snapshots serve the evaluation: ``even`` (every interval within :data:`SPACING_TOLERANCE` of
    the median), the smallest, median and largest interval, and (``fractions``: complete runs) how many distinct
    snapshots the cuts fall on; ``warning``: one line, or None where the run is evenly spaced and each cut has a
    snapshot of its own."""
    d = np.diff(run.t_s)
    med = float(np.median(d)) if d.size else float("nan")
    even = bool(d.size == 0 or np.all(np.abs(d - med) <= SPACING_TOLERANCE * med))
    note: dict[str, Any] = {"even": even, "interval_min_s": float(d.min()) if d.size else None,
                            "interval_median_s": med if d.size else None,
                            "interval_max_s": float(d.max()) if d.size else None,
                            "cuts": None, "distinct_cut_snapshots": None, "warning": None}
    problems = []
    if not even:
        problems.append(f"unevenly spaced (intervals {d.min():g} to {d.max():g} s, median {med:g} s)")
    if fractions is not None and run.n_snapshots >= 2:
        idx = [c.index for c in cuts(run, fractions)]
        distinct = sorted(set(idx))
        note["cuts"], note["distinct_cut_snapshots"] = len(idx), len(distinct)
        if len(distinct) < len(idx):
            most = max(distinct, key=idx.count)
            problems.append(f"its {len(idx)} cuts fall on {len(distinct)} distinct snapshot(s) (snapshot {most} "
                            f"takes {idx.count(most)} of them)")
    if problems:
        note["warning"] = (f"run {run.run_id}: {run.n_snapshots} snapshots, {'; '.join(problems)}: its scores "
                           "(the model's and the bars') measure little")
    return note


def _mean(values) -> float | None:
    """The mean of the values that are not None (None when none is)."""
    kept = [v for v in values if v is not None]
    return float(np.mean(kept)) if kept else None


def evaluate(runs: Sequence[Run], predict: Predictor, truth: dict[str, float] | None = None,
             fractions: Sequence[float] = CUT_FRACTIONS, alpha: float = 0.2,
             health_indicator: Callable[[Run], np.ndarray] | None = rms_indicator,
             lambdas: Sequence[float] = LAMBDAS) -> dict:
    """Score ``predict`` on ``runs`` (see the module docstring).

    Returns ``{"phm2012_score", "mape", "alpha_lambda_accuracy", "alpha_accuracy", "hi_monotonicity",
    "hi_trendability", "warnings" (one line per run whose snapshots are unevenly spaced or too few for the cuts:
    :func:`sampling_note`, also each run's ``sampling``), "runs": [one row per cut: run, cut_fraction, t_cut_s, actual_rul_s, predicted_rul_s,
    percent_error, accuracy], "per_run": [one row per run], "series": {run: t_s, true_rul_s,
    predicted_rul_s, health_indicator at every snapshot}}``.  ``health_indicator=None``: no indicator (its
    entries None)."""
    check_runs(runs, truth)
    act, est, rows, per_run, series = [], [], [], [], {}
    for run in runs:
        full = _predictions(predict, run)
        if truth is None:
            true_rul = run.rul_s()
            for c in cuts(run, fractions):
                p = _predictions(predict, _prefix(run, c.index))[-1]
                act.append(c.actual_rul_s)
                est.append(float(p))
                rows.append({"run": run.run_id, "cut_fraction": c.fraction, "t_cut_s": c.t_cut_s,
                             "actual_rul_s": c.actual_rul_s, "predicted_rul_s": float(p)})
        else:
            true_rul = truth[run.run_id] + (run.t_s[-1] - run.t_s)
            act.append(truth[run.run_id])
            est.append(float(full[-1]))
            rows.append({"run": run.run_id, "cut_fraction": None, "t_cut_s": float(run.t_s[-1]),
                         "actual_rul_s": truth[run.run_id], "predicted_rul_s": float(full[-1])})
        t_eol = float(run.t_s[-1] + true_rul[-1])
        # a lambda whose time lies after a cut run's last snapshot has no prediction: not scored
        t_p = float(run.t_s[0])
        t_lam = [t_p + float(lam) * (t_eol - t_p) for lam in lambdas]
        seen = [lam for lam, t in zip(lambdas, t_lam) if t <= run.t_s[-1]]
        al = (metrics.alpha_lambda(run.t_s, true_rul, full, alpha=alpha, lambdas=seen, t_eol=t_eol)
              if seen else {"passed": [], "accuracy": None})
        passed = dict(zip(seen, al["passed"]))
        hi = None if health_indicator is None else np.asarray(health_indicator(run), dtype=np.float64).ravel()
        if hi is not None and hi.shape != (run.n_snapshots,):
            raise ConfigError(f"{run.run_id}: the health indicator must give one value per snapshot "
                              f"({run.n_snapshots}), got {hi.size}")
        hi_ok = hi is not None and hi.size >= 2 and bool(np.all(np.isfinite(hi)))
        cond = run.condition
        per_run.append({"run": run.run_id, "snapshots": run.n_snapshots, "t_last_s": float(run.t_s[-1]),
                        "speed_rpm": None if cond is None else cond[0], "load_n": None if cond is None else cond[1],
                        "sampling": sampling_note(run, fractions if truth is None else None),
                        "t_eol_s": t_eol, "alpha_lambda_accuracy": al["accuracy"],
                        "alpha_lambda_passed": [passed.get(lam) for lam in lambdas], "t_lambda_s": t_lam,
                        "alpha_accuracy": metrics.alpha_accuracy(true_rul, full, alpha),
                        "hi_monotonicity": metrics.monotonicity(hi) if hi_ok else None,
                        "hi_time_correlation": metrics.time_correlation(hi, run.t_s) if hi_ok else None})
        series[run.run_id] = {"t_s": run.t_s.tolist(), "true_rul_s": true_rul.tolist(),
                              "predicted_rul_s": full.tolist(),
                              "health_indicator": None if hi is None else hi.tolist()}
    act_a, est_a = np.array(act), np.array(est)
    acc = metrics.phm2012_accuracy(act_a, est_a)
    er = metrics.percent_error(act_a, est_a)
    for row, a, e in zip(rows, acc, er):
        row["percent_error"] = float(e)
        row["accuracy"] = float(a)
    for pr in per_run:
        mine = [i for i, row in enumerate(rows) if row["run"] == pr["run"]]
        pr["cuts"] = len(mine)
        pr["phm2012_score"] = float(np.mean(acc[mine]))
        pr["mape"] = float(np.mean(np.abs(er[mine])))
    his = [np.asarray(series[pr["run"]]["health_indicator"]) for pr in per_run if pr["hi_monotonicity"] is not None]
    return {"phm2012_score": float(np.mean(acc)), "mape": metrics.mape(act_a, est_a),
            "alpha_lambda_accuracy": _mean([p["alpha_lambda_accuracy"] for p in per_run]),
            "alpha_accuracy": float(np.mean([p["alpha_accuracy"] for p in per_run])),
            "hi_monotonicity": metrics.monotonicity(his) if his else None,
            "hi_trendability": metrics.trendability(his) if truth is None and len(his) >= 2 else None,
            "alpha": float(alpha), "lambdas": [float(x) for x in lambdas],
            "cut_fractions": None if truth is not None else [float(f) for f in fractions],
            "warnings": [p["sampling"]["warning"] for p in per_run if p["sampling"]["warning"]],
            "runs": rows, "per_run": per_run, "series": series}


# ---------------------------------------------------------------------------------------------------------
# a model file of `faultgen train --task rul`, scored beside the bars


def model_task(path: str | Path) -> str | None:
    """``"rul"`` when ``path`` is a model file of ``faultgen train --task rul``, else None (a fault
    classifier, or a file that is none: its reader says why)."""
    from .model import TASK

    path = Path(path)
    if not path.is_file():
        return None
    try:
        import torch

        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception:  # a foreign or damaged file: the fault classifier's reader names it as today
        return None
    return TASK if isinstance(ckpt, dict) and ckpt.get("task") == TASK else None


@dataclass(frozen=True)
class RulInputs:
    """What :func:`evaluate_model` scores: a loaded RUL model, the runs, the truth (None: complete runs)
    and where they came from."""

    model: Any
    runs: list[Run]
    truth: dict[str, float] | None
    model_path: str
    runs_dir: str
    truth_path: str | None
    source: str = "runs"


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def run_source(source: str | Path) -> str:
    """What ``source`` holds: ``"index"`` (a record index ``.csv`` of run-to-failure snapshots, ``faultgen
    index DIR --runs``), ``"lives"`` (a lives corpus folder or a lives ``.h5`` file of ``faultgen life
    simulate``), ``"run"`` (one ``.npz`` run) or ``"runs"`` (a folder of ``.npz`` runs and/or folders of
    ``acc_NNNNN.csv`` files, or one such folder)."""
    from ..io.manifest import MANIFEST
    from .runs import acc_files, find_runs

    p = Path(source)
    suffix = p.suffix.lower()
    if p.is_file() and suffix == ".csv":
        return "index"
    if p.is_file() and suffix in (".h5", ".hdf5"):
        return "lives"
    if p.is_file() and suffix == ".npz":
        return "run"
    if p.is_dir() and not acc_files(p) and not find_runs(p) and ((p / MANIFEST).is_file() or any(p.glob("*.h5"))):
        return "lives"
    return "runs"


def source_files(source: str | Path) -> list[Path]:
    """The files an evaluation of ``source`` reads (what ``--json`` and ``--plot`` must not overwrite)."""
    from .runs import find_runs

    p = Path(source)
    kind = run_source(p)
    if kind in ("index", "run") or (kind == "lives" and p.is_file()):
        return [p]
    if kind == "lives":
        return sorted(p.glob("*.h5")) + [p / "manifest.json"]
    return [Path(x) for x in find_runs(p)] if p.is_dir() else []


def read_source(source: str | Path) -> list[Run]:
    """The runs of ``source`` (:func:`run_source`): an index's runs (:func:`generator.life.runs.runs_from_index`,
    each with its speed and load columns), simulated lives as runs (:func:`generator.life.corpus.read_runs`,
    each with its condition; a corpus folder's shards checked against its manifest), one ``.npz`` run, or every
    run of a folder (:func:`generator.life.runs.read_runs`)."""
    from . import corpus
    from .runs import acc_files, read_run, read_runs, runs_from_index

    p = Path(source)
    kind = run_source(p)
    if kind == "index":
        return runs_from_index(p)
    if kind == "lives":
        return corpus.read_runs(p)
    if kind == "run" or (p.is_dir() and acc_files(p)):
        return [read_run(p)]
    return read_runs(p)


def with_condition(runs: Sequence[Run], speed_rpm: float | None = None, load_n: float | None = None,
                   needed: bool = True, where: str = "--runs") -> list[Run]:
    """``runs`` with ``speed_rpm`` and ``load_n`` (one condition for every run; None: each run's own, from its
    index row, its simulated life or its PRONOSTIA name ``BearingC_N``) set.  Refused in one line: a value that is
    not > 0; a value far (:data:`generator.realdata.runfolders.SPEED_TOLERANCE`) from the run's own; with
    ``needed`` (a model that reads the condition), a run whose speed or load nothing gives."""
    from ..realdata.runfolders import SPEED_TOLERANCE

    for flag, value in (("--speed-rpm", speed_rpm), ("--load-n", load_n)):
        if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            shown = format(value, "g") if isinstance(value, (int, float)) else repr(value)
            raise ConfigError(f"{flag} {shown}: must be a number > 0 ({'rpm' if 'speed' in flag else 'N'})")
    out = []
    for run in runs:
        own = run.condition
        own_speed = run.speed_rpm if run.speed_rpm is not None else (own[0] if own else None)
        own_load = run.load_n if run.load_n is not None else (own[1] if own else None)
        for flag, given, mine, unit in (("--speed-rpm", speed_rpm, own_speed, "rpm"),
                                        ("--load-n", load_n, own_load, "N")):
            if given is not None and mine is not None and abs(given - mine) > SPEED_TOLERANCE * mine:
                raise ConfigError(f"{flag} {given:g}: run {run.run_id} of {where} ran at {mine:g} {unit} (its "
                                  f"{'index row' if run.source == 'index' else 'simulated life' if run.source == 'simulated' else 'PRONOSTIA name'})")
        if speed_rpm is not None or load_n is not None:
            run = replace(run, speed_rpm=float(speed_rpm) if speed_rpm is not None else run.speed_rpm,
                          load_n=float(load_n) if load_n is not None else run.load_n)
        if needed and run.condition is None:
            has_speed, has_load = run.speed_rpm is not None, run.load_n is not None
            what = "load" if has_speed else "speed" if has_load else "speed and load"
            raise ConfigError(f"run {run.run_id} of {where}: the model needs the run's {what}; give --speed-rpm RPM "
                              "and --load-n N (one condition for every run), an index with speed_rpm and load_n "
                              "columns (faultgen index DIR --runs --speed-rpm RPM --load-n N --out INDEX.csv), or "
                              "name the run BearingC_N (PRONOSTIA's condition C)")
        out.append(run)
    return out


def load_inputs(model_path: str | Path, runs_dir: str | Path, truth_path: str | Path | None = None,
                warn: Callable[[str], None] | None = None, speed_rpm: float | None = None,
                load_n: float | None = None) -> RulInputs:
    """The model (:meth:`generator.life.model.RulModel.load`), the runs of ``runs_dir`` (:func:`read_source`: a
    folder of runs, a run-to-failure index, simulated lives), each with its condition (:func:`with_condition`:
    ``speed_rpm`` and ``load_n`` for every run, else each run's own) and the truth file (:func:`read_truth`),
    checked against each other (:func:`check_runs`; rows of the truth file naming no run are left out, with
    one ``warn`` line)."""
    from .model import RulModel

    model = RulModel.load(model_path)
    runs = with_condition(read_source(runs_dir), speed_rpm, load_n, needed=bool(model.opts.condition),
                          where=str(runs_dir))
    truth = read_truth(truth_path) if truth_path is not None else None
    if truth is not None:
        missing = [r.run_id for r in runs if r.run_id not in truth]
        if missing:
            raise ConfigError(f"--truth {truth_path}: no actual_rul_s for run {missing[0]} of {runs_dir}"
                              + (f" (nor for {len(missing) - 1} other)" if len(missing) > 1 else ""))
    check_runs(runs, truth)
    if truth is not None:
        extra = sorted(set(truth) - {r.run_id for r in runs})
        if extra:
            from ..errors import warn as user_warning

            (warn or user_warning)(f"--truth {truth_path}: no run of {runs_dir} for "
                                   f"{', '.join(extra[:5])}{' ...' if len(extra) > 5 else ''}; left out")
            truth = {k: v for k, v in truth.items() if k not in extra}
    return RulInputs(model, runs, truth, str(model_path), str(runs_dir),
                     None if truth_path is None else str(truth_path), run_source(runs_dir))


def evaluate_model(inputs: RulInputs, fractions: Sequence[float] = CUT_FRACTIONS, alpha: float = 0.2,
                   lambdas: Sequence[float] = LAMBDAS, warn: Callable[[str], None] | None = None) -> dict:
    """The model's :func:`evaluate` (its own health indicator) and the bars of the same cuts: the best
    constant RUL and the best ``RUL = k x age`` (:func:`generator.life.baselines.best_constant`,
    :func:`~generator.life.baselines.best_proportional`, tuned on the answers), each also scored by
    :func:`evaluate`.  What ``faultgen evaluate --model RUL.pt --json`` writes."""
    m, runs, truth = inputs.model, inputs.runs, inputs.truth
    res = evaluate(runs, m.predict, truth=truth, fractions=fractions, alpha=alpha,
                   health_indicator=m.health_indicator, lambdas=lambdas)
    if res["warnings"]:
        from ..errors import warn as user_warning

        for line in res["warnings"]:  # one line per run whose snapshots cannot carry the cuts
            (warn or user_warning)(line)
    cut_list = scored_cuts(runs, truth, fractions)
    c, c_score = baselines.best_constant(cut_list)
    k, k_score = baselines.best_proportional(cut_list)
    bars = {}
    for name, predict in (("best_constant", lambda r: np.full(r.n_snapshots, c)),
                          ("best_proportional", lambda r: k * r.t_s)):
        bars[name] = evaluate(runs, predict, truth=truth, fractions=fractions, alpha=alpha, health_indicator=None,
                              lambdas=lambdas)
    ckpt = getattr(m, "ckpt", None)
    out = {"model": inputs.model_path, "model_sha256": _sha256(Path(inputs.model_path)),
           "model_lives": ckpt.get("lives") if isinstance(ckpt, dict) else None,
           "runs_dir": inputs.runs_dir, "runs_source": inputs.source, "truth": inputs.truth_path, "runs": len(runs),
           "cuts": len(cut_list),
           "cut_fractions": res["cut_fractions"], "alpha": res["alpha"], "lambdas": res["lambdas"]}
    for key in ("phm2012_score", "mape", "alpha_lambda_accuracy", "alpha_accuracy", "hi_monotonicity",
                "hi_trendability"):
        out[key] = res[key]
    out.update({"best_constant_rul_s": c, "best_constant_phm2012_score": c_score,
                "best_constant_mape": bars["best_constant"]["mape"],
                "best_constant_alpha_lambda_accuracy": bars["best_constant"]["alpha_lambda_accuracy"],
                "best_constant_alpha_accuracy": bars["best_constant"]["alpha_accuracy"],
                "best_proportional_k": k, "best_proportional_phm2012_score": k_score,
                "best_proportional_mape": bars["best_proportional"]["mape"],
                "best_proportional_alpha_lambda_accuracy": bars["best_proportional"]["alpha_lambda_accuracy"],
                "best_proportional_alpha_accuracy": bars["best_proportional"]["alpha_accuracy"]})
    out["beats_best_constant"] = out["phm2012_score"] > c_score
    out["beats_best_proportional"] = out["phm2012_score"] > k_score
    out["warnings"] = res["warnings"]
    out["rows"] = res["runs"]
    out["per_run"] = res["per_run"]
    out["series"] = res["series"]
    return out


def _f(v, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]], first: int = 14) -> list[str]:
    """Text columns: the first left-aligned in ``first`` characters, the others right-aligned to fit."""
    widths = [max(len(header[j]), *(len(row[j]) for row in rows)) if rows else len(header[j])
              for j in range(len(header))]
    widths[0] = max(widths[0], first)

    def line(cells):
        return " ".join(c.ljust(w) if j == 0 else c.rjust(w) for j, (c, w) in enumerate(zip(cells, widths)))

    return [line(header)] + [line(row) for row in rows]


def format_rul_evaluation(result: dict, per_run: bool = False) -> str:
    """The text ``faultgen evaluate`` prints for a RUL model: the scores beside the bars, the health
    indicator's, one line per run; with ``per_run`` also every cut and each run's alpha-lambda points."""
    r = result
    lives = f" ({r['model_lives']} simulated lives)" if r.get("model_lives") is not None else ""
    if r["truth"] is None:
        fr = r["cut_fractions"]
        listed = ", ".join(f"{f:g}" for f in fr) if len(fr) <= 4 else f"{fr[0]:g}, {fr[1]:g}, ..., {fr[-1]:g}"
        how = f"each cut at {listed} of its life"
    else:
        how = f"each already cut, its RUL at the last snapshot from {r['truth']}"
    out = [f"RUL model {r['model']}{lives} on {r['runs']} run(s) of {r['runs_dir']}, {how}: {r['cuts']} cut(s)", ""]
    scores = [["model", f"{r['phm2012_score']:.4f}", f"{r['mape']:.2f}", _f(r["alpha_lambda_accuracy"], ".4f"),
               f"{r['alpha_accuracy']:.4f}"]]
    for label, key in ((f"best constant {r['best_constant_rul_s']:.0f} s", "best_constant"),
                       (f"best {r['best_proportional_k']:.4g} x age", "best_proportional")):
        scores.append([label, f"{r[key + '_phm2012_score']:.4f}", f"{r[key + '_mape']:.2f}",
                       _f(r[key + "_alpha_lambda_accuracy"], ".4f"), f"{r[key + '_alpha_accuracy']:.4f}"])
    out += _table(["", "PHM 2012 score", "MAPE (%)", "alpha-lambda", "in cone"], scores, first=28)
    if r["beats_best_constant"] and r["beats_best_proportional"]:
        beats = "beats both bars"
    elif r["beats_best_constant"] or r["beats_best_proportional"]:
        beats = f"beats the best {'constant' if r['beats_best_constant'] else 'proportional'} only"
    else:
        beats = "beats neither bar"
    lam = " ".join(f"{x:g}" for x in r["lambdas"])
    out.append(f"(the bars are tuned on the answers of these cuts; the model {beats}; alpha {r['alpha']:g} at "
               f"lambda {lam} (per run: + in the cone, - outside, . after a cut run's last snapshot, not scored); "
               "in cone: the fraction of every snapshot's prediction within 1 +- alpha of the true RUL)")
    out.append(f"health indicator: monotonicity {_f(r['hi_monotonicity'], '.4f')}, trendability "
               f"{_f(r['hi_trendability'], '.4f')}" + (" (complete runs only)" if r["truth"] is not None else ""))
    out.append("")
    rows = []
    for p in r["per_run"]:
        passed = "".join("." if x is None else "+" if x else "-" for x in p["alpha_lambda_passed"])
        rows.append([p["run"], str(p["snapshots"]), f"{p['t_eol_s']:.0f}", str(p["cuts"]), f"{p['phm2012_score']:.4f}",
                     f"{p['mape']:.2f}", f"{_f(p['alpha_lambda_accuracy'], '.4f')} {passed}",
                     f"{p['alpha_accuracy']:.4f}", _f(p["hi_monotonicity"], ".4f"),
                     _f(p["hi_time_correlation"], ".4f")])
    out += _table(["run", "snapshots", "EoL (s)", "cuts", "PHM 2012", "MAPE (%)", "alpha-lambda", "in cone",
                   "HI mono", "|corr(HI,t)|"], rows)
    if per_run:
        rows = [[row["run"], "-" if row["cut_fraction"] is None else f"{row['cut_fraction']:.1f}",
                 f"{row['t_cut_s']:.0f}", f"{row['actual_rul_s']:.0f}", f"{row['predicted_rul_s']:.0f}",
                 f"{row['percent_error']:.1f}", f"{row['accuracy']:.4f}"] for row in r["rows"]]
        out += [""] + _table(["run", "cut", "t_cut (s)", "actual RUL (s)", "predicted (s)", "Er (%)", "A"], rows)
        rows = []
        for p in r["per_run"]:
            s = r["series"][p["run"]]
            t = np.asarray(s["t_s"])
            for lam_v, t_lam, ok in zip(r["lambdas"], p["t_lambda_s"], p["alpha_lambda_passed"]):
                if ok is None:
                    rows.append([p["run"], f"{lam_v:g}", f"{t_lam:.0f}", "-", "-", "after the cut: not scored"])
                    continue
                i = max(int(np.searchsorted(t, t_lam, side="right")) - 1, 0)
                rows.append([p["run"], f"{lam_v:g}", f"{t_lam:.0f}", f"{s['true_rul_s'][i]:.0f}",
                             f"{s['predicted_rul_s'][i]:.0f}", "yes" if ok else "no"])
        out += [""] + _table(["run", "lambda", "t_lambda (s)", "true RUL (s)", "predicted (s)", "in cone"], rows)
    return "\n".join(out)
