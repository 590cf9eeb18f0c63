"""A corpus of simulated lives: a folder of shards of whole lives and a ``manifest.json``, as a sweep writes.

``faultgen life simulate CONFIG --out DIR --lives N [--first I] [--lives-per-shard K] [--jobs J]
[--resume | --overwrite]`` plans lives ``I .. I+N-1`` in shards of ``K`` consecutive lives
(``shard-00000.h5`` ...).  A shard is a file of :func:`generator.life.trajectory.write_lives` (every snapshot
of its lives: the signal in g and the columns trajectory, t_s, rul_s, life_s, stage, spall_mm, depth_mm ...),
so each reader of a lives file reads a shard.  The machinery is the diagnosis sweep's, not a second one:

* each shard is one task of :func:`generator.corpus.backends.workers` (serial, forked, loky or Dask workers),
  which simulates its lives and publishes the shard atomically and durably (:mod:`generator.io.atomic`:
  a temporary name, ``fsync``, ``os.replace``, the folder ``fsync``-ed);
* the driver lists every finished shard (file, life range, lives, bytes, sha256) in the manifest
  (:class:`generator.io.manifest.ManifestLedger`), rewritten atomically after each shard and a last time with
  ``"complete": true``; the manifest's ``config`` holds the lives config and the plan (first life, lives,
  lives per shard), ``config_sha256`` their canonical hash;
* a folder is written by one process at a time (a flock), is refused when it holds another config, and is
  resumed (``--resume``) by simulating only the shards its manifest does not list with their bytes;
  an interrupted run (Ctrl-C, SIGTERM: the driver lists or deletes what its workers published) or a killed
  one resumes into the same bytes as an uninterrupted run, whatever ``--jobs``.

Lives depend on ``(seed, index)`` alone (:func:`generator.life.trajectory.simulate_life`), a shard on its
lives, the manifest on the shards: no timing, host or worker count is written anywhere.

:func:`corpus_files` lists a corpus's shard files, each checked against the manifest's size and sha256
(:func:`generator.io.snapshot.open_corpus`); :func:`data_files` expands folders among lives paths into
them (what ``faultgen train --task rul --data DIR`` reads).
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ConfigError, DiskFullError
from ..io import manifest
from ..io.atomic import is_disk_full, remove_empty
from ..io.hashing import canonical_json, canonical_sha256, file_sha256
from ..validation import refuse
from .trajectory import LifeSpec

KIND = "lives"
"""``config["kind"]`` of a lives corpus's manifest (a diagnosis corpus's config has none)."""
DEFAULT_LIVES_PER_SHARD = 8


@dataclass(frozen=True)
class LifeShardTask:
    """One shard: lives ``start .. stop-1`` of ``spec``, published as ``out_dir/shard-NNNNN.h5``."""

    out_dir: str
    index: int
    start: int
    stop: int
    spec: LifeSpec

    def run(self) -> dict[str, Any]:
        """Simulate the lives and publish the shard; the metadata :meth:`ManifestLedger.add` takes (and the
        timings :func:`generator.corpus.task.run_shard` returns).  A life that fails (its simulation raised)
        leaves the shard unpublished, with the life's index and the reason."""
        import time

        from ..corpus import task as _task
        from .trajectory import simulate_life, write_lives

        startup_s = _task.init_worker()
        lives, failed = [], []
        t0 = time.perf_counter()
        for i in range(self.start, self.stop):
            try:
                lives.append(simulate_life(self.spec, i))
            except Exception as exc:  # never silent: listed in the manifest with its reason
                failed.append({"record_index": i, "reason": _task.failure_reason(exc)})
                break
            finally:
                _task._record_done()
        out = {"index": self.index, "record_start": self.start, "record_stop": self.stop, "failed": failed,
               "records": len(lives), "sim_s": time.perf_counter() - t0, "startup_s": startup_s, "write_s": 0.0,
               "published": False, "file": None, "bytes": 0, "sha256": None}
        if failed:
            return out
        path = Path(self.out_dir) / manifest.shard_name(self.index)
        t1 = time.perf_counter()
        try:
            write_lives(path, self.spec, lives=lives)
        except (OSError, RuntimeError) as exc:  # the temporary file is gone already (atomic_path)
            if is_disk_full(exc):
                raise DiskFullError(f"{self.out_dir}: no space left on device") from None
            raise
        out.update(published=True, file=path.name, bytes=path.stat().st_size, sha256=file_sha256(path),
                   write_s=time.perf_counter() - t1)
        return out


