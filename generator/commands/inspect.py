"""``faultgen inspect PATH [--verify] [--plot FILE.png]``: summarise (and check) a shard or a corpus folder, or
describe any record file (its arrays, and a guess of its signal and rate: :func:`generator.realdata.describe_file`)."""

from __future__ import annotations

import argparse

HELP = ("summarise a shard or corpus (records per class and parameter value, rate, length, size, failures), a "
        "corpus or file of simulated lives (lives, snapshots, interval, failure criterion, stages), or "
        "list a record file's arrays (.mat, .npz, .npy, .h5, .csv, .wav) with a guess of its signal and rate")
MAX_VALUES = 12  # more distinct values than this are summarised as a range


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("path", help="a corpus folder (with manifest.json), one .h5 shard, or a record file of any rig")
    p.add_argument("--verify", action="store_true",
                   help="check every shard's sha256 and record count against the manifest (exit 1 on a problem)")
    p.add_argument("--plot", metavar="FILE.png", help="draw class balance and parameter coverage")


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return str(n)


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _values_line(counts) -> str:
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in counts)
    if len(counts) > MAX_VALUES:
        if numeric:
            return f"{_fmt(min(counts))} to {_fmt(max(counts))} ({len(counts)} distinct values)"
        return f"{len(counts)} distinct values"
    keys = sorted(counts) if numeric else sorted(counts, key=str)
    return ", ".join(f"{_fmt(k)}: {counts[k]}" for k in keys)


def report(summary) -> list[str]:
    from ..io.manifest import incomplete_note

    doc = summary.manifest
    lines = []
    if summary.kind == "corpus":
        state = "" if doc is None else (" (complete)" if doc.get("complete") else " (INCOMPLETE)")
        lines.append(f"{summary.path}: corpus of {summary.n_records} records in {summary.n_files} shard"
                     f"{'s' * (summary.n_files != 1)}{state}, "
                     f"{_size(summary.bytes)} on disk")
        if doc is not None:
            lines.append(f"  name {doc.get('name')}, generator {doc.get('generator_version')}, config_sha256 "
                         f"{str(doc.get('config_sha256'))[:16]}..., root seed {doc.get('config', {}).get('seed')}")
            lines.append(f"  planned: {doc.get('records_planned')} records in {doc.get('shards_planned')} shards "
                         f"of {doc.get('shard_size')}")
            note = incomplete_note(doc)
            if note:
                lines.append(f"  {note}: the sweep has not finished (rerun the same faultgen sweep command to "
                             "finish it)")
        else:
            lines.append("  no manifest.json: summarising every .h5 file in the folder")
    else:
        lines.append(f"{summary.path}: {summary.n_records} records, {_size(summary.bytes)}")
    for fs in sorted(summary.fs_hz):
        for channels in sorted(summary.channels):
            for shape in sorted(summary.shapes):
                lines.append(f"  signal: {shape[0]} channels ({', '.join(channels)}) x {shape[1]} samples at "
                             f"{fs:g} Hz ({shape[1] / fs:g} s)")
    if len(summary.fs_hz) > 1 or len(summary.shapes) > 1:
        lines.append("  WARNING: the files do not share one sample rate and length")
    lines.append("  records per class:")
    width = max((len(c) for c in summary.classes), default=0)
    for name in sorted(summary.classes, key=summary.class_names.index):
        n = summary.classes[name]
        lines.append(f"    {name:<{width}}  {n}")
    varying = summary.varying()
    if varying:
        lines.append("  records per parameter value:")
        for column, counts in varying.items():
            unit = summary.units.get(column, "")
            lines.append(f"    {column}{f' [{unit}]' if unit else ''}: {_values_line(counts)}")
    if doc is not None:
        failed, skipped = doc.get("failed", []), doc.get("skipped", [])
        lines.append(f"  failed records: {len(failed) or 'none'}")
        for fail in failed[:10]:
            lines.append(f"    record {fail['record_index']}: {fail['reason']}")
        if len(failed) > 10:
            lines.append(f"    ... {len(failed) - 10} more in manifest.json")
        lines.append(f"  skipped points: {len(skipped) or 'none'}")
        for skip in skipped[:5]:
            lines.append(f"    point {skip['point']}: {skip['reason']}")
        if len(skipped) > 5:
            lines.append(f"    ... {len(skipped) - 5} more in manifest.json")
    for bad in summary.unreadable:
        lines.append(f"  unreadable: {bad}")
    return lines


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..io.manifest import MANIFEST, verify
    from ..io.summary import summarize

    path = Path(args.path)
    from ..life.corpus import lives_path

    kind = lives_path(path)
    if kind is not None:
        return _inspect_lives(path, args)
    if path.is_file() and not _is_faultgen_file(path):
        return _describe(path, args)
    summary = summarize(path)
    for line in report(summary):
        print(line)
    if args.plot:
        from ..plots import coverage_figure, save_figure

        save_figure(coverage_figure(summary, MAX_VALUES), args.plot)
        print(f"  wrote {args.plot}")
    if not args.verify:
        return 1 if summary.unreadable else 0
    if path.is_dir():
        problems = verify(path)
        ok = f"verify: OK ({summary.n_files} shards, {summary.n_records} records match {MANIFEST})"
    elif (path.parent / MANIFEST).is_file():
        problems = [p for p in verify(path.parent) if p.split()[1] == path.name]
        ok = f"verify: OK ({path.name} matches {path.parent / MANIFEST})"
    else:
        problems = []
        ok = f"verify: OK ({path.name} reads; no {MANIFEST} beside it to check its checksum against)"
    for problem in problems:
        print(f"verify: {problem}")
    if problems:
        print(f"verify: FAILED ({len(problems)} problem{'s' * (len(problems) > 1)})")
        return 1
    print(ok)
    return 0


