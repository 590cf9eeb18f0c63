"""Counts over the records of a shard or corpus folder, from metadata only (``faultgen inspect``)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .manifest import loose_shards, read_manifest
from .records import read_records

SKIP_COLUMNS = ("seed", "record_index")


@dataclass
class Summary:
    """Counts over the records of a shard or corpus (metadata only: signals are never read)."""

    path: Path
    kind: str  # "corpus" or "shard"
    n_records: int = 0
    n_files: int = 0
    bytes: int = 0
    fs_hz: set = field(default_factory=set)
    shapes: set = field(default_factory=set)
    channels: set = field(default_factory=set)
    classes: Counter = field(default_factory=Counter)
    class_names: list[str] = field(default_factory=list)  # the files' class order
    columns: dict[str, list] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    unreadable: list[str] = field(default_factory=list)
    manifest: dict | None = None

    def add_file(self, path: Path) -> None:
        try:
            meta = read_records(path, signals=False)
        except ConfigError as exc:
            self.unreadable.append(f"{path.name} ({str(exc).split(': ', 1)[-1]})")
            return
        self.n_files += 1
        self.bytes += path.stat().st_size
        n = len(meta["label"])
        self.n_records += n
        self.fs_hz.add(meta["fs_hz"])
        self.shapes.add(tuple(meta["shape"][1:]))
        self.channels.add(tuple(meta["channels"]))
        classes = meta["classes"]
        self.class_names += [c for c in classes if c not in self.class_names]
        self.classes.update(classes[int(i)] for i in meta["label"])
        for name, values in meta["params"].items():
            self.columns.setdefault(name, []).extend(v.item() if hasattr(v, "item") else v for v in values)
            self.units[name] = meta["units"].get(name, "")

    def varying(self) -> dict[str, Counter]:
        """Registry columns whose value differs between records -> Counter of values."""
        from ..params import PARAMS

        registry = [p.column for p in PARAMS]
        out = {}
        for name in registry:  # registry order
            if name in SKIP_COLUMNS or name not in self.columns:
                continue
            counts = Counter(_key(v) for v in self.columns[name])
            if len(counts) > 1:
                out[name] = counts
        return out


def _key(value: Any) -> Any:
    if isinstance(value, float):
        return "unset" if value != value else round(value, 9)
    return value


def summarize(path: str | Path) -> Summary:
    """Summary of a corpus folder (the shards its manifest lists, else every ``*.h5``) or of one file;
    one file that cannot be read raises ConfigError naming it."""
    path = Path(path)
    if path.is_dir():
        summary = Summary(path, "corpus")
        doc = read_manifest(path)
        summary.manifest = doc
        if doc is not None:
            files = [path / e["file"] for e in doc["shards"]]
            files = [f for f in files if f.is_file()]
        else:
            files = loose_shards(path)  # a folder of neither: one line, as train says it
        for f in files:
            summary.add_file(f)
        return summary
    if not path.exists():
        raise ConfigError(f"{path}: no such file or folder")
    summary = Summary(path, "shard")
    read_records(path, signals=False)  # a damaged or foreign file: one line naming it
    summary.add_file(path)
    return summary