def corpus_config(spec: LifeSpec, lives: int, first: int, lives_per_shard: int) -> dict[str, Any]:
    """What the manifest's ``config`` holds (and ``config_sha256`` hashes): the lives config and the plan."""
    import json

    return {"kind": KIND, "spec": json.loads(spec.to_json()),
            "plan": {"first": int(first), "lives": int(lives), "lives_per_shard": int(lives_per_shard)}}


def shard_ranges(first: int, lives: int, lives_per_shard: int) -> list[tuple[int, int]]:
    """(first life, end) of each shard: ``lives_per_shard`` consecutive lives, the last shard the rest."""
    return [(s, min(s + lives_per_shard, first + lives)) for s in range(first, first + lives, lives_per_shard)]


def _acquisition(spec: LifeSpec) -> tuple[float, int]:
    """(fs_hz, samples per snapshot) of ``spec``'s records, from its first snapshot's config: the simulator
    checks every static key and value here, so that a bad key is refused before anything is written."""
    from ..config import build
    from . import degradation as dg
    from .trajectory import snapshot_overrides

    speed, load = spec.conditions[0]
    cfg = build(None, snapshot_overrides(spec, dg.state_of(spec.degradation, 0.0), speed, load, 0))
    fs = float(cfg.signal.fs_hz)
    return fs, int(round(cfg.signal.duration_s * fs))


@dataclass
class CorpusResult:
    out_dir: Path
    lives_planned: int
    lives: int  # listed in the manifest, by this run and earlier ones
    shards_planned: int
    shards_done: int
    shards_this_run: int = 0
    resumed_from: int = 0
    failed: tuple = ()
    complete: bool = False


def _refuse_existing(out: Path, doc: dict | None, sha: str, resume: bool) -> None:
    """Without ``--resume`` a folder holding a lives corpus of this config is not continued silently."""
    if doc is None or resume or doc.get("config_sha256") != sha:
        return  # a folder of another config: generator.corpus.run's check says so
    done = len(doc["shards"]) + len(doc.get("empty_shards", []))
    state = "complete" if doc.get("complete") else f"{done} of {doc.get('shards_planned')} shards"
    raise ConfigError(f"{out} holds this lives corpus already ({state}); --resume to finish or check it, "
                      "--overwrite to simulate it again, or choose another --out")


