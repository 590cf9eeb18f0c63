"""The Python face of faultgen: what ``import generator`` offers (the CLI is a thin layer over the same).

* ``generator.simulate(config=None, overrides=None, **keys)`` -> one :class:`~generator.simulator.Record`;
* ``generator.sweep(config, out=None, overrides=None, **options)`` -> a corpus folder, and its
  :class:`~generator.corpus.run.SweepResult`;
* ``generator.train(data, out, ...)`` -> a model file (``faultgen train``);
* ``generator.evaluate(model, index=..., cwru=...)`` -> its metrics on real records (``faultgen evaluate``);
* ``generator.adapt(model, out, index=..., cwru=...)`` -> a model adapted to unlabelled records
  (``faultgen adapt``);
* ``generator.read_records(path)`` -> one record file's signals, labels and parameters;
* ``generator.ml.WindowDataset`` -> windows of a corpus for PyTorch (imports torch when first used).

Each is a plain function over the modules that do the work (:mod:`generator.simulator`,
:mod:`generator.corpus`, :mod:`generator.ml`), imported when first called.  Keyword overrides name a key
with its first dot written as an underscore (``fault_size_mm=0.3`` is ``fault.size_mm``, ``seed=3`` is
``seed``); ``overrides={"fault.size_mm": 0.3}`` says the same with the registry's own spelling.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from .errors import ConfigError
from .validation import refuse


def _keyword_overrides(overrides: Mapping[str, Any] | None, keys: Mapping[str, Any]) -> dict[str, Any]:
    from .params import BY_KEY, lookup

    out = dict(overrides or {})
    for name, value in keys.items():
        if name in BY_KEY:
            key = name
        else:
            section, _, rest = name.partition("_")
            key = f"{section}.{rest}"
            if key not in BY_KEY:
                try:
                    lookup(key)
                except ConfigError as exc:
                    raise ConfigError(f"{name}= (read as {exc})") from None
        out[key] = value
    return out


def simulate(config: str | Path | Mapping[str, Any] | None = None, overrides: Mapping[str, Any] | None = None,
             **keys: Any):
    """Simulate one record.

    ``config``: None (every default), a TOML path, or a dict, nested as in TOML (``{"fault": {"type":
    "ball"}}``) or flat (``{"fault.type": "ball"}``); ``overrides`` (``{"fault.size_mm": 0.3}``) and
    keyword keys (``fault_size_mm=0.3``) are applied on top.  Defaults are filled in and every value
    is checked against the registry: a mistake raises one :class:`~generator.errors.ConfigError`
    naming the key, as the CLI reports it.  Returns a :class:`~generator.simulator.Record` (``signal``
    [channels, samples] in m/s^2, ``fs_hz``, ``channels``, ``label``, ``params``, ``config``).
    """
    from . import config as _config
    from .simulator import simulate as simulate_config

    return simulate_config(_config.build(config, _keyword_overrides(overrides, keys)))


def sweep(config: str | Path | Mapping[str, Any], out: str | Path | None = None,
          overrides: Mapping[str, Any] | None = None, *, jobs: int = 1, backend: str | None = None,
          scheduler: str | None = None, shard_size: int | None = None, overwrite: bool = False,
          on_error: str = "fail", progress: bool = True):
    """Simulate a corpus of HDF5 shards into ``out`` (default ``datasets/<name>/``), as ``faultgen sweep``.

    ``config``: a sweep TOML path or its parsed dict (``{"name": ..., "static": {...}, "sweep": {...}}``);
    ``overrides``: ``{"signal.duration_s": 2, "seed": 1}`` (registry keys go to ``[static]``, top-level
    keys replace their value, as ``--set``).  Rerunning into the same folder resumes.  Returns the
    :class:`~generator.corpus.run.SweepResult`.
    """
    from .corpus.backends import DEFAULT_BACKEND
    from .corpus.run import run_sweep
    from .corpus.spec import load_spec, parse_spec, apply_overrides

    items = [f"{k}={_toml_value(k, v)}" for k, v in (overrides or {}).items()]
    if isinstance(config, (str, Path)):
        spec = load_spec(config, items)
    elif isinstance(config, Mapping):
        spec = parse_spec(apply_overrides(dict(config), items))
    else:
        raise ConfigError(f"config: expected a sweep TOML path or a dict, got {type(config).__name__}")
    spec = spec.with_shard_size(shard_size)
    backend = backend or ("dask" if scheduler else DEFAULT_BACKEND)
    return run_sweep(spec, Path(out) if out is not None else Path("datasets") / spec.name, jobs=jobs,
                     backend=backend, scheduler=scheduler, overwrite=overwrite, on_error=on_error,
                     progress=progress)


def _toml_value(key: str, value: Any) -> str:
    """The override ``key = value`` as the TOML text ``--set`` reads (strings quoted, booleans lower case)."""
    import json

    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return json.dumps(value)
    raise ConfigError(f"{key} = {value!r}: a sweep override is a number, a string or a boolean"
                      + (" (a sweep cannot unset a key: leave it out of the config)" if value is None else ""))


def read_records(path: str | Path, *, signals: bool = True) -> dict[str, Any]:
    """One record file: ``{"signal": float32 [n, channels, length], "label", "classes", "channels",
    "fs_hz", "shape", "params": {column: array}, "units", "attrs"}``; ``signals=False`` reads metadata only.
    A corpus folder's shards are listed in its ``manifest.json`` (or use ``generator.ml.WindowDataset``)."""
    from .io.records import read_records as read_file

    if Path(path).is_dir():
        raise ConfigError(f"{path}: a folder; read_records reads one .h5 file (the shards of a corpus are "
                          "listed in its manifest.json; generator.ml.WindowDataset reads a whole corpus)")
    return read_file(path, signals=signals)


