"""Run-to-failure folders: what they hold and their record index (``faultgen index DIR --runs``).

A run to failure is one bearing's life recorded as short snapshots.  Two layouts are known:

* one ``.npz`` per run (``acc`` [snapshots, channels, samples] in g, ``t_s``, ``fs_hz``), the layout of the
  PRONOSTIA learning set shared with this project (:func:`generator.life.runs.read_npz` reads it);
* the folder of the IEEE PHM 2012 challenge as users download it (P. Nectoux et al., "PRONOSTIA: an
  experimental platform for bearings accelerated degradation tests", IEEE PHM 2012): one ``acc_NNNNN.csv``
  per snapshot, a snapshot every 10 s, sampled at 25.6 kHz (the files state neither).

:func:`index_runs` lists their snapshots, one index row per snapshot (a row of
:mod:`generator.realdata.index` is a record, and a snapshot is the record of a run: one ``acc_NNNNN.csv``
file, or one entry of an ``.npz``'s ``acc``), with the columns :data:`RUN_COLUMNS`: rows can then be selected
by time (a run cut at some age is its rows up to it) and split by run (``group``).
:func:`generator.life.runs.runs_from_index` reads the runs an index lists.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from .checks import check_rate, check_speed
from .index import G, IndexRow, RecordIndex, publish_index

PRONOSTIA_FS_HZ = 25600.0
PRONOSTIA_INTERVAL_S = 10.0
PRONOSTIA_CHANNELS = ("horizontal", "vertical")
CONDITIONS = {1: (1800.0, 4000.0), 2: (1650.0, 4200.0), 3: (1500.0, 5000.0)}
"""PRONOSTIA operating conditions of the PHM 2012 challenge: number -> (shaft speed rpm, radial load N)."""
SPEED_TOLERANCE = 0.05
"""How far ``--speed-rpm`` may lie from the speed of a PRONOSTIA run's condition."""

_RUN_ID = re.compile(r"^Bearing(\d)_(\d+)$")
_ACC_FILE = re.compile(r"^acc_(\d+)\.csv$")


def condition_of(run_id: str) -> tuple[float, float] | None:
    """(speed rpm, radial load N) of a PRONOSTIA run named ``BearingC_N`` (condition C); None for another name."""
    m = _RUN_ID.match(run_id)
    return CONDITIONS.get(int(m.group(1))) if m else None


def acc_files(folder: str | Path) -> list[tuple[int, Path]]:
    """(NNNNN, path) of the ``acc_NNNNN.csv`` files of ``folder``, by number."""
    files = []
    for p in Path(folder).iterdir():
        m = _ACC_FILE.match(p.name)
        if m:
            files.append((int(m.group(1)), p))
    return sorted(files)


def find_runs(directory: str | Path) -> list[Path]:
    """The runs in ``directory``: its ``.npz`` files and its sub-folders holding ``acc_NNNNN.csv`` files,
    sorted by name."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ConfigError(f"{directory}: not a folder of runs")
    found = [p for p in directory.iterdir()
             if (p.suffix == ".npz" and p.is_file()) or (p.is_dir() and acc_files(p))]
    return sorted(found, key=lambda p: p.name)


def npz_arrays(path: str | Path, names: tuple[str, ...] = ("acc", "t_s", "fs_hz", "clock_s", "source")) -> dict:
    """The arrays ``names`` of a run ``.npz`` (those it holds; it must hold ``acc``, ``t_s`` and ``fs_hz``), read
    from the file; a ConfigError naming the file for a missing array or an unreadable file."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("acc", "t_s", "fs_hz") if k not in z.files]
            if missing:
                raise ConfigError(f"{path}: no {', '.join(missing)} array (a run .npz holds acc, t_s and fs_hz)")
            return {k: z[k] for k in names if k in z.files}
    except ConfigError:
        raise
    except (OSError, ValueError, KeyError) as exc:
        raise ConfigError(f"{path}: not a readable run .npz ({type(exc).__name__}: {exc})".splitlines()[0]) from None


def npz_times(path: str | Path) -> tuple[np.ndarray, float]:
    """(``t_s``, ``fs_hz``) of a run ``.npz`` without reading its snapshots."""
    z = npz_arrays(path, ("t_s", "fs_hz"))
    return np.asarray(z["t_s"], dtype=np.float64), float(np.asarray(z["fs_hz"]))


RUN_LABEL = "unknown"
"""The ``label`` of a run-to-failure snapshot: its fault class is not known (the index's label column is required;
a diagnosis reader refuses the class in one line)."""
RUN_COLUMNS = ("run", "unit", "t_s", "snapshot", "load_n")
"""The columns of a run-to-failure index beside the standard ones: the run's id, the unit under test (the
bearing; one run per bearing here, so its run id), the snapshot's time from the start of the run (s), its
number within the run (the challenge's file number - 1 for ``acc_NNNNN.csv``, the index along the first axis
of an ``.npz`` run's ``acc``) and the radial load (N; empty where neither the run's name nor ``load_n`` gives
it).  With ``speed_rpm`` it is the run's operating condition, which a RUL model needs."""