def simulate_corpus(spec: LifeSpec, out_dir: str | Path, lives: int, *, first: int = 0,
                    lives_per_shard: int = DEFAULT_LIVES_PER_SHARD, jobs: int = 1, resume: bool = False,
                    overwrite: bool = False, backend: str | None = None, progress: bool = False) -> CorpusResult:
    """Simulate lives ``first .. first+lives-1`` of ``spec`` into the corpus folder ``out_dir`` (module
    docstring); with ``resume`` only the shards its manifest does not list.  Every refusal is one ConfigError
    naming the folder or the option, raised before anything is written."""
    from .._version import __version__
    from ..corpus.backends import BACKENDS, DEFAULT_BACKEND, workers
    from ..corpus.run import _check_dir, _dir_lock

    backend = backend or DEFAULT_BACKEND
    if resume and overwrite:
        raise ConfigError("--resume and --overwrite: give one (continue the corpus, or replace it)")
    for name, value, low in (("--lives", lives, 1), ("--lives-per-shard", lives_per_shard, 1), ("--jobs", jobs, 1),
                             ("--first", first, 0)):
        if int(value) < low:
            raise refuse(name, value, f"an integer >= {low}")
    if backend not in BACKENDS:
        raise ConfigError(f"--backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out}: exists and is not a folder")
    config = corpus_config(spec, lives, first, lives_per_shard)
    cfg_json, sha = canonical_json(config), canonical_sha256(config)
    if out.is_dir():  # refused early, before the first snapshot's config is built
        _refuse_existing(out, _check_dir(out, sha, overwrite, cfg_json), sha, resume)
    fs_hz, length = _acquisition(spec)
    ranges = shard_ranges(first, lives, lives_per_shard)
    header = {"name": spec.name, "config_sha256": sha, "config": config, "swept_keys": [], "fs_hz": fs_hz,
              "length": length, "records_planned": int(lives), "shard_size": int(lives_per_shard),
              "shards_planned": len(ranges), "skipped": []}
    created = [p for p in (out, *out.parents) if not p.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
        with _dir_lock(out):
            old = _check_dir(out, sha, overwrite, cfg_json)
            _refuse_existing(out, old, sha, resume)
            return _run(spec, out, ranges, header, old, jobs, backend, workers, __version__, created, progress)
    except BaseException:
        remove_empty(created)  # nothing is left of a run that failed before it wrote anything
        raise


def _run(spec, out, ranges, header, old, jobs, backend, workers, version, created, progress) -> CorpusResult:
    from ..corpus.run import drive_shards

    book = manifest.ManifestLedger(out, header, version)
    with warnings.catch_warnings(record=True) as adopted:  # shards to redo: said once the workers run
        warnings.simplefilter("always")
        resumed = book.adopt(old) if old else 0  # every listed shard's size and sha256 checked
    pending = [i for i in range(len(ranges)) if i not in book.shards]
    result = CorpusResult(out, header["records_planned"], 0, len(ranges), 0, resumed_from=resumed)
    tasks = (LifeShardTask(str(out.resolve()), i, *ranges[i], spec) for i in pending)

    @contextmanager
    def session(map_tasks):
        from tqdm.auto import tqdm

        done = header["records_planned"] - sum(ranges[i][1] - ranges[i][0] for i in pending)
        with tqdm(total=header["records_planned"], initial=done, unit="life", desc=spec.name,
                  disable=not (progress and pending), dynamic_ncols=True, file=sys.stderr) as bar:
            def each(res):
                if res["published"]:
                    bar.update(res["record_stop"] - res["record_start"])

            yield each

    def disk_full() -> DiskFullError:
        return DiskFullError(f"{out}: no space left on device after {len(book.shards)} of {len(ranges)} "
                             "shards; free space and rerun the same command with --resume")

    # a shard is many seconds of work: listed in the manifest at once (interval 0)
    done = drive_shards(out, book, old, adopted, pending, tasks,
                        lambda: workers(min(jobs, len(pending)) or 1, backend if pending else "loky"),
                        created, session, disk_full, len(ranges))
    result.shards_this_run, result.complete = done.shards_this_run, done.complete
    result.shards_done = len(book.shards)
    result.lives = book.n_records
    result.failed = tuple(book.failed)
    return result


# ---------------------------------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------------------------------

def is_corpus(path: str | Path) -> bool:
    """Whether ``path`` is a folder (of lives shards, with or without a manifest)."""
    return Path(path).is_dir()


def corpus_files(path: str | Path, verify: bool = True):
    """The shard files of the lives corpus folder ``path``, in life order, each checked against the manifest
    (its size and, with ``verify``, its sha256; :func:`generator.io.snapshot.open_corpus`); a folder of lives
    files without a manifest (files written one by one) gives its ``*.h5`` files, unchecked.  Refused in one
    line: a manifest of another kind of corpus, an unfinished corpus, a damaged or missing shard."""
    return open_lives(path, verify).files


def open_lives(path: str | Path, verify: bool = True):
    """The :class:`generator.io.snapshot.CorpusSnapshot` of a lives corpus folder (see :func:`corpus_files`), or
    of one lives file: a shard beside the manifest that lists it is checked against it (its size and, with
    ``verify``, its sha256), as :func:`generator.io.snapshot.open_corpus` checks a records shard."""
    from ..io.snapshot import open_corpus

    path = Path(path)
    folder = path if path.is_dir() else path.parent
    doc = manifest.read_manifest(folder) if path.is_dir() or (folder / manifest.MANIFEST).is_file() else None
    lives_doc = doc is not None and isinstance(doc.get("config"), dict) and doc["config"].get("kind") == KIND
    if doc is not None and path.is_dir():
        if not lives_doc:
            raise ConfigError(f"{path / manifest.MANIFEST}: not a corpus of simulated lives (`faultgen life "
                              "simulate CONFIG --out DIR` writes them; `faultgen sweep` a corpus of records)")
        note = manifest.incomplete_note(doc)
        if note:
            raise ConfigError(f"{path / note}: finish it with the same faultgen life simulate command and --resume")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", manifest.IncompleteCorpusWarning)
        try:
            return open_corpus(path, verify=verify, allow_incomplete=True)
        except ConfigError as exc:  # a damaged shard: the advice for a corpus of lives, not of records
            text = str(exc)
            if not lives_doc or "rerun the sweep" not in text:
                raise
            raise ConfigError(f"{text.split(';')[0]}; rerun the same faultgen life simulate command with --resume "
                              "to simulate it again") from None


def read_runs(path: str | Path) -> list:
    """The lives of a corpus folder (its checked shards, :func:`corpus_files`) or of one lives file, as
    :class:`~generator.life.runs.Run` objects in life order."""
    from .trajectory import runs_from_file

    return [run for f in data_files([path]) for run in runs_from_file(f)]


def data_files(paths: Sequence[str | Path]) -> list[Path]:
    """``paths`` with each lives corpus folder replaced by its checked shard files (:func:`corpus_files`), and
    each file beside a manifest checked against it (:func:`open_lives`); other files (and paths that do not
    exist, for the caller to refuse) as they are."""
    out: list[Path] = []
    for p in [paths] if isinstance(paths, (str, Path)) else paths:
        p = Path(p)
        if is_corpus(p) or (p.is_file() and (p.parent / manifest.MANIFEST).is_file()):
            out.extend(corpus_files(p))  # a shard given on its own: checked against its folder's manifest
        else:
            out.append(p)
    return out


# ---------------------------------------------------------------------------------------------------
# describing (faultgen inspect)
# ---------------------------------------------------------------------------------------------------

def lives_path(path: str | Path) -> str | None:
    """``"corpus"`` for a folder of simulated lives (a manifest of kind ``lives``, or no manifest and lives
    files), ``"file"`` for a lives file, else None (a records corpus, a record file, or nothing readable)."""
    from .trajectory import FILE_TYPE

    path = Path(path)

    def is_lives_file(p: Path) -> bool:
        import h5py

        try:
            with h5py.File(p, "r") as f:
                tag = f.attrs.get("file_type")
        except (OSError, RuntimeError):
            return False
        return (tag.decode() if isinstance(tag, bytes) else tag) == FILE_TYPE

    if path.is_dir():
        try:
            doc = manifest.read_manifest(path)
        except ConfigError:
            return None
        if doc is not None:
            return "corpus" if isinstance(doc.get("config"), dict) and doc["config"].get("kind") == KIND else None
        files = sorted(path.glob("*.h5"))
        return "corpus" if files and is_lives_file(files[0]) else None
    if path.is_file() and path.suffix.lower() in (".h5", ".hdf5"):
        return "file" if is_lives_file(path) else None
    return None


@dataclass
class LivesSummary:
    """What ``faultgen inspect`` prints of a lives corpus folder or file (labels and attributes only)."""

    path: Path
    kind: str  # "corpus" or "file"
    manifest: dict | None = None
    files: list[Path] | None = None
    bytes: int = 0
    lives: int = 0
    snapshots: int = 0
    snapshots_per_life: list[int] | None = None
    life_s: list[float] | None = None
    fs_hz: set | None = None
    interval_s: set | None = None
    samples: set | None = None
    channels: set | None = None
    failure: set | None = None
    failed_by: dict | None = None
    conditions: dict | None = None
    stages: dict | None = None
    unreadable: list[str] | None = None


def summarize_lives(path: str | Path) -> LivesSummary:
    """Count the lives, snapshots, stages, conditions and failure causes of a lives corpus folder (its
    manifest's shards, else its ``*.h5`` files) or file; a shard that cannot be read is listed in
    ``unreadable`` with its reason (its signal is not read: ``--verify`` checks the bytes)."""
    import json

    import h5py
    import numpy as np

    from .trajectory import FILE_TYPE, STAGES

    path = Path(path)
    kind = "corpus" if path.is_dir() else "file"
    doc = manifest.read_manifest(path) if kind == "corpus" else None
    if kind == "file":
        files = [path]
    elif doc is not None:
        files = [path / e["file"] for e in doc["shards"]]
    else:
        files = sorted(path.glob("*.h5"))
    s = LivesSummary(path, kind, doc, files, snapshots_per_life=[], life_s=[], fs_hz=set(), interval_s=set(),
                     samples=set(), channels=set(), failure=set(), failed_by={}, conditions={},
                     stages={name: 0 for name in STAGES}, unreadable=[])
    for f in files:
        try:
            s.bytes += f.stat().st_size
            with h5py.File(f, "r") as h:
                if h.attrs.get("file_type") != FILE_TYPE:
                    raise ValueError(f"not a file of simulated lives (file_type {h.attrs.get('file_type')!r})")
                lab = {k: h["labels"][k][()] for k in ("trajectory", "life_s", "stage", "speed_rpm", "radial_load_n")}
                deg = json.loads(h.attrs["spec"]).get("degradation", {})
                shape = h["signal"].shape
                s.fs_hz.add(float(h.attrs["fs_hz"]))
                s.interval_s.add(float(h.attrs["interval_s"]))
                s.channels.add(tuple(json.loads(h.attrs.get("channels", "[]"))))
                ended = json.loads(h.attrs.get("failed_by", "{}"))
        except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:
            s.unreadable.append(f"{f.name} ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})")
            continue
        s.samples.add(int(shape[2]))
        s.failure.add((deg.get("failure_peak_g"), deg.get("failure_spall_mm")))
        traj = lab["trajectory"]
        starts = np.flatnonzero(np.r_[True, traj[1:] != traj[:-1]])
        ends = np.r_[starts[1:], traj.size]
        for a, b in zip(starts, ends):
            s.lives += 1
            s.snapshots_per_life.append(int(b - a))
            s.life_s.append(float(lab["life_s"][a]))
            cond = (float(lab["speed_rpm"][a]), float(lab["radial_load_n"][a]))
            s.conditions[cond] = s.conditions.get(cond, 0) + 1
            how = ended.get(str(int(traj[a])), "?")
            s.failed_by[how] = s.failed_by.get(how, 0) + 1
        s.snapshots += int(traj.size)
        for k, name in enumerate(STAGES):
            s.stages[name] += int(np.count_nonzero(lab["stage"] == k))
    return s


__all__ = ["KIND", "CorpusResult", "LifeShardTask", "corpus_config", "corpus_files", "data_files", "is_corpus",
           "lives_path", "open_lives", "read_runs", "shard_ranges", "simulate_corpus", "summarize_lives",
           "LivesSummary"]
