"""The sweep driver: plan, run the shards on a backend, keep ``DIR/manifest.json`` up to date as shards
complete (so that an interrupted sweep resumes where it stopped), one writer per folder (a lock).
"""

from __future__ import annotations

import atexit
import json
import os
import signal
import sys
import threading
import time
import warnings
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._version import __version__
from ..errors import ENDS_AFTER_A_STOP, ConfigError, DiskFullError
from ..io import manifest
from ..io.atomic import is_disk_full, remove_empty, temp_files
from ..io.hooks import hook, hooked
from ..io.hashing import file_sha256
from .backends import BACKENDS, DEFAULT_BACKEND, check_scheduler, workers
from .plan import plan
from .spec import SweepSpec, spec_json, spec_sha256, with_input_files
from .task import ShardTask


@dataclass
class SweepResult:
    out_dir: Path
    n_planned: int
    n_records: int  # written, by this run and earlier ones
    n_failed: int
    n_skipped: int
    n_shards: int
    shards_done: int
    shards_this_run: int = 0
    resumed_from: int = 0  # shards the manifest listed when this run started
    complete: bool = False
    wall_s: float = 0.0
    sim_s: float = 0.0  # summed over workers
    write_s: float = 0.0
    startup_s: float = 0.0  # loading the kernel in each worker, summed


class _StopSignals:
    """SIGINT and SIGTERM while a sweep runs (main thread only): the first one stops it as the handler that
    was there says (Ctrl-C's KeyboardInterrupt, the command line's Terminated); a further one while the sweep
    stops, or one that comes while it finishes (:meth:`hold`), is held until the driver is done and then
    handled, so that no repeated Ctrl-C cuts the clean-up short: the workers stopped and waited for, every
    published shard listed or removed, the last manifest written."""

    def __init__(self):
        self.previous: dict[int, Any] = {}
        self.stopping = False
        self.held: int | None = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self.previous[signum] = signal.getsignal(signum)
                signal.signal(signum, self._handle)
        return self

    def hold(self) -> None:
        """From now on a signal waits until :meth:`__exit__`."""
        self.stopping = True

    def _handle(self, signum, frame) -> None:
        if self.stopping:
            self.held = signum if self.held is None else self.held
            return
        self.stopping = True
        self._deliver(signum, frame)  # raises, as a rule
        self.stopping = False  # that handler did not stop the sweep (SIG_IGN, or one that returns)

    def _deliver(self, signum, frame) -> None:
        previous = self.previous.get(signum)
        if callable(previous):
            previous(signum, frame)
        elif previous != signal.SIG_IGN:  # the default action: a process without a handler ends at once
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)

    def __exit__(self, exc_type, exc, tb):
        held, self.held = self.held, None
        stopped = (exc_type is not None and issubclass(exc_type, KeyboardInterrupt)) or (
            held is not None and exc_type is None)
        settle = stopped and ENDS_AFTER_A_STOP[0]  # the faultgen process: it only reports the stop and exits
        for signum, previous in self.previous.items():
            signal.signal(signum, signal.SIG_IGN if settle else previous if previous is not None else signal.SIG_DFL)
        if stopped:
            _quiet_exit()
        if held is not None and exc_type is None:
            self._deliver(held, None)
        return False


_QUIET_EXIT = [False]


def _quiet_exit() -> None:
    """After a sweep was stopped by a signal: a further Ctrl-C or SIGTERM is ignored while the interpreter
    exits (its atexit functions join child processes; a Ctrl-C there printed a 15-line 'Exception ignored in
    atexit callback' traceback after the one line).  Registered last, so it runs before multiprocessing's."""
    if not _QUIET_EXIT[0]:
        _QUIET_EXIT[0] = True
        for signum in (signal.SIGINT, signal.SIGTERM):
            atexit.register(signal.signal, signum, signal.SIG_IGN)


