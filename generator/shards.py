"""The HDF5 data contract: write records atomically, read them back, checksum files.

Layout of a file (``schema_version`` 1; documented for users in ``datasets/README.md``):

* root attrs: ``file_type`` = "faultgen-records", ``schema_version``, ``generator_version``, ``fs_hz``,
  ``config_json`` (the resolved config), ``config_sha256``, plus any extra attrs the writer passes;
* ``signal``: float32 ``[n, channels, length]``, attr ``channels`` (JSON list of names), attr ``unit``;
* ``label``: int64 ``[n]``, attr ``classes`` (JSON list of class names);
* ``params/<column>``: one 1-D dataset of length n per per-record parameter, attr ``unit``.

Files are written to a unique temporary name in the target folder and moved into place with
``os.replace``: a reader never sees a half-written file.  Writes are byte-reproducible (no time
stamps, attributes and datasets in a fixed order).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import h5py
import numpy as np

from . import __version__

SCHEMA_VERSION = 1
FILE_TYPE = "faultgen-records"
TMP_PREFIX = ".tmp-"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a unique temporary path beside ``path``; on success move it onto ``path``, else delete it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=TMP_PREFIX + path.name + ".", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; published files get the usual permissions
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _column_array(values: Sequence[Any]) -> np.ndarray:
    if all(isinstance(v, str) for v in values):
        return np.array(values, dtype=object)
    if all(isinstance(v, (bool, np.bool_)) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=np.int64)
    return np.array([np.nan if v is None else v for v in values], dtype=np.float64)


def write_records(path: str | Path, signal: np.ndarray, labels: Sequence[int], classes: Sequence[str],
                  channels: Sequence[str], fs_hz: float, params: Mapping[str, Sequence[Any]],
                  units: Mapping[str, str], config_json: str, config_sha256: str,
                  attrs: Mapping[str, Any] | None = None) -> Path:
    """Write n records to ``path`` atomically.  ``signal`` is [n, channels, length] float32."""
    signal = np.asarray(signal, dtype=np.float32)
    n = signal.shape[0]
    if signal.ndim != 3 or signal.shape[1] != len(channels):
        raise ValueError(f"signal must be [n, {len(channels)}, length], got {signal.shape}")
    if len(labels) != n or any(len(v) != n for v in params.values()):
        raise ValueError("labels and every params column need one value per record")
    path = Path(path)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w", libver=("earliest", "v110"), track_order=False) as f:
            f.attrs["file_type"] = FILE_TYPE
            f.attrs["schema_version"] = SCHEMA_VERSION
            f.attrs["generator_version"] = __version__
            f.attrs["fs_hz"] = float(fs_hz)
            f.attrs["config_json"] = config_json
            f.attrs["config_sha256"] = config_sha256
            for key, value in (attrs or {}).items():
                f.attrs[key] = value
            ds = f.create_dataset("signal", data=signal, track_times=False)
            ds.attrs["channels"] = json.dumps(list(channels))
            ds.attrs["unit"] = "m/s^2"
            ds = f.create_dataset("label", data=np.asarray(labels, dtype=np.int64), track_times=False)
            ds.attrs["classes"] = json.dumps(list(classes))
            grp = f.create_group("params", track_order=False)
            for name in params:
                arr = _column_array(list(params[name]))
                kwargs = {"dtype": h5py.string_dtype()} if arr.dtype == object else {}
                ds = grp.create_dataset(name, data=arr, track_times=False, **kwargs)
                ds.attrs["unit"] = units.get(name, "")
    return path


def read_records(path: str | Path, *, signals: bool = True) -> dict[str, Any]:
    """Read a file back: {"signal", "label", "classes", "channels", "fs_hz", "params", "attrs"}.

    With ``signals=False`` only the metadata is read (cheap for large files).
    """
    with h5py.File(path, "r") as f:
        if f.attrs.get("file_type") != FILE_TYPE:
            raise ValueError(f"{path}: not a faultgen records file")
        out = {
            "attrs": {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()},
            "fs_hz": float(f.attrs["fs_hz"]),
            "channels": json.loads(f["signal"].attrs["channels"]),
            "classes": json.loads(f["label"].attrs["classes"]),
            "label": f["label"][()],
            "shape": f["signal"].shape,
            "params": {},
            "units": {},
        }
        for name, ds in f["params"].items():
            data = ds[()]
            if ds.dtype.kind == "O":
                data = np.array([v.decode() if isinstance(v, bytes) else v for v in data], dtype=object)
            out["params"][name] = data
            out["units"][name] = ds.attrs.get("unit", "")
        if signals:
            out["signal"] = f["signal"][()]
    return out


def file_sha256(path: str | Path, chunk: int = 1 << 20) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()