def _paths(data: str | Path | Sequence[str | Path]) -> list[str]:
    return [str(data)] if isinstance(data, (str, Path)) else [str(d) for d in data]


def train(data: str | Path | Sequence[str | Path], out: str | Path | None, *, recipe: str | None = None,
          config: str | Path | None = None, options: Mapping[str, Any] | None = None,
          allow_incomplete: bool = False, progress: bool = True) -> dict[str, Any]:
    """Train the fault classifier on corpora, as ``faultgen train --data DIR ... --out MODEL.pt``.

    ``data``: a corpus folder or shard file, or several; ``out``: the model file to write (None: write
    nothing); ``recipe``: ``"sim2real"`` (the default) or ``"plain"``; ``config``: a TOML file with a
    ``[train]`` table; ``options``: training options by key (``{"epochs": 3, "augment.polarity": 0}``,
    the keys of ``faultgen train --help``), applied last.  A corpus whose sweep has not finished is
    refused unless ``allow_incomplete``.  Every option is checked as the command checks it (one
    :class:`~generator.errors.ConfigError` naming it).  Returns the model file's dict (``history``,
    ``classes``, ``window``, ``config_sha256``, ...).  Torch threads are torch's choice
    (``torch.set_num_threads`` sets them, as ``--threads``)."""
    from .io.manifest import refuse_incomplete
    from .ml.options import resolve
    from .ml.train import train as train_model

    flags = {key: (value, f"{key}={value!r}") for key, value in (options or {}).items()}
    cfg = resolve(recipe, config, (), flags)
    paths = _paths(data)
    refuse_incomplete(paths, allow=allow_incomplete)
    return train_model(paths, out, cfg, progress=progress)