def _reconcile(out: Path, book: manifest.ManifestLedger, harvest) -> int:
    """After the workers stopped (for whatever reason): list the shards that finished without the driver
    having read their result (``harvest``: the backend's, where it keeps them), each only if its file's
    sha256 is the one its task returned; then delete every other shard file the ledger does not list
    (published after the driver's last look: it cannot be verified) and the temporary files of interrupted
    writes (a worker killed by its pool could not).  Nothing is left in the folder outside the manifest.
    The folder's lock is held, so no other writer's files are there.  Returns the shards listed here."""
    added = 0
    for res in harvest() if harvest is not None else ():
        if not res.get("published") or res["index"] in book.shards:
            continue
        path = out / res["file"] if res.get("file") else None
        if path is None or (path.is_file() and file_sha256(path) == res["sha256"]):
            book.add(res)
            added += 1
    listed = book.listed()
    for path in temp_files(out) + sorted(out.glob(manifest.SHARD_PATTERN)):
        if path.name not in listed:
            path.unlink(missing_ok=True)
    return added


@contextmanager
def _dir_lock(path: Path):
    """An exclusive flock on the corpus folder itself (no lock file left behind; skipped where
    the filesystem has no flock)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        yield
        return
    fd = os.open(path, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ConfigError(f"{path}: another faultgen sweep is writing this folder") from None
        except OSError:
            pass
        yield
    finally:
        os.close(fd)


def _changed_input(old_config: Any, config_json: str) -> str | None:
    """Where the corpus's config and this one differ only in an input file's contents (the same path,
    other bytes: ``input_files``; or a corpus of a version that did not record them), what the refusal says
    after the folder's name; else None."""
    if not isinstance(old_config, dict):
        return None
    config = json.loads(config_json)  # as the manifest holds it (lists, not tuples)
    was, now = old_config.get("input_files") or {}, config.get("input_files") or {}
    rest = {k: v for k, v in config.items() if k != "input_files"}
    if {k: v for k, v in old_config.items() if k != "input_files"} != rest:
        return None
    if now and "input_files" not in old_config:  # written before the sweep hashed its input files
        return (f"holds a corpus written before faultgen recorded the contents of the files a sweep reads, so "
                f"{', '.join(sorted(now))} cannot be checked against it; use --overwrite to make it again or "
                "choose another --out")
    if set(was) != set(now):
        return None
    path = next((p for p in sorted(now) if was[p] != now[p]), None)
    return None if path is None else (f"holds a corpus made from other input data: {path} has changed since "
                                      f"(sha256 {str(was[path])[:12]}... then, {str(now[path])[:12]}... now); "
                                      "restore the file, or use --overwrite to replace the corpus or choose "
                                      "another --out")


def _check_dir(out: Path, sha: str, overwrite: bool, config_json: str) -> dict | None:
    """Refuse a folder holding something else (a corpus of another config, an input file's other contents
    included; ``config_json``: this sweep's, of hash ``sha``); returns the manifest to resume from (None:
    afresh)."""
    old = manifest.read_manifest(out) if not overwrite else None
    if old is not None:
        if old.get("config_sha256") == sha and old.get("generator_version") == __version__:
            return old
        changed = _changed_input(old.get("config"), config_json)
        if changed:
            raise ConfigError(f"{out} {changed}")
        why = (f"faultgen {old.get('generator_version')} wrote it" if old.get("config_sha256") == sha
               else f"its config_sha256 is {str(old.get('config_sha256'))[:12]}..., this config's {sha[:12]}...")
        raise ConfigError(f"{out} holds a corpus of a different config ({why}); use --overwrite to replace it "
                          "or choose another --out")
    if not overwrite:
        ours = set(manifest.sweep_files(out))
        others = sorted(p.name for p in out.iterdir() if p not in ours and p.name != manifest.MANIFEST)
        if others or any(p.suffix == ".h5" for p in ours):
            listing = ", ".join((others or sorted(p.name for p in ours))[:3])
            raise ConfigError(f"{out} is not empty and has no {manifest.MANIFEST} ({listing}, ...); "
                              "use --overwrite or choose another --out")
    return None


