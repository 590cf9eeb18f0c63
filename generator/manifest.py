"""A corpus folder's ``manifest.json``: bookkeeping during a sweep, verification and summaries after.

The manifest is the corpus's index (in the spirit of MosaicML streaming's ``index.json``): the
normalised sweep config and its SHA-256, the generator version, and every shard with its record index
range, record count, byte size and SHA-256, plus every failed record and skipped point with its reason.
It is rewritten atomically (unique temporary name, then ``os.replace``) as shards complete, and a last
time with ``"complete": true``.  A resumed sweep trusts only the shards it lists.  Its bytes do not
depend on the backend or the number of workers (no timings, no host names, sorted lists).

This module is storage only: it never imports the physics.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from .errors import ConfigError
from .shards import TMP_PREFIX, atomic_path, file_sha256

MANIFEST = "manifest.json"
FILE_TYPE = "faultgen-manifest"
MANIFEST_VERSION = 1
SHARD_PATTERN = "shard-*.h5"


def shard_name(index: int) -> str:
    return f"shard-{index:05d}.h5"


def temp_files(folder: Path) -> list[Path]:
    return sorted(p for p in Path(folder).glob(TMP_PREFIX + "*"))


def our_files(folder: Path) -> list[Path]:
    """The files a sweep writes into its folder (shards and temporaries), the manifest aside."""
    folder = Path(folder)
    return sorted(set(folder.glob(SHARD_PATTERN)) | set(temp_files(folder)))


def read(folder: str | Path) -> dict | None:
    """The folder's manifest, or None when there is none; ConfigError when it is unreadable."""
    path = Path(folder) / MANIFEST
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(doc, dict) or doc.get("file_type", FILE_TYPE) != FILE_TYPE \
            or not isinstance(doc.get("shards"), list):
        raise ConfigError(f"{path}: not a faultgen manifest")
    return doc


def write(folder: str | Path, doc: Mapping[str, Any]) -> Path:
    path = Path(folder) / MANIFEST
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    return path


class Book:
    """What a running sweep knows: done shards and failures; ``write`` publishes it as the manifest."""

    def __init__(self, folder: Path, config: dict, config_sha256: str, version: str, plan):
        self.folder = Path(folder)
        self.config = config
        self.sha = config_sha256
        self.version = version
        self.plan = plan
        self.shards: dict[int, dict] = {}
        self._failed: dict[int, dict] = {}  # record index -> entry

    @property
    def failed(self) -> list[dict]:
        return [self._failed[i] for i in sorted(self._failed)]

    @property
    def n_records(self) -> int:
        return sum(s.get("records", 0) for s in self.shards.values())

    def adopt(self, old: Mapping[str, Any]) -> int:
        """Take over the shards of an earlier run whose files are still there with their size."""
        for entry in old.get("shards", []):
            path = self.folder / entry["file"]
            if path.is_file() and path.stat().st_size == entry.get("bytes"):
                self.shards[entry["index"]] = dict(entry)  # else gone or changed since: simulate it again
        for entry in old.get("empty_shards", []):
            self.shards[entry["index"]] = dict(entry, file=None)
        for fail in old.get("failed", []):
            shard = fail.get("shard_index")
            if shard in self.shards:
                self._failed[fail["record_index"]] = dict(fail)
        return len(self.shards)

    def add(self, res: Mapping[str, Any]) -> None:
        index = res["index"]
        for fail in res["failed"]:
            i = fail["record_index"]
            self._failed[i] = {"record_index": i, "shard_index": index, "reason": fail["reason"],
                               "params": self.plan.point_of(i)}
        if res["published"]:
            self.shards[index] = {"index": index, "file": res["file"], "records": res["records"],
                                  "record_start": res["record_start"], "record_stop": res["record_stop"],
                                  "bytes": res["bytes"], "sha256": res["sha256"],
                                  "failed": [f["record_index"] for f in res["failed"]]}

    def document(self, complete: bool) -> dict:
        plan = self.plan
        return {
            "file_type": FILE_TYPE,
            "manifest_version": MANIFEST_VERSION,
            "generator_version": self.version,
            "complete": complete,
            "name": plan.spec.name,
            "config_sha256": self.sha,
            "config": self.config,
            "swept_keys": list(plan.spec.swept_keys),
            "fs_hz": plan.fs_hz,
            "length": plan.length,
            "records_planned": plan.n_records,
            "records": self.n_records,
            "shard_size": plan.spec.shard_size,
            "shards_planned": plan.n_shards,
            "shards": [self.shards[i] for i in sorted(self.shards) if self.shards[i]["file"] is not None],
            "empty_shards": [{k: v for k, v in self.shards[i].items() if k in ("index", "record_start",
                                                                              "record_stop", "failed")}
                             for i in sorted(self.shards) if self.shards[i]["file"] is None],
            "failed": self.failed,
            "skipped": plan.skipped,
        }

    def write(self, complete: bool) -> None:
        write(self.folder, self.document(complete))