def index_runs(directory: str | Path, fs_hz: float | None = None, speed_rpm: float | None = None,
               bearing: str | None = None, out: str | Path | None = None,
               load_n: float | None = None) -> RecordIndex:
    """The record index of the run-to-failure runs under ``directory``: one row per snapshot (its file, the
    array, the rate, the speed, ``scale`` 9.80665 for samples in g, ``group`` and :data:`RUN_COLUMNS`),
    rows in run order (by name), then time.  ``directory`` is a folder of runs (``.npz`` files in the layout
    of :func:`generator.life.runs.read_npz`, sub-folders of ``acc_NNNNN.csv`` files) or one folder of
    ``acc_NNNNN.csv`` files.  The rate of an ``.npz`` run is its own ``fs_hz`` (``fs_hz`` given and different
    is refused); ``acc_NNNNN.csv`` files state none: ``fs_hz`` or PRONOSTIA's 25.6 kHz.  The speed: a
    PRONOSTIA run's from its name (``BearingC_N``, condition C), else ``speed_rpm``; the load likewise, else
    ``load_n`` (else the column is empty).  ``out``: also write the index there (atomically, paths relative to
    its folder)."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ConfigError(f"{directory}: no such folder")
    for name, value, check in (("--fs-hz", fs_hz, check_rate), ("--speed-rpm", speed_rpm, check_speed)):
        if value is not None:
            check(name, float(value), name="")
    if load_n is not None and not (np.isfinite(float(load_n)) and float(load_n) > 0):
        raise ConfigError(f"--load-n {load_n}: must be a radial load in N > 0")
    if bearing is not None:
        from ..bearing import PRESETS
        from .index import resolve_bearing

        resolve_bearing(bearing, Path.cwd(), where="--bearing")
        bearing = bearing if bearing in PRESETS else os.path.abspath(bearing)
    found = [directory] if acc_files(directory) else find_runs(directory)
    if not found:
        raise ConfigError(f"{directory}: no run-to-failure run (.npz files or folders of acc_NNNNN.csv files)")
    rows = []
    for path in found:
        run_id = path.stem if path.is_file() else path.name
        cond = condition_of(run_id)
        speed = speed_rpm if speed_rpm is not None else (cond[0] if cond else None)
        if speed is None:
            raise ConfigError(f"{path}: no speed (a PRONOSTIA run name BearingC_N gives it; else --speed-rpm)")
        if cond is not None and speed_rpm is not None and abs(cond[0] - speed_rpm) > SPEED_TOLERANCE * cond[0]:
            raise ConfigError(f"{path}: --speed-rpm {speed_rpm:g}, but {run_id} ran at {cond[0]:g} rpm "
                              "(PRONOSTIA's condition of its name)")
        load = load_n if load_n is not None else (cond[1] if cond else None)
        if cond is not None and load_n is not None and abs(cond[1] - load_n) > SPEED_TOLERANCE * cond[1]:
            raise ConfigError(f"{path}: --load-n {load_n:g}, but {run_id} ran under {cond[1]:g} N "
                              "(PRONOSTIA's condition of its name)")
        if path.is_file():
            t_s, own_fs = npz_times(path)
            if fs_hz is not None and abs(own_fs - fs_hz) > 1e-9 * own_fs:
                raise ConfigError(f"{path}: --fs-hz {fs_hz:g}, but the file is sampled at {own_fs:g} Hz (fs_hz)")
            listed = [(path, "acc", k, float(t)) for k, t in enumerate(t_s)]
            rate = own_fs
        else:
            rate = float(fs_hz) if fs_hz is not None else PRONOSTIA_FS_HZ
            listed = [(p, None, n - 1, (n - 1) * PRONOSTIA_INTERVAL_S) for n, p in acc_files(path)]
        check_rate(str(path), rate)
        if np.any(np.diff([t for *_, t in listed]) <= 0):
            raise ConfigError(f"{path}: its snapshot times are not increasing")
        for file, var, k, t in listed:
            rel = Path(os.path.relpath(file, directory)).as_posix()
            rows.append(IndexRow(path=rel, label=RUN_LABEL, fs_hz=rate, speed_rpm=float(speed), variable=var,
                                 scale=G, group=run_id, bearing=bearing,
                                 extra={"run": run_id, "unit": run_id, "t_s": t, "snapshot": k,
                                        "load_n": None if load is None else float(load)},
                                 where=str(directory / rel)))
    index = RecordIndex(rows, directory.resolve(), name=str(directory))
    if out is not None:
        publish_index(index, out)
    return index
