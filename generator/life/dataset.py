"""Torch Datasets of bearing lives: windows with their remaining useful life, and sequences of snapshots.

Two map-style datasets over the same sources:

* :class:`LifeWindows`: windows of ``window`` samples cut from every snapshot (starts ``0, stride, 2 stride
  ...``, no partial window; default one window, the whole snapshot); sample ``i`` is
  ``{"x": float32 [channels, window], "y": RUL (s) of its snapshot, "t_s", "stage", "trajectory",
  "snapshot", "start", "index"}``;
* :class:`LifeSequences`: the last ``length`` snapshots of a trajectory up to snapshot k, for every k of
  every trajectory with ``length - 1`` snapshots before it (``step`` > 1: every step-th, counted back from
  the last snapshot, so the failed one is always an end); sample ``i`` is ``{"x": float32 [length,
  channels, samples], "y": the RUL at snapshot k, "t_s", "stage", "trajectory" (at k), "snapshot" (k),
  "index"}``.

Sources (:func:`sources`): a lives corpus folder (``faultgen life simulate --out DIR``: each shard checked
against the manifest's size and sha256 at construction, :func:`generator.life.corpus.open_lives`, and its
identity pinned, so a shard replaced later is refused in one line), a lives file, real runs
(:class:`generator.life.runs.Run` objects, a ``.npz`` run, a folder of runs, a record index of
run-to-failure snapshots: :func:`generator.life.runs.runs_from_index`) or a list of any of these.  ``stage``
is -1 for a real run (unknown), ``trajectory`` the life's index for simulated lives and the run's position
for real ones (``trajectory_names`` gives the run ids).

Deterministic: a sample depends on its index only (no random draws; shuffling is the DataLoader's).
Nothing is opened at construction but the labels; each process opens its own h5py handle at its first read
and notices a fork, so ``DataLoader(num_workers=2)`` works under fork and spawn.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from ..errors import ConfigError
from ..validation import refuse
from .runs import Run

COLUMNS = ("trajectory", "t_s", "rul_s", "stage")
_INHERITED: list[Any] = []  # handles opened before a fork: kept alive in the child, never used or closed


class LivesFileSource:
    """The snapshots of one lives file (:func:`generator.life.trajectory.write_lives`): labels read at once,
    signals per process on demand; ``snapshot``: the corpus as opened (each handle checked against it)."""

    def __init__(self, path: str | Path, snapshot=None):
        from .trajectory import read_lives

        self.path = Path(path)
        self.snapshot = snapshot
        self._check()
        data = read_lives(self.path, signals=False)
        self._check()  # the labels came from the pinned file
        self.labels = {k: np.asarray(data["labels"][k]) for k in COLUMNS}
        self.fs_hz = float(data["fs_hz"])
        self.channels = ("horizontal", "vertical")
        self.names = {int(t): f"life{int(t):05d}" for t in np.unique(self.labels["trajectory"])}
        self._pid: int | None = None
        self._h5 = None

    def __getstate__(self):
        return dict(self.__dict__, _pid=None, _h5=None)

    def _check(self) -> None:
        if self.snapshot is not None:
            self.snapshot.check(self.path)

    def _signal(self):
        import h5py

        if self._pid != os.getpid():
            if self._h5 is not None:  # the parent's handle, inherited at a fork: never used here
                _INHERITED.append(self._h5)
            self._check()
            try:
                self._h5, self._pid = h5py.File(self.path, "r"), os.getpid()
            except OSError as exc:
                raise ConfigError(f"{self.path}: not a readable HDF5 file ({exc})".splitlines()[0]) from None
            self._check()
        try:
            return self._h5["signal"]
        except (OSError, KeyError) as exc:
            from .trajectory import damaged

            raise damaged(self.path, "signal", exc) from None

    @property
    def length(self) -> int:
        return int(self._signal().shape[2])

    def read(self, rows: np.ndarray) -> np.ndarray:
        """float32 [len(rows), channels, samples] of the snapshots ``rows`` (any order, repeats allowed)."""
        rows = np.asarray(rows, dtype=np.int64)
        uniq, inverse = np.unique(rows, return_inverse=True)
        signal = self._signal()
        try:
            block = signal[uniq.tolist()] if uniq.size else np.zeros((0, 2, self.length), np.float32)
        except OSError as exc:  # a damaged chunk: one line naming the file and the snapshots
            from .trajectory import damaged

            raise damaged(self.path, f"signal rows {uniq[0]}..{uniq[-1]}", exc) from None
        return np.asarray(block, dtype=np.float32)[inverse]

    def close(self) -> None:
        if self._h5 is not None and self._pid == os.getpid():
            self._h5.close()
        self._h5, self._pid = None, None


class RunsSource:
    """Real (or any) runs held in memory, one trajectory per run (numbered from ``first``)."""

    def __init__(self, runs: Sequence[Run], first: int = 0):
        if not runs:
            raise ConfigError("no run to read")
        shapes = {(r.acc.shape[1], r.acc.shape[2], float(r.fs_hz)) for r in runs}
        if len(shapes) > 1:
            raise ConfigError(f"runs of different shapes or rates ({', '.join(str(s) for s in sorted(shapes))}): "
                              "a dataset's samples need one")
        self.runs = list(runs)
        self.fs_hz = float(runs[0].fs_hz)
        self.channels = tuple(runs[0].channels)
        self.length = int(runs[0].acc.shape[2])
        n = [r.n_snapshots for r in runs]
        self.labels = {"trajectory": np.repeat(np.arange(first, first + len(runs)), n),
                       "t_s": np.concatenate([r.t_s for r in runs]),
                       "rul_s": np.concatenate([r.rul_s() for r in runs]),
                       "stage": np.full(sum(n), -1, dtype=np.int8)}
        self.names = {first + i: r.run_id for i, r in enumerate(runs)}
        self._offsets = np.r_[0, np.cumsum(n)]

    def read(self, rows: np.ndarray) -> np.ndarray:
        rows = np.asarray(rows, dtype=np.int64)
        run = np.searchsorted(self._offsets, rows, side="right") - 1
        out = np.empty((rows.size, len(self.channels), self.length), dtype=np.float32)
        for i, (r, row) in enumerate(zip(run.tolist(), rows.tolist())):
            out[i] = self.runs[r].acc[row - self._offsets[r]]
        return out

    def close(self) -> None:
        pass


def _is_lives_folder(path: Path) -> bool:
    from ..io.manifest import MANIFEST

    return (path / MANIFEST).is_file() or any(path.glob("*.h5"))


def sources(data) -> list:
    """The sources of ``data``: a path (a lives corpus folder, a lives ``.h5`` file, a ``.npz`` run, a folder
    of runs or of ``acc_NNNNN.csv`` files, a record index ``.csv`` of run-to-failure snapshots), a
    :class:`Run`, or a list of these (module docstring)."""
    from . import runs as life_runs
    from .corpus import open_lives

    items = [data] if isinstance(data, (str, Path, Run)) else list(data)
    if not items:
        raise ConfigError("no lives or runs to read")
    out: list = []
    pending_runs: list[Run] = []

    def flush():
        if pending_runs:
            out.append(RunsSource(list(pending_runs), first=_next_trajectory(out)))
            pending_runs.clear()

    for item in items:
        if isinstance(item, Run):
            pending_runs.append(item)
            continue
        path = Path(item)
        if path.is_dir() and _is_lives_folder(path):
            flush()
            snap = open_lives(path)
            out.extend(LivesFileSource(f, snap) for f in snap.files)
        elif path.is_file() and path.suffix.lower() in (".h5", ".hdf5"):
            from ..io.snapshot import open_corpus

            flush()
            snap = open_corpus(path)
            out.append(LivesFileSource(path, snap))
        elif path.is_file() and path.suffix.lower() == ".csv":
            pending_runs.extend(life_runs.runs_from_index(path))
        elif path.is_dir() and not any(life_runs.find_runs(path)):
            pending_runs.append(life_runs.read_run(path))  # a folder of acc_NNNNN.csv files
        elif path.is_dir():
            pending_runs.extend(life_runs.read_runs(path))
        else:
            pending_runs.append(life_runs.read_run(path))
    flush()
    return out


def _next_trajectory(srcs) -> int:
    return max((int(s.labels["trajectory"].max()) + 1 for s in srcs if s.labels["trajectory"].size), default=0)


class _LifeData(Dataset):
    """What both datasets share: the sources, their labels side by side, the channels asked for."""

    def __init__(self, data, channels: Sequence[str] | None, transform: Callable | None):
        self.sources = sources(data)
        fs = {s.fs_hz for s in self.sources}
        if len(fs) > 1:
            raise ConfigError(f"lives or runs sampled at different rates ({', '.join(f'{f:g}' for f in sorted(fs))} "
                              "Hz): a dataset's samples need one")
        self.fs_hz = fs.pop()
        names = self.sources[0].channels
        self.channels = tuple(channels) if channels is not None else tuple(names)
        unknown = [c for c in self.channels if c not in names]
        if unknown:
            raise ConfigError(f"channel {unknown[0]!r}: not one of {', '.join(names)}")
        self._chan = [names.index(c) for c in self.channels]
        self.transform = transform
        self.labels = {k: np.concatenate([s.labels[k] for s in self.sources]) for k in COLUMNS}
        self._src = np.repeat(np.arange(len(self.sources)), [s.labels["t_s"].size for s in self.sources])
        self._first = np.r_[0, np.cumsum([s.labels["t_s"].size for s in self.sources])][:-1]
        self.trajectory_names = {k: v for s in self.sources for k, v in s.names.items()}
        if len(self.trajectory_names) != sum(len(s.names) for s in self.sources):
            raise ConfigError("a trajectory appears in two sources (the same life in two files?)")

    @property
    def samples_per_snapshot(self) -> int:
        return int(self.sources[0].length)

    def _read(self, rows: np.ndarray) -> np.ndarray:
        """float32 [len(rows), channels asked for, samples] of the global snapshot rows ``rows``."""
        rows = np.asarray(rows, dtype=np.int64)
        out = np.empty((rows.size, len(self._chan), self.samples_per_snapshot), dtype=np.float32)
        src = self._src[rows]
        for s in np.unique(src).tolist():
            m = src == s
            out[m] = self.sources[s].read(rows[m] - self._first[s])[:, self._chan]
        return out

    def _meta(self, row: int) -> dict[str, Any]:
        return {"y": torch.tensor(float(self.labels["rul_s"][row]), dtype=torch.float32),
                "t_s": torch.tensor(float(self.labels["t_s"][row]), dtype=torch.float64),
                "stage": torch.tensor(int(self.labels["stage"][row]), dtype=torch.int64),
                "trajectory": torch.tensor(int(self.labels["trajectory"][row]), dtype=torch.int64)}

    def _index(self, index) -> int:
        i = int(index)
        if not -len(self) <= i < len(self):
            raise IndexError(f"index {i} out of range for {len(self)} samples")
        return i % len(self)

    def close(self) -> None:
        for s in self.sources:
            s.close()


class LifeWindows(_LifeData):
    """Windows of every snapshot with their snapshot's RUL, time, health stage and trajectory (module
    docstring).  ``window``: samples (default the snapshot's length); ``stride``: samples between starts
    (default ``window``); ``channels``: names to keep (default all); ``transform(x)``: applied to each
    window's float32 [channels, window] array."""

    def __init__(self, data, window: int | None = None, stride: int | None = None,
                 channels: Sequence[str] | None = None, transform: Callable | None = None):
        super().__init__(data, channels, transform)
        n = self.samples_per_snapshot
        self.window = int(window) if window is not None else n
        self.stride = int(stride) if stride is not None else self.window
        if not 1 <= self.window <= n:
            raise ConfigError(f"window {self.window}: must be 1 to the snapshot's {n} samples")
        if self.stride < 1:
            raise refuse("stride", self.stride, "an integer >= 1")
        self.windows_per_snapshot = 1 + (n - self.window) // self.stride

    def __len__(self) -> int:
        return int(self.labels["t_s"].size * self.windows_per_snapshot)

    def locate(self, index: int) -> tuple[int, int]:
        """(snapshot row, start sample) of window ``index``."""
        row, k = divmod(self._index(index), self.windows_per_snapshot)
        return row, k * self.stride

    def __getitem__(self, index) -> dict[str, Any]:
        i = self._index(index)
        row, start = self.locate(i)
        x = self._read(np.array([row]))[0, :, start:start + self.window]
        if self.transform is not None:
            x = np.asarray(self.transform(x), dtype=np.float32)
        return {"x": torch.from_numpy(np.ascontiguousarray(x)), **self._meta(row),
                "snapshot": torch.tensor(row, dtype=torch.int64), "start": torch.tensor(start, dtype=torch.int64),
                "index": torch.tensor(i, dtype=torch.int64)}


class LifeSequences(_LifeData):
    """The last ``length`` snapshots of a trajectory up to each end snapshot, with the RUL at the end
    (module docstring).  ``step``: ends every ``step`` snapshots, counted back from each trajectory's
    last; ``transform(x)``: applied to the float32 [length, channels, samples] array."""

    def __init__(self, data, length: int, step: int = 1, channels: Sequence[str] | None = None,
                 transform: Callable | None = None):
        super().__init__(data, channels, transform)
        self.length, self.step = int(length), int(step)
        if self.length < 1:
            raise refuse("length", self.length, "an integer >= 1")
        if self.step < 1:
            raise refuse("step", self.step, "an integer >= 1")
        traj = self.labels["trajectory"]
        starts = np.flatnonzero(np.r_[True, traj[1:] != traj[:-1]])
        ends = np.r_[starts[1:], traj.size]
        if len(np.unique(traj)) != starts.size:
            raise ConfigError("a trajectory's snapshots are not together in its source")
        if any(np.any(np.diff(self.labels["t_s"][s:e]) <= 0) for s, e in zip(starts, ends)):
            raise ConfigError("a trajectory's snapshots are not in time order")
        last = [np.arange(e - 1, s + self.length - 2, -self.step)[::-1] for s, e in zip(starts, ends)]
        self.ends = np.concatenate(last).astype(np.int64) if last else np.zeros(0, np.int64)
        if not self.ends.size:
            raise ConfigError(f"length {self.length}: longer than every trajectory "
                              f"(the longest has {int(np.max(ends - starts))} snapshots)")

    def __len__(self) -> int:
        return int(self.ends.size)

    def __getitem__(self, index) -> dict[str, Any]:
        i = self._index(index)
        end = int(self.ends[i])
        x = self._read(np.arange(end - self.length + 1, end + 1))
        if self.transform is not None:
            x = np.asarray(self.transform(x), dtype=np.float32)
        return {"x": torch.from_numpy(np.ascontiguousarray(x)), **self._meta(end),
                "snapshot": torch.tensor(end, dtype=torch.int64), "index": torch.tensor(i, dtype=torch.int64)}


__all__ = ["COLUMNS", "LifeSequences", "LifeWindows", "LivesFileSource", "RunsSource", "sources"]
