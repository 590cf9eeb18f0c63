"""The baseline prognostic model: vibration features of a life's snapshots -> remaining useful life.

Trained on simulated lives only (files of :func:`generator.life.trajectory.write_lives`), applied to any
:class:`~generator.life.runs.Run`.  Per snapshot k, using snapshots 0..k only (causal):

1. **Features** per channel: ln RMS, ln RMS in each band of :data:`generator.life.features.BANDS_HZ` and
   ln kurtosis (Pearson's) of the snapshot.
2. **Own scale removed**: minus their median over the run's first ``baseline_snapshots`` snapshots (fewer
   while the run is younger), so that a machine's own level, its sensor's gain and its mounting cancel:
   the features say how far the bearing has moved from where it started, in log ratios.
3. **Smoothed**: the median over the last ``window`` snapshots (single knocks do not move it), and the
   running maximum of that median since the start (a rise, once seen, is remembered).
4. **Age and load**: ln of the age ``t_k + interval`` and, where ``condition`` is on, ln of the ISO 281
   basic rating life L10 of the run's speed and load in seconds (the load rating of the training lives).
5. **Regressor**: a two-layer perceptron (tanh) from these inputs (standardised on the training lives) to
   ln RUL, trained by Adam (full batch) on ``samples_per_life`` snapshots drawn at random from every
   training life (the features computed on the whole life first), each life weighted equally, on the
   PHM 2012 accuracy itself (loss ``1 - A``, the asymmetric score of :func:`generator.life.metrics.
   phm2012_accuracy`, which halves every 5 % late and every 20 % early) plus a small asymmetric absolute
   error on ln RUL (late weighs ``late_weight``, early ``1 - late_weight``) that keeps a gradient where the
   accuracy has none.

Steps 1-3 are the model's inputs only where ``vibration`` is on (``--set vibration=true``).  The
default is off: of the variants scored on the six PRONOSTIA learning runs the one with age and L10 only
scored best (docs/prognostics.md, "What was tuned on what").

``regressor = "lognormal"`` (the default; age and L10 only, so not where ``vibration`` is on, which takes
the perceptron) replaces step 5 by the residual-life prior of the training lives: a log-normal law of
life / L10 fitted to them by maximum likelihood (:func:`fit_prior`), and at each age the RUL that
maximises the expected PHM 2012 accuracy over the lives still running, each weighted by 1 / life
(:func:`prior_rul`); ``regressor = "mlp"`` is the perceptron of step 5.

The health indicator (:meth:`RulModel.health_indicator`) is step 3's smoothed ln RMS ratio, the mean of
the two channels.  The model file is ``torch.save`` of a plain dict (``weights_only=True`` loads it) that
records its provenance: each data file's path, size and sha256, the lives' config, the options and the
training history.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..validation import Option, Table
from . import degradation as dg
from . import features as ft
from .runs import Run

FORMAT = 1
TASK = "rul"
FEATURES = ("ln_rms",) + tuple(f"ln_band_rms_{lo / 1000:g}_{hi / 1000:g}khz" for lo, hi in ft.BANDS_HZ) \
    + ("ln_kurtosis",)


REGRESSORS = ("lognormal", "mlp")


def _o(default, kind: str, help: str, **kw):
    """A field of :class:`RulOptions` with its declaration (:class:`generator.validation.Option`)."""
    return field(default=default, metadata={"spec": dict(kind=kind, help=help, **kw)})


@dataclass(frozen=True)
class RulOptions:
    """Options of :func:`train` (docs/prognostics.md says which were chosen on what); each declared with
    its type, range and help (:data:`RUL_TABLE`, the RUL options' table of the one option registry)."""

    baseline_snapshots: int = _o(30, "int", "snapshots whose median is the run's own scale (step 2)", low=1)
    window: int = _o(30, "int", "snapshots of the running median (step 3)", low=1)
    condition: bool = _o(True, "bool", "give the regressor ln L10 of the run's speed and load (step 4)")
    vibration: bool = _o(False, "bool", "give the regressor the vibration features of steps 1-3")
    hidden: int = _o(32, "int", "units of the perceptron's hidden layer", low=1)
    steps: int = _o(1500, "int", "Adam steps (full batch)", low=1)
    lr: float = _o(3e-3, "float", "Adam learning rate", low=0, low_open=True)
    weight_decay: float = _o(1e-4, "float", "Adam weight decay")
    late_weight: float = _o(0.8, "float", "weight of a late prediction in the auxiliary absolute error (early: "
                            "1 - this)", low=0, low_open=True, high=1, high_open=True)
    aux_weight: float = _o(0.1, "float", "weight of the auxiliary absolute error beside 1 - A")
    samples_per_life: int = _o(256, "int", "snapshots drawn from every training life", low=1)
    seed: int = _o(0, "int", "seed of the weights and of the drawn snapshots")
    regressor: str = _o("lognormal", "str", "lognormal: the log-normal residual-life prior of the training lives "
                        "(age and L10 only); mlp: the perceptron (always with vibration = true)",
                        choices=REGRESSORS)

    def __post_init__(self):
        for option in RUL_TABLE:
            option.check(getattr(self, option.key))

    @classmethod
    def from_mapping(cls, values: dict[str, Any]) -> RulOptions:
        """From ``{"window": 10, ...}`` (``faultgen train --task rul --set KEY=VALUE``), each value checked."""
        return cls(**RUL_TABLE.check_all(values))


RUL_TABLE = Table("rul", "RUL option", tuple(
    Option(f.name, f.metadata["spec"]["kind"], f.default, **{k: v for k, v in f.metadata["spec"].items() if k != "kind"})
    for f in fields(RulOptions)), title="RUL options", intro=(
    "The options of the RUL model (`faultgen train --task rul --set KEY=VALUE`, `--seed`; "
    "`generator.life.model.RulOptions`), recorded in its model file."))
"""The RUL options as a table of the one option registry (:mod:`generator.validation`)."""


def snapshot_features(acc: np.ndarray, fs_hz: float) -> np.ndarray:
    """[snapshots, channels x features] of step 1 (the order of :data:`FEATURES`, channel by channel)."""
    acc = np.asarray(acc)
    n, ch = acc.shape[0], acc.shape[1]
    tiny = 1e-9
    cols = [np.log(ft.rms(acc) + tiny)[..., None], np.log(ft.band_rms(acc, fs_hz) + tiny),
            np.log(np.nan_to_num(ft.kurtosis(acc), nan=3.0) + tiny)[..., None]]
    return np.concatenate(cols, axis=-1).reshape(n, ch * len(FEATURES))


def _expanding_baseline(raw: np.ndarray, b: int) -> np.ndarray:
    """Per snapshot k: the median of raw[:min(k + 1, b)] (causal)."""
    base = np.empty_like(raw)
    m = min(b, raw.shape[0])
    for k in range(m):
        base[k] = np.median(raw[:k + 1], axis=0)
    base[m:] = base[m - 1]
    return base


def _running_median(x: np.ndarray, w: int) -> np.ndarray:
    """Per snapshot k: the median of x[max(0, k - w + 1):k + 1]."""
    n = x.shape[0]
    out = np.empty_like(x)
    head = min(w - 1, n)
    for k in range(head):
        out[k] = np.median(x[:k + 1], axis=0)
    if n >= w:
        win = np.lib.stride_tricks.sliding_window_view(x, w, axis=0)  # [n - w + 1, cols, w]
        out[w - 1:] = np.median(win, axis=-1)
    return out


def health_features(acc: np.ndarray, fs_hz: float, opts: RulOptions) -> np.ndarray:
    """Steps 1-3: [snapshots, 2 x channels x features] (the smoothed ratios, then their running maxima)."""
    raw = snapshot_features(acc, fs_hz)
    rel = raw - _expanding_baseline(raw, int(opts.baseline_snapshots))
    smooth = _running_median(rel, int(opts.window))
    return np.concatenate([smooth, np.maximum.accumulate(smooth, axis=0)], axis=1)


def inputs(acc: np.ndarray, fs_hz: float, t_s: np.ndarray, interval_s: float, l10_s: float | None,
           opts: RulOptions) -> np.ndarray:
    """The regressor's inputs of every snapshot (steps 1-4), float64 [snapshots, inputs]."""
    cols = [np.log(np.asarray(t_s, dtype=np.float64) + interval_s)[:, None]]
    if opts.condition:
        if l10_s is None:
            raise ConfigError("the model needs the run's operating condition (speed and load) for its L10")
        cols.append(np.full((len(t_s), 1), math.log(l10_s)))
    if opts.vibration:
        cols.insert(0, health_features(acc, fs_hz, opts))
    return np.concatenate(cols, axis=1)


def _net(n_in: int, hidden: int):
    import torch

    return torch.nn.Sequential(torch.nn.Linear(n_in, hidden), torch.nn.Tanh(), torch.nn.Linear(hidden, hidden),
                               torch.nn.Tanh(), torch.nn.Linear(hidden, 1))


def _phm_loss(pred_ln, act_ln, weight, opts: RulOptions):
    import torch

    ratio = torch.exp(pred_ln - act_ln)  # pred / act
    er = 100.0 * (1.0 - ratio)
    rate = torch.where(er <= 0, torch.full_like(er, math.log(2.0) / 5.0), torch.full_like(er, -math.log(2.0) / 20.0))
    acc = torch.exp(torch.clamp(rate * er, max=0.0))
    d = pred_ln - act_ln
    aux = torch.where(d > 0, opts.late_weight * d, (opts.late_weight - 1.0) * d)
    return torch.sum(weight * ((1.0 - acc) + opts.aux_weight * aux)), torch.sum(weight * acc)


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _config_sha256(spec: dict) -> str:
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()


def _l10(c_n: float, exponent: float, speed_rpm: float, load_n: float) -> float:
    return dg.l10_seconds(c_n, load_n, speed_rpm, exponent)


def training_inputs(paths: Sequence[str | Path], opts: RulOptions) -> dict:
    """The inputs and targets of every snapshot of the lives in ``paths`` (files of ``write_lives``)."""
    from .corpus import data_files
    from .trajectory import FILE_TYPE, open_lives_h5

    paths = data_files(paths)  # a corpus folder: its shards, checked against its manifest
    xs, ys, ws, data, specs, life_s, l10_s = [], [], [], [], [], [], []
    fs = interval = None
    c_n = exponent = None
    n_lives = 0
    for p in paths:
        p = Path(p)
        if not p.is_file():
            raise ConfigError(f"--data {p}: no such file (a file of simulated lives, `faultgen life simulate`)")
        try:
            f = open_lives_h5(p)  # a read that fails names the file
        except OSError as exc:
            raise ConfigError(f"--data {p}: not a readable HDF5 file ({exc})".splitlines()[0]) from None
        with f:
            if f.attrs.get("file_type") != FILE_TYPE:
                raise ConfigError(f"--data {p}: not a file of simulated lives (file_type "
                                  f"{f.attrs.get('file_type')!r}; `faultgen life simulate` writes them)")
            spec = json.loads(f.attrs["spec"])
            this_fs, this_interval = float(f.attrs["fs_hz"]), float(f.attrs["interval_s"])
            if fs is None:
                fs, interval = this_fs, this_interval
                c_n = float(spec["degradation"]["dynamic_load_rating_n"])
                exponent = float(spec["degradation"]["life_exponent"])
            elif (this_fs, this_interval) != (fs, interval):
                raise ConfigError(f"--data {p}: {this_fs:g} Hz every {this_interval:g} s, the first file "
                                  f"{fs:g} Hz every {interval:g} s")
            lab = {k: f["labels"][k][()] for k in ("trajectory", "t_s", "rul_s", "life_s", "speed_rpm",
                                                  "radial_load_n")}
            traj = lab["trajectory"]
            starts = np.flatnonzero(np.r_[True, traj[1:] != traj[:-1]])
            ends = np.r_[starts[1:], traj.size]
            for s, e in zip(starts, ends):
                acc = f["signal"][s:e] if opts.vibration else None
                l10 = _l10(c_n, exponent, float(lab["speed_rpm"][s]), float(lab["radial_load_n"][s]))
                life_s.append(float(lab["life_s"][s]))
                l10_s.append(l10)
                x = inputs(acc, fs, lab["t_s"][s:e], interval, l10, opts)
                rng = np.random.default_rng([int(opts.seed), int(traj[s])])
                take = np.sort(rng.choice(e - s, size=min(int(opts.samples_per_life), e - s), replace=False))
                xs.append(x[take])
                ys.append(np.log(lab["rul_s"][s:e][take]))
                ws.append(np.full(take.size, 1.0 / take.size))
                n_lives += 1
            specs.append(spec)
        data.append({"path": str(p), "bytes": p.stat().st_size, "sha256": file_sha256(p),
                     "lives": len(starts), "snapshots": int(traj.size),
                     "lives_config_sha256": _config_sha256(spec)})
    if not xs:
        raise ConfigError("--data: no life to train on")
    return {"x": np.concatenate(xs), "y": np.concatenate(ys), "w": np.concatenate(ws) / n_lives, "data": data,
            "spec": specs[0], "fs_hz": fs, "interval_s": interval, "c_n": c_n, "exponent": exponent,
            "lives": n_lives, "life_s": np.array(life_s), "l10_s": np.array(l10_s)}


def fit_arrays(x: np.ndarray, y: np.ndarray, w: np.ndarray, opts: RulOptions = RulOptions(), progress=None) -> dict:
    """Step 5 on given inputs ``x`` [samples, inputs], targets ``y`` (ln RUL) and weights ``w`` (summing to
    1): ``{"state_dict", "x_mean", "x_std", "y_mean", "y_std", "history"}``."""
    import torch

    x_mean, x_std = x.mean(axis=0), x.std(axis=0)
    x_std = np.where(x_std > 1e-9, x_std, 1.0)
    y_mean, y_std = float(np.sum(w * y)), float(np.sqrt(np.sum(w * (y - np.sum(w * y)) ** 2)) or 1.0)
    torch.manual_seed(int(opts.seed))
    net = _net(x.shape[1], int(opts.hidden))
    xt = torch.from_numpy(((x - x_mean) / x_std).astype(np.float32))
    yt, wt = torch.from_numpy(y.astype(np.float32)), torch.from_numpy(w.astype(np.float32))
    optim = torch.optim.Adam(net.parameters(), lr=opts.lr, weight_decay=opts.weight_decay)
    history = []
    for step in range(int(opts.steps)):
        optim.zero_grad()
        pred = net(xt)[:, 0] * y_std + y_mean
        loss, score = _phm_loss(pred, yt, wt, opts)
        loss.backward()
        optim.step()
        if step % 100 == 0 or step == opts.steps - 1:
            history.append({"step": step, "loss": float(loss.detach()), "train_accuracy": float(score.detach())})
            if progress:
                progress(history[-1])
    if not all(math.isfinite(h["loss"]) for h in history):
        raise ConfigError("the RUL model's training diverged (a non-finite loss); lower lr")
    return {"state_dict": {k: v.detach().clone() for k, v in net.state_dict().items()},
            "x_mean": x_mean.tolist(), "x_std": x_std.tolist(), "y_mean": y_mean, "y_std": y_std,
            "history": history}


def train(paths: Sequence[str | Path], out: str | Path, opts: RulOptions = RulOptions(), progress=None) -> dict:
    """Train on the lives of ``paths`` and write the model file ``out`` (atomically); returns its dict."""
    import torch

    from .._version import __version__
    from ..io.atomic import atomic_path

    d = training_inputs(paths, opts)
    x = d["x"]
    if regressor_of(opts) == "lognormal":
        fit = fit_prior(d, opts)
    else:
        fit = fit_arrays(x, d["y"], d["w"], opts, progress)
    ckpt = {"task": TASK, "format": FORMAT, "version": __version__, "options": asdict(opts),
            "features": list(FEATURES), "n_inputs": int(x.shape[1]),
            "state_dict": fit.get("state_dict"), "x_mean": fit.get("x_mean"), "x_std": fit.get("x_std"),
            "y_mean": fit.get("y_mean"), "y_std": fit.get("y_std"), "prior": fit.get("prior"),
            "fs_hz": d["fs_hz"], "interval_s": d["interval_s"], "dynamic_load_rating_n": d["c_n"],
            "life_exponent": d["exponent"], "data": d["data"], "lives": d["lives"],
            "snapshots": int(x.shape[0]), "lives_config": json.dumps(d["spec"], sort_keys=True),
            "lives_config_sha256": _config_sha256(d["spec"]),
            "history": fit["history"]}
    buf = io.BytesIO()
    torch.save(ckpt, buf)
    with atomic_path(out) as tmp:
        Path(tmp).write_bytes(buf.getvalue())
    return ckpt




def regressor_of(opts: RulOptions) -> str:
    """The regressor used: ``opts.regressor``, but the perceptron wherever the vibration inputs are on (the
    log-normal prior reads age and L10 only)."""
    return "mlp" if opts.vibration else opts.regressor
PRIOR_NODES = 400      # equal-probability quantiles of the life distribution
PRIOR_AGES = 256       # ages (log-spaced) at which the prior's RUL is optimised, interpolated between
PRIOR_CANDIDATES = 1200  # candidate RULs (log-spaced, 1 s to the longest life)


def prior_rul(t_s: np.ndarray, mu: float, sigma: float, interval_s: float) -> np.ndarray:
    """The RUL (s) at ages ``t_s`` that maximises the expected PHM 2012 accuracy when the life L is
    log-normal (ln L ~ N(mu, sigma^2), L in s) and the bearing has lived to t: the residual life L - t of
    the lives longer than t, each weighted by 1 / L (a life's snapshots, or cuts, lie uniformly over it:
    an age t comes from a life L with density proportional to p(L) / L).  The quantiles of L at
    ``PRIOR_NODES`` equal steps of probability stand for the distribution; the optimum is taken over
    ``PRIOR_CANDIDATES`` log-spaced RULs at ``PRIOR_AGES`` log-spaced ages and interpolated in ln age.  Past
    the longest node: ``interval_s``."""
    from scipy.special import ndtri

    from .metrics import phm2012_accuracy

    t_s = np.asarray(t_s, dtype=np.float64)
    if t_s.size == 0:
        return t_s.copy()
    lives = np.exp(mu + sigma * ndtri((np.arange(PRIOR_NODES) + 0.5) / PRIOR_NODES))
    cand = np.exp(np.linspace(0.0, math.log(max(lives[-1], 2.0)), PRIOR_CANDIDATES))
    ages = np.exp(np.linspace(math.log(max(t_s.min(), 0.0) + interval_s), math.log(t_s.max() + interval_s),
                              PRIOR_AGES)) - interval_s
    best = np.empty(ages.size)
    for i, t in enumerate(ages):
        alive = lives > t
        if not alive.any():
            best[i] = interval_s
            continue
        rul, w = lives[alive] - t, 1.0 / lives[alive]
        expected = phm2012_accuracy(np.broadcast_to(rul, (cand.size, rul.size)), cand[:, None]) @ w
        best[i] = cand[int(np.argmax(expected))]
    if ages.size == 1 or ages[-1] <= ages[0]:
        return np.full(t_s.size, best[0])
    return np.exp(np.interp(np.log(t_s + interval_s), np.log(ages + interval_s), np.log(best)))


def fit_prior(d: dict, opts: RulOptions) -> dict:
    """The log-normal life law of the training lives (maximum likelihood: the mean and standard deviation
    of ln life, in units of L10 where ``condition`` is on), and its training accuracy on the sampled
    snapshots of :func:`training_inputs`."""
    from .metrics import phm2012_accuracy

    ln_life = np.log(d["life_s"] / (d["l10_s"] if opts.condition else 1.0))
    mu, sigma = float(ln_life.mean()), float(ln_life.std())
    if not sigma > 0:
        raise ConfigError("the log-normal prior needs lives of more than one length")
    t = np.exp(d["x"][:, -2 if opts.condition else -1]) - d["interval_s"]
    pred = np.empty(t.size)
    shift = d["x"][:, -1] if opts.condition else np.zeros(t.size)
    for value in np.unique(shift):
        sel = shift == value
        pred[sel] = prior_rul(t[sel], mu + float(value), sigma, d["interval_s"])
    acc = float(np.sum(d["w"] * phm2012_accuracy(np.exp(d["y"]), pred)))
    return {"prior": {"mu": mu, "sigma": sigma, "unit": "L10" if opts.condition else "s"},
            "history": [{"step": 0, "loss": 1.0 - acc, "train_accuracy": acc}]}


class RulModel:
    """A trained model file, as a predictor of :func:`generator.life.evaluate.evaluate`."""

    def __init__(self, ckpt: dict):
        import torch

        self.ckpt = ckpt
        self.opts = RulOptions(**{"regressor": "mlp", **ckpt["options"]})  # files before the prior: the perceptron
        self._torch = torch
        if regressor_of(self.opts) == "mlp":
            self.net = _net(int(ckpt["n_inputs"]), self.opts.hidden)
            self.net.load_state_dict(ckpt["state_dict"])
            self.net.eval()
            self.x_mean, self.x_std = np.array(ckpt["x_mean"]), np.array(ckpt["x_std"])

    @classmethod
    def load(cls, path: str | Path) -> RulModel:
        import pickle

        import torch

        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"--model {path}: no such file")
        try:
            ckpt = torch.load(path, map_location="cpu", weights_only=True)
        except (OSError, RuntimeError, EOFError, pickle.UnpicklingError, ValueError) as exc:
            raise ConfigError(f"--model {path}: not a readable model file ({type(exc).__name__})") from None
        if not isinstance(ckpt, dict) or ckpt.get("task") != TASK:
            raise ConfigError(f"--model {path}: not a RUL model (`faultgen train --task rul` writes them)")
        if ckpt.get("format") != FORMAT:
            raise ConfigError(f"--model {path}: RUL model format {ckpt.get('format')}, this version reads {FORMAT}")
        return cls(ckpt)

    def _l10(self, run: Run, condition: tuple[float, float] | None) -> float | None:
        cond = condition if condition is not None else run.condition
        if cond is None:
            return None
        return _l10(self.ckpt["dynamic_load_rating_n"], self.ckpt["life_exponent"], cond[0], cond[1])

    def _check(self, run: Run) -> None:
        if abs(run.fs_hz - self.ckpt["fs_hz"]) > 1e-6 * self.ckpt["fs_hz"]:
            raise ConfigError(f"{run.run_id}: sampled at {run.fs_hz:g} Hz, the model at {self.ckpt['fs_hz']:g} Hz")

    def predict(self, run: Run, condition: tuple[float, float] | None = None) -> np.ndarray:
        """Predicted RUL (s) at every snapshot of ``run`` (each from snapshots 0..k only)."""
        self._check(run)
        l10 = self._l10(run, condition)
        if self.opts.condition and l10 is None:
            raise ConfigError(f"{run.run_id}: the model needs the run's speed and load (a PRONOSTIA name "
                              "BearingC_N gives them)")
        if regressor_of(self.opts) == "lognormal":
            prior = self.ckpt["prior"]
            return prior_rul(run.t_s, prior["mu"] + (math.log(l10) if self.opts.condition else 0.0), prior["sigma"],
                             self.ckpt["interval_s"])
        x = inputs(run.acc, run.fs_hz, run.t_s, self.ckpt["interval_s"], l10, self.opts)
        with self._torch.no_grad():
            z = self.net(self._torch.from_numpy(((x - self.x_mean) / self.x_std).astype(np.float32)))[:, 0]
        return np.exp(z.numpy().astype(np.float64) * self.ckpt["y_std"] + self.ckpt["y_mean"])

    def health_indicator(self, run: Run) -> np.ndarray:
        """The smoothed ln RMS ratio to the run's start, mean over channels (step 3)."""
        h = health_features(run.acc, run.fs_hz, self.opts)
        per = len(FEATURES)
        return np.mean([h[:, c * per] for c in range(run.acc.shape[1])], axis=0)
