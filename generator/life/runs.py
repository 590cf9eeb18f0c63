"""Run-to-failure records: one bearing's life as a sequence of short vibration snapshots.

A :class:`Run` is what every reader returns and what the metrics, the likeness figures and the
benchmarks consume: the run's id, the time of each snapshot from the start of the run, the snapshots
``[snapshots, channels, samples]`` in g, the sample rate and the channel names.  Two layouts are read:

* one ``.npz`` per run (``acc`` [snapshots, channels, samples] in g, ``t_s``, ``fs_hz``; optional
  ``clock_s`` and ``source``), the layout of the PRONOSTIA learning set shared with this project;
* the folder of the IEEE PHM 2012 challenge as users download it (Nectoux et al., "PRONOSTIA: an
  experimental platform for bearings accelerated degradation tests", IEEE PHM 2012): one
  ``acc_NNNNN.csv`` per snapshot, 2560 rows of ``hour, minute, second, microsecond, horizontal g,
  vertical g`` (``,`` or ``;`` separated), a snapshot every 10 s.  The snapshot's time is the
  challenge's clock, ``(NNNNN - 1) x interval_s``; the time of day written in the rows is kept as
  ``clock_s`` (it is not monotonic in every run).

The CSV files are plain numeric tables, read with :func:`numpy.loadtxt` (a dedicated reader library
would add a dependency for two lines of parsing).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..realdata.runfolders import (CONDITIONS, PRONOSTIA_CHANNELS, PRONOSTIA_FS_HZ, PRONOSTIA_INTERVAL_S,  # noqa: F401
                                   acc_files, condition_of, find_runs, npz_arrays)

ENV_DIR = "FAULTGEN_PRONOSTIA_DIR"


@dataclass(frozen=True, eq=False)  # arrays inside: compared by identity
class Run:
    """One run to failure.  ``acc``: float32 [snapshots, channels, samples] in ``unit``; ``t_s``: each
    snapshot's start from the start of the run (s, increasing); ``fs_hz``: the sample rate."""

    run_id: str
    t_s: np.ndarray
    acc: np.ndarray
    fs_hz: float
    channels: tuple[str, ...]
    unit: str = "g"
    source: str = ""
    clock_s: np.ndarray | None = field(default=None, repr=False)
    speed_rpm: float | None = None
    load_n: float | None = None

    @property
    def n_snapshots(self) -> int:
        return int(self.acc.shape[0])

    @property
    def interval_s(self) -> float:
        """The (median) time between snapshots."""
        return float(np.median(np.diff(self.t_s))) if self.n_snapshots > 1 else float("nan")

    @property
    def life_s(self) -> float:
        """The run's life: from its start to the end of its last interval, ``t_s[-1] + interval_s`` (the
        run was stopped there, when the failure criterion was met; PRONOSTIA's tables give n x 10 s)."""
        return float(self.t_s[-1] + self.interval_s)

    @property
    def condition(self) -> tuple[float, float] | None:
        """(speed rpm, radial load N): the run's own ``speed_rpm`` and ``load_n`` (given by a record index, a
        simulated life or the caller), each else that of a PRONOSTIA run named ``BearingC_N``; None while
        either is unknown."""
        named = condition_of(self.run_id) or (None, None)
        speed = self.speed_rpm if self.speed_rpm is not None else named[0]
        load = self.load_n if self.load_n is not None else named[1]
        return None if speed is None or load is None else (float(speed), float(load))

    def rul_s(self) -> np.ndarray:
        """The remaining useful life at each snapshot, ``life_s - t_s``."""
        return self.life_s - self.t_s

    def normalised_life(self) -> np.ndarray:
        """Each snapshot's time as a fraction of the life, in [0, 1)."""
        return self.t_s / self.life_s


def _check(run: Run, where: str) -> Run:
    acc, t = run.acc, run.t_s
    if acc.ndim != 3 or acc.shape[0] < 1 or acc.shape[2] < 2:
        raise ConfigError(f"{where}: acc must be [snapshots, channels, samples], got shape {acc.shape}")
    if t.shape != (acc.shape[0],):
        raise ConfigError(f"{where}: t_s has {t.size} times for {acc.shape[0]} snapshots")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise ConfigError(f"{where}: t_s is not increasing")
    if not (np.isfinite(run.fs_hz) and run.fs_hz > 0):
        raise ConfigError(f"{where}: fs_hz = {run.fs_hz} is not a positive rate")
    if len(run.channels) != acc.shape[1]:
        raise ConfigError(f"{where}: {len(run.channels)} channel names for {acc.shape[1]} channels")
    return run