def prepare_folder(out: Path, book: manifest.ManifestLedger, old: dict | None, pending: bool) -> None:
    """Once the workers run, before the first shard: the stale temporary files removed (and, starting afresh,
    ``old`` None: the old corpus and its manifest), and the first manifest written where shards are
    ``pending`` (a finished corpus needs no write at all: a read-only copy can be rerun; a full disk here: no
    manifest written, nothing to list).  Every sweep unit's driver does this (:mod:`generator.life.corpus`)."""
    for path in temp_files(out) + ([] if old else manifest.sweep_files(out)):
        path.unlink(missing_ok=True)
    if old is None:
        (out / manifest.MANIFEST).unlink(missing_ok=True)
    if pending:
        book.write(complete=False)


def plan_header(pl, sha: str) -> dict[str, Any]:
    """The plan's side of the manifest (:data:`generator.io.manifest.HEADER_KEYS`)."""
    spec = pl.spec
    return {"name": spec.name, "config_sha256": sha, "config": spec.to_json(), "swept_keys": spec.swept_keys,
            "fs_hz": pl.fs_hz, "length": pl.length, "records_planned": pl.n_records,
            "shard_size": spec.shard_size, "shards_planned": pl.n_shards, "skipped": pl.skipped}


def _refresh(live: dict[str, Any], records_done: int | None) -> None:
    """Move the bar to the records finished so far: those of completed shards, or the workers' count of
    finished records where the backend keeps one (it runs ahead of whole shards)."""
    bar = live["bar"]
    target = live["base"] + max(live["shards"], records_done or 0)
    if target > bar.n:
        bar.update(target - bar.n)


def run_sweep(spec: SweepSpec, out_dir: str | Path, *, jobs: int = 1, backend: str = DEFAULT_BACKEND,
              scheduler: str | None = None, overwrite: bool = False, on_error: str = "fail",
              progress: bool = True, manifest_interval_s: float = 1.0) -> SweepResult:
    """Plan, simulate and publish a corpus into ``out_dir``, skipping the shards its manifest lists."""
    if backend not in BACKENDS:
        raise ConfigError(f"--backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    if on_error not in ("fail", "skip"):
        raise ConfigError(f"--on-error: expected 'fail' or 'skip', got {on_error!r}")
    if scheduler and backend != "dask":
        raise ConfigError("--scheduler needs --backend dask")
    if scheduler:
        check_scheduler(scheduler)  # before planning: a malformed address is an input mistake (exit 2)
    jobs = (os.cpu_count() or 1) if jobs == -1 else jobs
    if jobs < 1:
        raise ConfigError(f"--jobs: expected a positive number or -1, got {jobs}")
    t_start = time.perf_counter()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out}: exists and is not a folder")
    spec = with_input_files(spec)  # an input file's contents are part of the config (a resume cannot mix data)
    cfg_json, sha = spec_json(spec), spec_sha256(spec)
    if out.is_dir():
        _check_dir(out, sha, overwrite, cfg_json)  # refuse early, before planning
    pl = plan(spec)
    check_memory(pl, min(jobs, pl.n_shards))
    announce_compile(resolve_point(pl, 0), progress)
    created = [p for p in (out, *out.parents) if not p.exists()]  # removed again where the sweep fails empty
    try:
        out.mkdir(parents=True, exist_ok=True)
        return _run(spec, pl, out, sha, cfg_json, jobs, backend, scheduler, overwrite, on_error, progress,
                    manifest_interval_s, created, t_start)
    except BaseException:
        remove_empty(created)  # nothing is left of a sweep that failed before it wrote anything
        raise