# ---------------------------------------------------------------------------------------------------
# verification and summaries (faultgen inspect)
# ---------------------------------------------------------------------------------------------------

def verify(folder: str | Path) -> list[str]:
    """Problems of a corpus folder against its manifest, one line each naming the shard (empty: OK)."""
    folder = Path(folder)
    try:
        doc = read(folder)
    except ConfigError as exc:
        return [f"corrupted: {MANIFEST} ({exc})"]
    if doc is None:
        return [f"missing: {MANIFEST} (not a finished sweep folder)"]
    problems = []
    listed = set()
    for entry in doc["shards"]:
        name = entry["file"]
        listed.add(name)
        path = folder / name
        if not path.is_file():
            problems.append(f"missing: {name}")
            continue
        size, want = path.stat().st_size, entry.get("bytes")
        if want is not None and size < want:
            problems.append(f"truncated: {name} ({size} of {want} bytes)")
            continue
        if want is not None and size != want:
            problems.append(f"corrupted: {name} ({size} bytes, the manifest says {want})")
            continue
        if entry.get("sha256") and file_sha256(path) != entry["sha256"]:
            problems.append(f"corrupted: {name} (sha256 differs from the manifest)")
            continue
        try:
            count = _record_count(path)
        except Exception as exc:  # noqa: BLE001 - any unreadable file is a corrupted shard
            problems.append(f"corrupted: {name} (unreadable: {exc})")
            continue
        if count != entry.get("records", count):
            problems.append(f"corrupted: {name} ({count} records, the manifest says {entry['records']})")
    for path in sorted(folder.glob("*.h5")):
        if path.name not in listed:
            problems.append(f"extra: {path.name} (not in the manifest)")
    for path in temp_files(folder):
        problems.append(f"extra: {path.name} (temporary file of an interrupted write)")
    if not doc.get("complete", True):
        done = len(doc["shards"]) + len(doc.get("empty_shards", []))
        problems.append(f"incomplete: {done} of {doc.get('shards_planned')} shards "
                        "(rerun the same faultgen sweep command to finish)")
    return problems


def _record_count(path: Path) -> int:
    import h5py

    with h5py.File(path, "r") as f:
        return int(f["label"].shape[0])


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
        from .shards import read_records

        try:
            meta = read_records(path, signals=False)
        except Exception as exc:  # noqa: BLE001
            self.unreadable.append(f"{path.name} ({' '.join(str(exc).split())})")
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
        from .params import PARAMS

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
    path = Path(path)
    if path.is_dir():
        summary = Summary(path, "corpus")
        doc = read(path)
        summary.manifest = doc
        if doc is not None:
            files = [path / e["file"] for e in doc["shards"]]
            files = [f for f in files if f.is_file()]
        else:
            files = sorted(path.glob("*.h5"))
        for f in files:
            summary.add_file(f)
        return summary
    if not path.exists():
        raise ConfigError(f"{path}: no such file or folder")
    summary = Summary(path, "shard")
    summary.add_file(path)
    if summary.unreadable:
        raise ConfigError(f"{path}: not a readable faultgen records file ({summary.unreadable[0]})")
    return summary
