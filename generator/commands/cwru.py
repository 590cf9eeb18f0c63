"""``faultgen cwru download DIR [--records N ...] [--base-url URL]`` and ``faultgen cwru list [DIR]``."""

from __future__ import annotations

import argparse

HELP = "CWRU bearing records: fetch the official files, list what a folder holds"


def configure(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="cwru_command", metavar="ACTION", required=True)
    d = sub.add_parser("download", help="fetch official CWRU .mat files, verify them, write cwru_registry.json",
                       description="Fetch official CWRU .mat files (12 kHz drive-end set and the normal "
                                   "baseline) into DIR, verify each (loads, holds the expected variables) "
                                   "and write their metadata to DIR/cwru_registry.json.")
    d.add_argument("dir", metavar="DIR", help="target folder (created if missing)")
    d.add_argument("--records", nargs="+", metavar="N", default=None,
                   help="record numbers or ranges, e.g. 97 105-108 3001 (default: every registry record)")
    d.add_argument("--base-url", metavar="URL", default=None,
                   help="where <number>.mat files are served (default: the CWRU data center)")
    d.add_argument("--timeout", type=float, default=60.0, metavar="S", help="per-file network timeout (s)")
    d.add_argument("--force", action="store_true", help="fetch again even if a verified file is present")
    ls = sub.add_parser("list", help="the CWRU records a folder holds (or the whole registry)",
                        description="List the CWRU records found in DIR (default $FAULTGEN_CWRU_DIR or "
                                    "../shared/cwru) with their registry metadata; --registry lists every "
                                    "known record.")
    ls.add_argument("dir", metavar="DIR", nargs="?", default=None, help="CWRU folder")
    ls.add_argument("--registry", action="store_true", help="list the registry instead of a folder")


def run(args: argparse.Namespace) -> int:
    if args.cwru_command == "download":
        from ..ml.cwru_download import DEFAULT_BASE_URL, download, parse_records

        numbers = parse_records(args.records)
        results = download(args.dir, numbers, base_url=args.base_url or DEFAULT_BASE_URL, timeout=args.timeout,
                           force=args.force)
        failed = [n for n, r in results.items() if r["status"] == "failed"]
        print(f"{len(results) - len(failed)} of {len(results)} records verified in {args.dir}"
              + (f"; failed: {', '.join(map(str, failed))}" if failed else ""))
        return 1 if failed else 0
    from ..ml import cwru

    if args.registry:
        rows = [(r, None) for r in cwru.REGISTRY.values()]
    else:
        directory = args.dir or cwru.default_dir()
        rows = [(f.record, f.path.name) for f in cwru.find_records(directory, warn=lambda m: print(f"  ({m})"))]
        print(f"{len(rows)} CWRU records in {directory}")
    print(f"{'record':>6}  {'class':<11}{'code':<7}{'mils':>5}{'hp':>4}{'rpm':>6}{'fs_hz':>7}  file")
    for r, name in rows:
        print(f"{r.number:>6}  {r.fault_type:<11}{r.code:<7}{r.size_mils:>5}{r.load_hp:>4}{r.speed_rpm:>6.0f}"
              f"{r.fs_hz:>7.0f}  {name or r.mat_name + ' / ' + r.npz_name}")
    return 0