def evaluate(model: str | Path, index: str | Path | None = None, *, cwru: str | Path | None = None,
             channel: str | None = None, records: Sequence[int | str] | None = None,
             stride: int | None = None, runs: str | Path | None = None,
             truth: str | Path | None = None, speed_rpm: float | None = None,
             load_n: float | None = None) -> dict[str, Any]:
    """Evaluate a model file on labelled real records, as ``faultgen evaluate``.

    A RUL model (``faultgen train --task rul``) is scored on the run-to-failure runs of ``runs`` (a folder
    of ``.npz`` runs and/or ``acc_NNNNN.csv`` folders, a run-to-failure index CSV, or simulated lives),
    cut at 0.1..0.9 of each life, or, with ``truth`` (a CSV ``run,actual_rul_s``), at each run's last snapshot:
    :func:`generator.life.evaluate.evaluate_model`; ``speed_rpm`` and ``load_n``: the condition of every run
    (default: each run's own, from its index row, its simulated life or its PRONOSTIA name).

    The records: ``index`` (a record-index CSV, or a :class:`~generator.realdata.index.RecordIndex`) or
    ``cwru`` (a folder of CWRU records; neither: ``$FAULTGEN_CWRU_DIR``, else the per-user data folder),
    ``channel`` (CWRU only: ``"DE"``, ``"FE"`` or ``"BA"``; default each record's own end), ``records``
    (numbers or ranges such as ``"105-108"``).  ``stride``: samples between windows (default: the model's
    window).  Returns the metrics (``window_accuracy``, ``record_accuracy``, ``confusion``, ``records``,
    ``by_speed``, ...), what ``--json`` writes."""
    from .errors import ConfigError
    from .ml.evaluate import evaluate_cwru, evaluate_index
    from .realdata.cwru import check_channel, default_dir

    if runs is not None or truth is not None or speed_rpm is not None or load_n is not None:
        from .life.evaluate import evaluate_model, load_inputs, model_task

        if index is not None or cwru is not None:
            raise ConfigError("evaluate: runs= scores a RUL model; index= and cwru= a fault classifier")
        if runs is None:
            raise ConfigError("evaluate: truth=, speed_rpm= and load_n= need runs=")
        if model_task(model) != "rul":
            raise ConfigError(f"{model}: not a RUL model (`faultgen train --task rul` writes them); runs= needs one")
        return evaluate_model(load_inputs(model, runs, truth, speed_rpm=speed_rpm, load_n=load_n))
    if index is not None and cwru is not None:
        raise ConfigError("evaluate: give the records as index= or cwru=, not both")
    if stride is not None and stride < 1:
        raise refuse("stride", stride, "an integer >= 1")
    if index is not None:
        if channel is not None:
            raise ConfigError("channel selects a CWRU sensor; an index names each record's array itself")
        return evaluate_index(model, index, stride=stride, records=records)
    return evaluate_cwru(model, cwru if cwru is not None else default_dir(),
                         channel=check_channel(channel) if channel else None, stride=stride, records=records)


def adapt(model: str | Path, out: str | Path | None, *, index: str | Path | None = None,
          cwru: str | Path | None = None, method: str | None = None,
          data: str | Path | Sequence[str | Path] | None = None, seed: int = 0,
          progress: bool = True) -> dict[str, Any]:
    """Adapt a model file to unlabelled records of the target machine, as ``faultgen adapt``.

    The target records: ``index`` (a record-index CSV; its labels are never read) or ``cwru`` (a folder of
    CWRU records, their labels dropped; neither: ``$FAULTGEN_CWRU_DIR``, else the per-user data folder).
    ``method``: ``"adabn"``, ``"cbst"`` or ``"coral"`` (default: :data:`generator.ml.options.DEFAULT_ADAPT_METHOD`);
    ``data``: the source corpus for ``coral`` (default: the corpus recorded in the model file); ``seed``:
    dropout, batch order and source windows.  Writes ``out`` (None: nothing) and returns the adapted model
    file's dict (its ``adaptations`` list ends with this one)."""
    from .errors import ConfigError
    from .errors import warn as user_warning
    from .ml.adapt import AdaptConfig, adapt as adapt_model, target_index
    from .ml.options import DEFAULT_ADAPT_METHOD
    from .ml.modelfile import load_checkpoint

    config = AdaptConfig(method=method or DEFAULT_ADAPT_METHOD, seed=seed)
    config.check()
    if data and config.method != "coral":
        raise ConfigError(f"data: only method 'coral' reads source data (method {config.method!r} is source-free)")
    loaded = load_checkpoint(model)  # the model file's faults come before the records'
    if index is None and cwru is None:
        from .realdata.cwru import default_dir

        cwru = str(default_dir())
    target = target_index(index=index, cwru=cwru, warn=user_warning)
    return adapt_model(model, target, config, out=out, data=None if data is None else _paths(data),
                       log=print if progress else (lambda msg: None), loaded=loaded)
