"""``faultgen sweep CONFIG [--set KEY=VALUE ...] [--out DIR] [--jobs N] [--backend loky|dask] [--scheduler ADDRESS] ...``."""

from __future__ import annotations

import argparse
import sys

HELP = "simulate a corpus of HDF5 shards from a sweep config (parallel, deterministic, resumable)"


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", help="sweep TOML config ([static] and [sweep] tables; see configs/smoke.toml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                   help="fix a registry key in [static] (e.g. signal.duration_s=2) or replace a top-level key "
                        "(seed, name, records, repeats, shard_size, on_invalid); repeatable")
    p.add_argument("--out", metavar="DIR", help="corpus folder (default: datasets/<name>/, name from the config)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="worker processes (default 1: serial, in this process; -1: one per core)")
    p.add_argument("--backend", choices=("fork", "loky", "dask"), default=None,
                   help="fork: worker processes forked from this one, ready in milliseconds (default on Linux); "
                        "loky: fresh worker interpreters (default elsewhere); dask: a Dask distributed cluster")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler, e.g. tcp://host:8786 (implies --backend dask; without it, dask starts "
                        "a local cluster of --jobs processes)")
    p.add_argument("--shard-size", type=int, metavar="K", help="records per shard (overrides shard_size)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace a corpus of a different config in DIR (default: refuse)")
    p.add_argument("--on-error", choices=("fail", "skip"), default="fail",
                   help="a failed record stops the sweep (fail, default) or is left out (skip); "
                        "either way it is listed in the manifest and the exit code is 1")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.add_argument("--dry-run", action="store_true", help="plan only: print the record counts and exit")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import ConfigError
    from ..threads import one_thread_per_process

    one_thread_per_process()  # before numpy/numba load here, so that forked workers inherit it too
    from ..corpus import DEFAULT_BACKEND, load_spec, run_sweep

    backend = args.backend or ("dask" if args.scheduler else DEFAULT_BACKEND)
    if args.scheduler and backend != "dask":
        raise ConfigError("--scheduler needs --backend dask")
    if args.scheduler:
        from ..corpus.backends import check_scheduler

        check_scheduler(args.scheduler)  # before the config is read (--dry-run too)
    spec = load_spec(args.config, args.overrides).with_shard_size(args.shard_size)
    out = Path(args.out) if args.out else Path("datasets") / spec.name
    if args.dry_run:
        from ..corpus import plan

        pl = plan(spec)
        mb = pl.n_records * 2 * pl.length * 4 / 1e6
        per_type = ", ".join(f"{'normal' if k == 'none' else k} {n}" for k, n in pl.counts("fault.type").items())
        print(f"{args.config}: {_n(pl.n_records, 'record')} ({per_type}) in {_n(pl.n_shards, 'shard')} of "
              f"{spec.shard_size}; "
              f"{pl.length} samples at {pl.fs_hz:g} Hz; about {mb:.3g} MB; {len(pl.skipped)} points skipped; "
              f"would write {out}")
        return 0
    res = run_sweep(spec, out, jobs=args.jobs, backend=backend, scheduler=args.scheduler,
                    overwrite=args.overwrite, on_error=args.on_error, progress=not args.quiet)
    if not args.quiet and res.complete and not res.shards_this_run and res.resumed_from == res.n_shards:
        print(f"{out}: complete already, nothing to do: {res.n_records} of {_n(res.n_planned, 'record')} in "
              f"{_n(res.shards_done, 'shard')}, each matching its sha256 in {out / 'manifest.json'} ({res.n_failed} failed, "
              f"{res.n_skipped} points skipped); {res.wall_s:.1f} s")
    elif not args.quiet:
        resumed = f", resumed with {_n(res.resumed_from, 'shard')} done" if res.resumed_from else ""
        print(f"{out}: {res.n_records} of {_n(res.n_planned, 'record')} in {res.shards_done} of "
              f"{_n(res.n_shards, 'shard')} ({res.n_failed} failed, {res.n_skipped} points skipped{resumed}); "
              f"{res.wall_s:.1f} s, simulation {res.sim_s:.1f} s, writing {res.write_s:.2f} s")
    if res.n_failed:
        print(f"faultgen: {res.n_failed} record(s) failed; reasons in {out / 'manifest.json'}", file=sys.stderr)
    if not res.complete:
        print("faultgen: the sweep stopped before the end; rerun the same command to resume", file=sys.stderr)
    return 1 if res.n_failed or not res.complete else 0


def _n(count: int, noun: str) -> str:
    """``1 shard``, ``2 shards``."""
    return f"{count} {noun}{'s' * (count != 1)}"