def read_npz(path: str | Path, channels: tuple[str, ...] | None = None) -> Run:
    """A run from one ``.npz`` file (``acc``, ``t_s``, ``fs_hz``; optional ``clock_s``, ``source``).  The
    run id is the file's stem; channels are PRONOSTIA's (horizontal, vertical) where there are two."""
    path = Path(path)
    z = npz_arrays(path)
    acc = np.asarray(z["acc"], dtype=np.float32)
    t_s = np.asarray(z["t_s"], dtype=np.float64)
    fs_hz = float(np.asarray(z["fs_hz"]))
    clock = np.asarray(z["clock_s"], dtype=np.float64) if "clock_s" in z else None
    source = str(z["source"]) if "source" in z else ""
    if channels is None:
        channels = PRONOSTIA_CHANNELS if acc.ndim == 3 and acc.shape[1] == 2 else \
            tuple(f"ch{i}" for i in range(acc.shape[1] if acc.ndim == 3 else 0))
    return _check(Run(path.stem, t_s, acc, fs_hz, tuple(channels), "g", source, clock), str(path))


def _read_acc_csv(path: Path) -> np.ndarray:
    """float64 [rows, 6] of one ``acc_NNNNN.csv`` (``,`` or ``;`` separated)."""
    try:
        with open(path, encoding="utf-8") as f:
            first = f.readline()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not a readable text file ({type(exc).__name__})") from None
    delim = ";" if ";" in first else ","
    try:
        table = np.loadtxt(path, delimiter=delim, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise ConfigError(f"{path}: not a table of numbers ({exc})".splitlines()[0]) from None
    if table.shape[1] != 6:
        raise ConfigError(f"{path}: {table.shape[1]} columns, expected 6 (hour, minute, second, microsecond, "
                          "horizontal g, vertical g)")
    return table


def read_acc_folder(folder: str | Path, interval_s: float = PRONOSTIA_INTERVAL_S,
                    fs_hz: float = PRONOSTIA_FS_HZ) -> Run:
    """A run from a folder of ``acc_NNNNN.csv`` files as the PHM 2012 challenge distributes them.  The
    snapshot times are ``(NNNNN - 1) x interval_s``; every file must hold the same number of rows."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ConfigError(f"{folder}: not a folder")
    files = acc_files(folder)
    if not files:
        raise ConfigError(f"{folder}: no acc_NNNNN.csv file")
    snapshots, clock = [], []
    for number, path in files:
        table = _read_acc_csv(path)
        if snapshots and table.shape[0] != snapshots[0].shape[1]:
            raise ConfigError(f"{path}: {table.shape[0]} rows, the first file has {snapshots[0].shape[1]}")
        snapshots.append(table[:, 4:6].T)
        h, mi, s, us = table[0, :4]
        clock.append(3600 * h + 60 * mi + s + 1e-6 * us)
    acc = np.stack(snapshots).astype(np.float32)
    t_s = (np.array([n for n, _ in files], dtype=np.float64) - 1.0) * float(interval_s)
    clock_s = np.asarray(clock) - clock[0]
    return _check(Run(folder.name, t_s, acc, float(fs_hz), PRONOSTIA_CHANNELS, "g", "acc_csv", clock_s), str(folder))


def read_run(path: str | Path) -> Run:
    """A run from a ``.npz`` file or a folder of ``acc_NNNNN.csv`` files."""
    path = Path(path)
    if path.is_dir():
        return read_acc_folder(path)
    if path.suffix == ".npz":
        return read_npz(path)
    if not path.exists():
        raise ConfigError(f"{path}: no such file or folder")
    raise ConfigError(f"{path}: not a run (a .npz file or a folder of acc_NNNNN.csv files)")


def read_runs(directory: str | Path) -> list[Run]:
    """Every run of ``directory`` (see :func:`find_runs`); an empty folder is an error."""
    paths = find_runs(directory)
    if not paths:
        raise ConfigError(f"{directory}: no run (.npz file or folder of acc_NNNNN.csv files)")
    return [read_run(p) for p in paths]


def default_dir() -> Path | None:
    """``$FAULTGEN_PRONOSTIA_DIR`` if set, else None (the caller names its folder)."""
    env = os.environ.get(ENV_DIR)
    return Path(env) if env else None


def runs_from_index(index) -> list[Run]:
    """The runs a run-to-failure record index lists (:func:`generator.realdata.folder.index_runs`: a
    :class:`~generator.realdata.index.RecordIndex` or its CSV file): the rows of each ``run``, in time
    order, each snapshot read from its file (an ``acc_NNNNN.csv``, or snapshot ``snapshot`` of an ``.npz``
    run's ``acc``), in g (``scale`` / 9.80665 applied).  Only the rows listed are read: an index cut at some
    time gives runs cut there.  Each run carries its rows' ``speed_rpm`` and, where the index has the column,
    ``load_n`` (its operating condition; one value per run).  Runs in the order of their first row."""
    from ..realdata.index import RecordIndex, read_index

    idx = index if isinstance(index, RecordIndex) else read_index(index)
    if not idx.rows:
        raise ConfigError(f"{idx.name}: no rows")
    missing = [c for c in ("run", "t_s") if c not in idx.rows[0].extra]
    if missing:
        raise ConfigError(f"{idx.name}: no {missing[0]!r} column (an index of run-to-failure snapshots: "
                          "faultgen index DIR --runs)")
    by_run: dict[str, list] = {}
    for row in idx.rows:
        by_run.setdefault(str(row.extra["run"]), []).append(row)
    cache: dict[Path, np.ndarray] = {}
    out = []
    for run_id, rows in by_run.items():
        rows = sorted(rows, key=lambda r: float(r.extra["t_s"]))
        rates = {r.fs_hz for r in rows}
        if len(rates) > 1:
            raise ConfigError(f"{idx.name}: run {run_id} lists rows of {len(rates)} sample rates")
        snaps = []
        for r in rows:
            x = _index_snapshot(r, r.file(idx.base), cache)
            if snaps and x.shape != snaps[0].shape:
                raise ConfigError(f"{r.where}: a snapshot of shape {x.shape}, the run's first {snaps[0].shape}")
            snaps.append(x * np.float32(r.scale / 9.80665))
        cache.clear()
        acc = np.stack(snaps).astype(np.float32)
        channels = PRONOSTIA_CHANNELS if acc.shape[1] == 2 else tuple(f"ch{i}" for i in range(acc.shape[1]))
        t_s = np.array([float(r.extra["t_s"]) for r in rows])
        speed, load = (_one_value(idx.name, run_id, name, values) for name, values in (
            ("speed_rpm", [r.speed_rpm for r in rows]), ("load_n", [r.extra.get("load_n") for r in rows])))
        out.append(_check(Run(run_id, t_s, acc, float(rows[0].fs_hz), channels, "g", "index", speed_rpm=speed,
                              load_n=load), f"{idx.name} run {run_id}"))
    return out


def _one_value(where: str, run_id: str, column: str, values: list) -> float | None:
    """The one value of ``column`` in a run's index rows (None: empty in every row); a ConfigError when they
    differ, or when one is not a positive number."""
    given = {v for v in values if v is not None and v != ""}
    if not given:
        return None
    if len(given) > 1:
        raise ConfigError(f"{where}: run {run_id} lists {len(given)} values of {column} "
                          f"({', '.join(str(v) for v in sorted(given, key=str)[:3])}); a run has one condition")
    value = given.pop()
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = float("nan")
    if not (np.isfinite(x) and x > 0):
        raise ConfigError(f"{where}: run {run_id}: {column} {value!r} is not a positive number")
    return x


def _index_snapshot(row, file: Path, cache: dict) -> np.ndarray:
    """float32 [channels, samples] of one row of a run-to-failure index."""
    if file.suffix == ".npz":
        if file not in cache:
            cache.clear()  # one run's file at a time
            name = row.variable or "acc"
            z = npz_arrays(file, (name,))
            if name not in z:
                raise ConfigError(f"{row.where}: no array {name!r} in {file}")
            cache[file] = np.asarray(z[name], dtype=np.float32)
        acc = cache[file]
        k = row.extra.get("snapshot")
        if not isinstance(k, int) or not 0 <= k < acc.shape[0]:
            raise ConfigError(f"{row.where}: snapshot {k!r} is not one of the file's 0..{acc.shape[0] - 1}")
        return acc[k]
    if not file.is_file():
        raise ConfigError(f"{row.where}: no such file {file}")
    return _read_acc_csv(file)[:, 4:6].T.astype(np.float32)
