"""``faultgen keys``: every config key with its unit, default, range, help and ``params/`` column (from the
registry)."""

from __future__ import annotations

import argparse

HELP = "list every config key with unit, default, valid range, help and its params/ column in a record file"


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--markdown", action="store_true", help="print a Markdown table")


def run(args: argparse.Namespace) -> int:
    from ..params import PARAMS, markdown_table

    if args.markdown:
        print(markdown_table())
        return 0
    for prm in PARAMS:
        unit = f" [{prm.unit}]" if prm.unit else ""
        print(f"{prm.key}{unit} = {prm.default!r}  ({prm.range_text()})  -> params/{prm.column}\n    {prm.help}")
    return 0