def check_memory(pl, workers: int) -> None:
    """Refuse a sweep whose ``workers`` would need more memory than is available now: each holds the shard
    it writes (:func:`generator.corpus.task.shard_memory_bytes`) and the record it simulates
    (:func:`generator.simulator.record_memory_bytes`).  One ConfigError naming --jobs and shard_size."""
    from ..chain.machine import channels
    from ..simulator import available_memory_bytes, record_memory_bytes
    from .task import shard_memory_bytes

    avail = available_memory_bytes()
    if avail is None:
        return
    cfg = resolve_point(pl, 0)
    k = min(pl.spec.shard_size, pl.n_records)
    shard = shard_memory_bytes(k, len(channels(cfg)), pl.length)
    record = record_memory_bytes(cfg)
    need = workers * (shard + record)
    if need > avail:
        gib = 2**30
        raise ConfigError(f"--jobs {workers}: {workers} worker(s) x (a shard of {k} records, {shard / gib:.3g} GiB, "
                          f"and the record being simulated, {record / gib:.3g} GiB) need about {need / gib:.3g} GiB "
                          f"of memory, more than the {avail / gib:.3g} GiB available; lower --jobs or shard_size "
                          "(--shard-size)")


def resolve_point(pl, p: int):
    """The typed config of the plan's point ``p``."""
    from ..config import Config

    return Config.from_flat({**pl.spec.static, **pl.points[p]})


def announce_compile(cfg, progress: bool = True) -> None:
    """One line before the kernels are compiled for the first time (numba's cache is cold)."""
    from .kernels import compile_notice

    note = compile_notice(cfg) if progress else None
    if note:
        print(f"faultgen: {note}", file=sys.stderr, flush=True)


@dataclass
class DriveResult:
    """What :func:`drive_shards` did: the shards published this run, whether every planned one is listed."""

    shards_this_run: int = 0
    complete: bool = False


def drive_shards(out: Path, book: manifest.ManifestLedger, old: dict | None, adopted, pending: list[int], tasks,
                 open_workers, created: list[Path], session, disk_full, n_shards: int,
                 manifest_interval_s: float = 0.0) -> DriveResult:
    """Run the shard ``tasks`` (those of ``pending``) on workers and keep ``out``'s manifest: the driver of
    a corpus of records (:func:`run_sweep`) and of lives (:mod:`generator.life.corpus`).

    The workers start first (``open_workers()``: a context of :func:`~generator.corpus.backends.workers`);
    until they run nothing is written and a failure removes the folders this run ``created``.  Then the
    warnings ``adopted`` from the ledger are said, the folder is prepared (:func:`prepare_folder`) and each
    result is listed in ``book``; ``session(map_tasks)`` is a context yielding the caller's per-result
    callback (progress, timings).  A result not published (``--on-error fail``) stops the run.  The manifest
    is rewritten at most every ``manifest_interval_s`` (0: after each shard).  Whatever ends the loop (the
    last shard, a stop, Ctrl-C, a full disk), the workers' published shards are listed or removed
    (:func:`_reconcile`) and the last manifest written; a full disk is ``disk_full()``."""
    done = DriveResult()
    stopped = ended = begun = False  # begun: the workers run and the first manifest is written
    harvest = None
    with _StopSignals() as signals:
        stack = ExitStack()
        try:  # the workers first (a Dask scheduler that cannot be reached): until they run, nothing is written
            map_tasks = stack.enter_context(open_workers())
        except BaseException:
            remove_empty(created)  # the folders this run made, still empty
            raise
        for w in adopted:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        try:
            with stack:
                prepare_folder(out, book, old, bool(pending))
                begun = True
                harvest = getattr(map_tasks, "harvest", None)
                with session(map_tasks) as each:
                    last_write = time.monotonic()
                    for res in map_tasks(tasks) if pending else ():
                        book.add(res)
                        each(res)
                        if not res["published"]:
                            stopped = True  # --on-error fail
                            break
                        done.shards_this_run += 1
                        if done.shards_this_run == 1 and hooked("shard"):  # a test holds the run here
                            book.write(complete=False)
                            last_write = time.monotonic()
                            hook("shard")
                        if time.monotonic() - last_write >= manifest_interval_s:
                            book.write(complete=False)
                            last_write = time.monotonic()
                    ended = True
        except OSError as exc:  # a shard (in a worker) or the manifest (here) did not fit on the disk
            if isinstance(exc, DiskFullError) or is_disk_full(exc):
                raise disk_full() from None
            raise
        finally:
            # the workers are stopped: what they published is listed or removed, then the last manifest
            signals.hold()
            if begun:
                done.shards_this_run += _reconcile(out, book, harvest)
                done.complete = not stopped and len(book.shards) == n_shards
                try:
                    book.write(complete=done.complete)  # last, and atomically
                except OSError as exc:
                    if not is_disk_full(exc):
                        raise
                    if ended:  # else an exception is on its way; the manifest on disk stays the last one written
                        raise disk_full() from None
    return done


