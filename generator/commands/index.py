"""``faultgen index DIR --runs [--fs-hz HZ] [--speed-rpm RPM] [--out INDEX.csv]`` and ``faultgen index DIR --pattern P [--pattern P2 ...] [--label NAME=CLASS ...] [--fs-hz HZ] [--speed-rpm RPM]
[--scale S | --unit U] [--variable NAME] [--channel NAME] [--bearing B] [--group G] [--out INDEX.csv]``: the
record index of a folder of any rig's files (:func:`generator.realdata.folder.index_folder`)."""

from __future__ import annotations

import argparse

HELP = "write the record index (CSV) of a folder of records from their file and folder names"


def configure(p: argparse.ArgumentParser) -> None:
    p.description = ("Write the record index of the record files (.mat, .h5, .npz, .npy, .csv, .txt, .wav) under "
                     "DIR: one CSV row per file that matches a --pattern, with its label, rate, speed, array, scale, "
                     "channel, group and bearing.  Each file's own rate (a .wav header, a .mat struct field or "
                     "variable, an .npz array or an HDF5 attribute named like a rate) is read and written; a rate "
                     "given that disagrees with it is refused.  Files that match no pattern are listed on stderr.")
    p.add_argument("dir", metavar="DIR", help="the folder of records (searched with its sub-folders)")
    p.add_argument("--runs", action="store_true",
                   help="DIR holds run-to-failure runs (.npz runs, folders of PRONOSTIA's acc_NNNNN.csv files, or is "
                        "one such folder): one row per snapshot with its run, unit, time t_s and snapshot number "
                        "(takes --fs-hz, --speed-rpm, --bearing, --out)")
    p.add_argument("--pattern", action="append", default=None, metavar="PATTERN",
                   help="file or folder names with fields in braces, e.g. '{label}{severity}_{speed_rpm}.mat' or "
                        "'{label}/{speed_rpm}/*.mat' ({name:REGEX} for a field of your own form, * any name part, "
                        "**/ any folders; without /: the file name in any folder); repeatable, tried in order")
    p.add_argument("--label", action="extend", nargs="+", default=[], metavar="NAME=CLASS",
                   help="a label of the names and its class, e.g. IR=inner_race OR=outer_race B=ball N=normal "
                        "(repeatable; a name that is already a class needs none)")
    p.add_argument("--fs-hz", type=float, default=None, metavar="HZ",
                   help="sample rate of every file, for files that state none; a file that states its own rate needs "
                        "none, and one that states another rate than HZ is refused, naming both (index such "
                        "files in a run of their own)")
    p.add_argument("--speed-rpm", type=float, default=None, metavar="RPM",
                   help="shaft speed where no pattern gives it (default: the file's own, a number named like rpm "
                        "beside the signal)")
    p.add_argument("--load-n", type=float, default=None, metavar="N",
                   help="with --runs: the radial load of every run whose name does not give it (a RUL model needs "
                        "each run's speed and load)")
    scale = p.add_mutually_exclusive_group()
    scale.add_argument("--scale", type=float, default=None, help="factor to m/s^2 of every record (default 1)")
    scale.add_argument("--unit", default=None, help="the records' unit instead: m/s^2, g, mg or mm/s^2")
    p.add_argument("--variable", default=None, metavar="NAME",
                   help="the array to read in each file (struct.field, name[j] a column; may hold fields: "
                        "X{record}_DE_time); default: each file's one signal (`faultgen inspect FILE` lists them)")
    p.add_argument("--channel", default=None, metavar="NAME", help="the sensor's name, kept as metadata")
    p.add_argument("--bearing", default=None, metavar="PRESET|FILE.toml",
                   help="the bearing: a preset name or a faultgen TOML file with a [bearing] table")
    p.add_argument("--group", default=None, metavar="TEMPLATE",
                   help="what records share a specimen, from fields, e.g. '{label}_{severity}' (splits keep a "
                        "group together)")
    p.add_argument("--out", metavar="INDEX.csv", default=None,
                   help="write here (paths relative to its folder) instead of stdout (absolute paths)")
    p.add_argument("--append", action="store_true",
                   help="add this run's rows to the index --out names (an earlier run's: files of another "
                        "unit, variable or rate in a run of their own); a record in both is refused")


