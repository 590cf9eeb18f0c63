"""One task of a sweep: simulate a shard's records and publish the shard (what every backend runs).

The physics is imported lazily, inside the functions that simulate, so that a fresh worker process
limits its threads (:func:`init_worker`) before numba and numpy's BLAS start.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import Config
from ..errors import ConfigError, DiskFullError
from ..io.manifest import shard_name
from ..threads import one_thread_per_process



@dataclass(frozen=True)
class ShardTask:
    out_dir: str
    index: int
    start: int
    stop: int
    configs: tuple[dict[str, Any], ...]  # resolved, seeds included: records start .. stop-1
    config_json: str  # the sweep config's canonical JSON, stored in the shard (its SHA-256 beside it)
    on_error: str  # "fail": stop at the first failed record (shard not published); "skip": leave it out


_WORKER_READY = False
_PROGRESS: Any = None
"""Told of every finished record (simulated or failed) by :func:`run_shard`: a callable in the serial
twin, a shared ``multiprocessing.Value`` counter in forked workers (inherited at fork), else None.
Set by the backends through :func:`set_progress`."""


def set_progress(progress: Any) -> Any:
    """Make ``progress`` (a callable, a ``multiprocessing.Value`` or None) the record counter of this
    process; returns the previous one (to restore)."""
    global _PROGRESS
    previous, _PROGRESS = _PROGRESS, progress
    return previous


def current_progress() -> Any:
    return _PROGRESS


def _record_done() -> None:
    progress = _PROGRESS
    if progress is None:
        return
    if callable(progress):
        progress()
        return
    with progress.get_lock():
        progress.value += 1


def init_worker() -> float:
    """Once per process: one thread per worker (set before numba/BLAS start, where still possible), and
    the numba kernel loaded from its on-disk cache by simulating a tiny record.  Returns seconds spent."""
    global _WORKER_READY
    if _WORKER_READY:
        return 0.0
    t0 = time.perf_counter()
    if "numba" not in sys.modules:
        one_thread_per_process()
    from ..simulator import simulate

    simulate(Config.from_flat({"signal.duration_s": 0.001, "signal.fs_hz": 10000.0, "model.settle_s": 0.0}))
    _WORKER_READY = True
    return time.perf_counter() - t0


class ShardBuffer:
    """A shard's records as they are simulated: their signals copied into one float32 array of the shard's
    size (allocated at the first record), their labels and params columns; the records themselves are not
    kept.  What a worker holds is the shard it writes (``capacity`` x channels x length x 4 bytes) and the
    one record being simulated (:func:`shard_memory_bytes`), not a list of records and a stacked copy."""

    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        self.n = 0
        self._signal = None
        self.labels: list[int] = []
        self.params: dict[str, list] = {}
        self.channels: tuple[str, ...] = ()
        self.fs_hz = 0.0

    def add(self, rec) -> None:
        import numpy as np

        if self._signal is None:
            self._signal = np.empty((self.capacity, *rec.signal.shape), dtype=np.float32)
            self.channels, self.fs_hz = tuple(rec.channels), rec.fs_hz
            self.params = {c: [] for c in rec.params}
        self._signal[self.n] = rec.signal
        self.labels.append(rec.label)
        for c in self.params:
            self.params[c].append(rec.params[c])
        self.n += 1

    @property
    def signal(self):
        """[records, channels, length] float32: the records added (a view, no copy)."""
        return self._signal[:self.n]


def shard_memory_bytes(n_records: int, n_channels: int, length: int) -> int:
    """Bytes of a shard's signals held by :class:`ShardBuffer` while its records are simulated."""
    return int(n_records) * int(n_channels) * int(length) * 4


def failure_reason(exc: BaseException) -> str:
    """One line: the message of a known error, else the exception type and its message."""
    text = " ".join(str(exc).split())
    known = isinstance(exc, ConfigError) or type(exc).__name__ == "SimulationError"
    return text if known else f"{type(exc).__name__}: {text}"


def run_shard(task: ShardTask) -> dict[str, Any]:
    """Simulate the shard's records and publish ``shard-NNNNN.h5`` atomically; returns metadata only.  A task
    of another sweep unit (a shard of lives, :mod:`generator.life.corpus`) runs its own ``run()``."""
    if hasattr(task, "run"):
        return task.run()
    startup_s = init_worker()
    from ..io.atomic import is_disk_full
    from ..io.hashing import file_sha256
    from ..io.records import write_records
    from ..params import CLASSES
    from ..simulator import column_units, simulate

    shard = ShardBuffer(len(task.configs))
    failed = []
    t0 = time.perf_counter()
    for offset, cfg in enumerate(task.configs):
        index = task.start + offset
        try:
            rec = simulate(Config.from_flat(cfg))
        except Exception as exc:  # a record never vanishes silently: it is reported with its reason
            failed.append({"record_index": index, "reason": failure_reason(exc)})
            _record_done()
            if task.on_error == "fail":
                break
            continue
        rec.params["record_index"] = index
        shard.add(rec)
        del rec  # the record's signal lives on in the shard's array only
        _record_done()
    out = {"index": task.index, "record_start": task.start, "record_stop": task.stop, "failed": failed,
           "records": shard.n, "sim_s": time.perf_counter() - t0, "startup_s": startup_s,
           "write_s": 0.0, "published": False, "file": None, "bytes": 0, "sha256": None}
    if failed and task.on_error == "fail":
        return out
    t1 = time.perf_counter()
    if shard.n:
        path = Path(task.out_dir) / shard_name(task.index)
        try:
            write_records(path, shard.signal, shard.labels, CLASSES, shard.channels, shard.fs_hz, shard.params,
                          column_units(), task.config_json,
                          {"shard_index": task.index, "record_start": task.start, "record_stop": task.stop})
        except (OSError, RuntimeError) as exc:  # the temporary file is already gone (atomic_path)
            if is_disk_full(exc):
                raise DiskFullError(f"{task.out_dir}: no space left on device") from None
            raise
        out.update(file=path.name, bytes=path.stat().st_size, sha256=file_sha256(path))
    out.update(published=True, write_s=time.perf_counter() - t1)
    return out