def _run(spec, pl, out, sha, cfg_json, jobs, backend, scheduler, overwrite, on_error, progress,
         manifest_interval_s, created, t_start) -> SweepResult:
    with _dir_lock(out):
        old = _check_dir(out, sha, overwrite, cfg_json)
        book = manifest.ManifestLedger(out, plan_header(pl, sha), __version__, pl.point_of)
        with warnings.catch_warnings(record=True) as adopted:  # shards to redo: said once the workers run
            warnings.simplefilter("always")
            result = SweepResult(out, pl.n_records, 0, 0, len(pl.skipped), pl.n_shards, 0,
                                 resumed_from=book.adopt(old) if old else 0)  # every listed shard's sha256 checked
        pending = [i for i in range(pl.n_shards) if i not in book.shards]
        live: dict[str, Any] = {}  # the progress bar, counts and the workers, once they exist (see _refresh)

        def tick():
            if "bar" in live:
                _refresh(live, live["map"].progress())

        @contextmanager
        def session(map_tasks):
            from tqdm.auto import tqdm

            bar = tqdm(total=pl.n_records,
                       initial=pl.n_records - sum(pl.shard_range(i)[1] - pl.shard_range(i)[0] for i in pending),
                       unit="rec", desc=spec.name, disable=not progress, dynamic_ncols=True, file=sys.stderr)
            live.update(bar=bar, base=bar.n, shards=0, map=map_tasks)

            def each(res):
                result.sim_s += res["sim_s"]
                result.write_s += res["write_s"]
                result.startup_s += res["startup_s"]
                live["shards"] += res["record_stop"] - res["record_start"]
                _refresh(live, map_tasks.progress())
                if book.failed:
                    bar.set_postfix(failed=len(book.failed), refresh=False)

            try:
                yield each
            finally:
                result.startup_s += getattr(map_tasks, "warmup_s", 0.0)
                bar.close()

        def disk_full() -> DiskFullError:
            return DiskFullError(f"{out}: no space left on device after {len(book.shards)} of {pl.n_shards} "
                                 "shards; free space and rerun the same command to resume")

        tasks = (ShardTask(str(out.resolve()), i, *pl.shard_range(i),
                           tuple(pl.record_config(r) for r in range(*pl.shard_range(i))),
                           cfg_json, on_error) for i in pending)
        done = drive_shards(out, book, old, adopted, pending, tasks,
                            # no more workers than shards to do (each a process to start)
                            lambda: workers(min(jobs, len(pending)) or 1, backend if pending else "loky", scheduler,
                                            tick),
                            created, session, disk_full, pl.n_shards, manifest_interval_s)
        result.shards_this_run, result.complete = done.shards_this_run, done.complete
    result.shards_done = len(book.shards)
    result.n_records = book.n_records
    result.n_failed = len(book.failed)
    result.wall_s = time.perf_counter() - t_start
    return result