def add_duplicates_argument(p: argparse.ArgumentParser) -> None:
    """``--drop-duplicates``, for every command that reads a record index (a record listed twice is refused
    without it: :func:`generator.realdata.checks.refuse_or_drop`); apply it with
    :meth:`generator.realdata.index.RecordIndex.drop_duplicates`.  Adding it twice (a shared function and the
    command itself) adds it once."""
    if "--drop-duplicates" in p._option_string_actions:
        return
    p.add_argument("--drop-duplicates", action="store_true",
                   help="keep the first row of a record the index lists twice (the same file and array, whatever "
                        "the label) and drop the others, with a warning naming them (default: refuse the index)")


def run(args: argparse.Namespace) -> int:
    import sys

    from ..realdata.folder import index_folder
    from ..realdata.index import index_text

    from ..errors import ConfigError

    if args.runs:
        return _index_runs(args)
    if args.load_n is not None:
        raise ConfigError("--load-n: an option of --runs (the load of run-to-failure runs)")
    if not args.pattern:
        raise ConfigError("--pattern is required (or --runs for a folder of run-to-failure runs)")
    notes: list[str] = []  # printed once the index is written: a refusal stays one line
    earlier = None
    if args.append:
        from pathlib import Path

        from ..realdata.index import read_index

        if not args.out:
            raise ConfigError("--append adds to the index --out names: give --out INDEX.csv")
        if not Path(args.out).is_file():
            raise ConfigError(f"--out {args.out}: no index to append to (leave --append out to write it)")
        earlier = read_index(args.out)
    idx = index_folder(args.dir, args.pattern, labels=args.label, fs_hz=args.fs_hz, speed_rpm=args.speed_rpm,
                       scale=args.scale, unit=args.unit, variable=args.variable, channel=args.channel,
                       bearing=args.bearing, group=args.group, out=None if earlier is not None else args.out,
                       warn=notes.append)
    if earlier is not None:
        from ..io.atomic import atomic_path
        from ..realdata.index import appended_text, combined

        text = appended_text(args.out, idx)  # the earlier rows byte for byte, the new ones after them
        idx = combined(earlier, idx)  # a record listed twice is refused
        with atomic_path(args.out) as tmp:
            tmp.write_bytes(text.encode("utf-8"))
    for note in notes:
        print(f"faultgen: note: {note}", file=sys.stderr)
    if args.out:
        counts = {}
        for r in idx.rows:
            counts[r.label] = counts.get(r.label, 0) + 1
        print(f"{len(idx.rows)} record{'s' * (len(idx.rows) != 1)} ({', '.join(f'{k} {v}' for k, v in counts.items())}) -> {args.out}",
              file=sys.stderr)
    else:
        sys.stdout.write(index_text(idx))
    return 0


def _index_runs(args: argparse.Namespace) -> int:
    """``faultgen index DIR --runs``: :func:`generator.realdata.folder.index_runs`."""
    import sys

    from ..errors import ConfigError
    from ..realdata.runfolders import index_runs
    from ..realdata.index import index_text

    for flag, given in (("--pattern", args.pattern), ("--label", args.label), ("--scale", args.scale),
                        ("--unit", args.unit), ("--variable", args.variable), ("--channel", args.channel),
                        ("--group", args.group), ("--append", args.append)):
        if given:
            raise ConfigError(f"{flag}: not with --runs (a run's snapshots are listed from its files: give "
                              "--fs-hz, --speed-rpm, --bearing or --out)")
    idx = index_runs(args.dir, fs_hz=args.fs_hz, speed_rpm=args.speed_rpm, bearing=args.bearing, out=args.out,
                     load_n=args.load_n)
    if args.out:
        runs = list(dict.fromkeys(r.extra["run"] for r in idx.rows))
        print(f"{len(idx.rows)} snapshots of {len(runs)} run{'s' * (len(runs) != 1)} ({', '.join(runs)}) -> "
              f"{args.out}", file=sys.stderr)
    else:
        sys.stdout.write(index_text(idx))
    return 0