def _is_faultgen_file(path) -> bool:
    """Whether ``path`` is one of faultgen's own HDF5 files (a shard or a simulated record)."""
    if path.suffix.lower() not in (".h5", ".hdf5"):
        return False
    import h5py

    from ..io.records import FILE_TYPE

    try:
        with h5py.File(path, "r") as f:
            tag = f.attrs.get("file_type")
    except (OSError, RuntimeError):
        return True  # unreadable: the shard reader says why in one line
    return (tag.decode() if isinstance(tag, bytes) else tag) == FILE_TYPE


def _describe(path, args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from ..realdata.describe import describe_file, format_description

    for flag, given in (("--verify", args.verify), ("--plot", args.plot)):
        if given:
            raise ConfigError(f"{flag}: checks a faultgen shard or corpus; {path} is a record file (inspect lists "
                              "its arrays)")
    for line in format_description(describe_file(path)):
        print(line)
    return 0


def _range(values, fmt: str = "g") -> str:
    lo, hi = min(values), max(values)
    return format(lo, fmt) if lo == hi else f"{format(lo, fmt)} to {format(hi, fmt)}"


def lives_report(summary) -> list[str]:
    """The lines ``faultgen inspect`` prints of a lives corpus folder or file
    (:func:`generator.life.corpus.summarize_lives`)."""
    import numpy as np

    s, doc = summary, summary.manifest
    where = "corpus of simulated lives" if s.kind == "corpus" else "file of simulated lives"
    state = "" if doc is None else (" (complete)" if doc.get("complete") else " (INCOMPLETE)")
    shards = f" in {len(s.files)} shard{'s' * (len(s.files) != 1)}" if s.kind == "corpus" else ""
    lines = [f"{s.path}: {where}: {s.lives} lives, {s.snapshots} snapshots{shards}{state}, {_size(s.bytes)} on disk"]
    if doc is not None:
        plan = doc.get("config", {}).get("plan", {})
        spec = doc.get("config", {}).get("spec", {})
        first, n = plan.get("first", 0), plan.get("lives")
        lines.append(f"  name {doc.get('name')}, generator {doc.get('generator_version')}, config_sha256 "
                     f"{str(doc.get('config_sha256'))[:16]}..., seed {spec.get('seed')}")
        lines.append(f"  planned: lives {first} to {first + n - 1 if n else '?'} ({n}) in {doc.get('shards_planned')} "
                     f"shards of {plan.get('lives_per_shard')} lives")
        if not doc.get("complete"):
            lines.append("  the simulation has not finished (rerun the same faultgen life simulate command with "
                         "--resume)")
    elif s.kind == "corpus":
        lines.append("  no manifest.json: summarising every .h5 file in the folder")
    if s.lives:
        for fs in sorted(s.fs_hz):
            for n in sorted(s.samples):
                for ch in sorted(s.channels):
                    lines.append(f"  signal: {len(ch)} channels ({', '.join(ch)}) x {n} samples at {fs:g} Hz "
                                 f"({n / fs:g} s) in g, a snapshot every {_range(s.interval_s)} s")
        if len(s.fs_hz) > 1 or len(s.samples) > 1 or len(s.interval_s) > 1:
            lines.append("  WARNING: the files do not share one sample rate, length and interval")
        lines.append(f"  lives: {_range(s.snapshots_per_life, 'd')} snapshots, life {_range(s.life_s, '.0f')} s "
                     f"(median {float(np.median(s.life_s)):.0f} s)")
        crit = "; ".join(f"a snapshot peak above {g:g} g or the spall at {mm:g} mm" for g, mm in sorted(s.failure))
        ended = ", ".join(f"{k} {v}" for k, v in sorted(s.failed_by.items()))
        lines.append(f"  failure criterion: {crit}; lives ended by: {ended}")
        lines.append("  lives per condition (speed rpm, radial load N): "
                     + ", ".join(f"{v:g} rpm {ld:g} N: {c}" for (v, ld), c in sorted(s.conditions.items())))
        lines.append("  snapshots per stage: " + ", ".join(f"{k} {v}" for k, v in s.stages.items()))
    if doc is not None:
        failed = doc.get("failed", [])
        lines.append(f"  failed lives: {len(failed) or 'none'}")
        for fail in failed[:10]:
            lines.append(f"    life {fail.get('record_index', fail.get('life'))}: {fail.get('reason')}")
    for bad in s.unreadable:
        lines.append(f"  unreadable: {bad}")
    return lines


def _inspect_lives(path, args: argparse.Namespace) -> int:
    """``faultgen inspect`` of a lives corpus folder or file: its summary; ``--verify``: every shard against the
    manifest (size, sha256, lives), a file without a manifest read to its last snapshot."""
    from ..errors import ConfigError
    from ..io.manifest import MANIFEST, verify
    from ..life.corpus import summarize_lives
    from ..life.trajectory import read_lives

    if args.plot:
        raise ConfigError(f"--plot: draws a records corpus's coverage; {path} holds simulated lives (faultgen life "
                          "likeness --sim draws them)")
    summary = summarize_lives(path)
    for line in lives_report(summary):
        print(line)
    if not args.verify:
        return 1 if summary.unreadable else 0
    if path.is_dir() and summary.manifest is not None:
        problems = verify(path)
        ok = f"verify: OK ({len(summary.files)} shards, {summary.lives} lives match {MANIFEST})"
    elif path.is_file() and (path.parent / MANIFEST).is_file():
        problems = [p for p in verify(path.parent) if p.split()[1] == path.name]
        ok = f"verify: OK ({path.name} matches {path.parent / MANIFEST})"
    else:
        problems = []
        for f in summary.files:  # no manifest: no checksum; read every snapshot instead
            try:
                read_lives(f)
            except ConfigError as exc:
                problems.append(f"unreadable: {f.name} ({str(exc).split(': ', 1)[-1]})")
        where = path.name if path.is_file() else f"{len(summary.files)} files"
        ok = f"verify: OK ({where} read to the last snapshot; no {MANIFEST} to check checksums against)"
    for problem in problems:
        print(f"verify: {problem}")
    if problems or summary.unreadable:
        n = len(problems) + (0 if problems else len(summary.unreadable))
        print(f"verify: FAILED ({n} problem{'s' * (n > 1)})")
        return 1
    print(ok)
    return 0
