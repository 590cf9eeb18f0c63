"""The Python face of faultgen: what ``import generator`` offers (the CLI is a thin layer over the same).

* ``generator.simulate(config=None, overrides=None, **keys)`` -> one :class:`~generator.simulate.Record`;
* ``generator.sweep(config, out=None, overrides=None, **options)`` -> a corpus folder, and its
  :class:`~generator.sweep.run.SweepResult`;
* ``generator.read_records(path)`` -> one record file's signals, labels and parameters;
* ``generator.ml.WindowDataset`` -> windows of a corpus for PyTorch (imports torch when first used).

``generator.simulate`` and ``generator.sweep`` are also the modules of those names (``from
generator.simulate import prepare``, ``from generator.sweep import plan`` keep working): calling the
module runs the function of this file (see :func:`callable_module`).  Keyword overrides name a key with
its first dot written as an underscore (``fault_size_mm=0.3`` is ``fault.size_mm``, ``seed=3`` is
``seed``); ``overrides={"fault.size_mm": 0.3}`` says the same with the registry's own spelling.
"""

from __future__ import annotations

import sys
import types
from pathlib import Path
from typing import Any, Callable, Mapping

from .errors import ConfigError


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
    naming the key, as the CLI reports it.  Returns a :class:`~generator.simulate.Record` (``signal``
    [channels, samples] in m/s^2, ``fs_hz``, ``channels``, ``label``, ``params``, ``config``).
    """
    from . import config as _config
    from .simulate import simulate as simulate_resolved

    return simulate_resolved(_config.build(config, _keyword_overrides(overrides, keys)))


def sweep(config: str | Path | Mapping[str, Any], out: str | Path | None = None,
          overrides: Mapping[str, Any] | None = None, *, jobs: int = 1, backend: str | None = None,
          scheduler: str | None = None, shard_size: int | None = None, overwrite: bool = False,
          on_error: str = "fail", progress: bool = True):
    """Simulate a corpus of HDF5 shards into ``out`` (default ``datasets/<name>/``), as ``faultgen sweep``.

    ``config``: a sweep TOML path or its parsed dict (``{"name": ..., "static": {...}, "sweep": {...}}``);
    ``overrides``: ``{"signal.duration_s": 2, "seed": 1}`` (registry keys go to ``[static]``, top-level
    keys replace their value, as ``--set``).  Rerunning into the same folder resumes.  Returns the
    :class:`~generator.sweep.run.SweepResult`.
    """
    from .sweep.backends import DEFAULT_BACKEND
    from .sweep.run import run_sweep
    from .sweep.spec import load_spec, parse_spec, apply_overrides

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


def callable_module(module_name: str, function: Callable) -> None:
    """Make the module ``module_name`` callable as ``function`` (module classes may be replaced:
    https://docs.python.org/3/reference/datamodel.html#customizing-module-attribute-access), so that
    ``generator.simulate(...)`` calls the public function while ``generator.simulate`` stays a module."""
    module = sys.modules[module_name]

    class CallableModule(types.ModuleType):
        def __call__(self, *args, **kwargs):
            return function(*args, **kwargs)

    CallableModule.__call__.__doc__ = function.__doc__
    module.__class__ = CallableModule
