"""A corpus folder's ``manifest.json``: the one writer (during a sweep), reading and verification.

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
import warnings
from pathlib import Path
from typing import Any, Callable, Mapping

from ..errors import ConfigError, warn
from .atomic import TMP_PREFIX, atomic_path, temp_files
from .hashing import file_sha256

MANIFEST = "manifest.json"
FILE_TYPE = "faultgen-manifest"
LIVES_FILE_TYPE = "faultgen-lives"
"""The ``file_type`` of a file of simulated lives (:mod:`generator.life.trajectory` writes them), which a
shard of a corpus of lives is: defined here, where a manifest's shards are counted, for the readers below
``generator.life``."""
MANIFEST_VERSION = 1
SHARD_PATTERN = "shard-*.h5"
HEADER_KEYS = ("name", "config_sha256", "config", "swept_keys", "fs_hz", "length", "records_planned",
               "shard_size", "shards_planned", "skipped")
"""What a :class:`ManifestLedger` is told up front (the plan's side of the manifest)."""


def shard_name(index: int) -> str:
    return f"shard-{index:05d}.h5"


def sweep_files(folder: Path) -> list[Path]:
    """The files a sweep writes into its folder (shards and temporaries), the manifest aside."""
    folder = Path(folder)
    return sorted(set(folder.glob(SHARD_PATTERN)) | set(temp_files(folder)))


def loose_shards(folder: Path) -> list[Path]:
    """A folder's ``*.h5`` files without a manifest (shards copied by hand, a folder of records), temporaries
    of an unfinished write left out; a ConfigError naming the folder when there is none."""
    files = sorted(p for p in Path(folder).glob("*.h5") if not p.name.startswith(TMP_PREFIX))
    if not files:
        raise ConfigError(f"{folder}: no shards (no manifest.json and no *.h5 files)")
    return files


def read_manifest(folder: str | Path) -> dict | None:
    """The folder's manifest, or None when there is none; ConfigError (one line naming the manifest file and,
    where it is one, the entry) when it is unreadable or not shaped as :class:`ManifestLedger` writes it.
    Every reader goes through here or :func:`parse_manifest` (sweep resume, inspect, verify, a corpus
    snapshot: :func:`generator.io.snapshot.open_corpus`), so that a reader can index the entries without
    checking them again."""
    path = Path(folder) / MANIFEST
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return None
    return parse_manifest(raw, path)


def parse_manifest(raw: bytes, path: Path) -> dict:
    """The manifest held by the bytes ``raw`` (read from ``path``, which messages name), checked as
    :func:`read_manifest` says."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:  # a binary or other-encoded file fails here, not in json
        raise ConfigError(f"{path}: not a faultgen manifest (not UTF-8 text)") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(doc, dict) or doc.get("file_type", FILE_TYPE) != FILE_TYPE \
            or not isinstance(doc.get("shards"), list):
        raise ConfigError(f"{path}: not a faultgen manifest")
    problem = _shape_problem(doc)
    if problem:
        raise ConfigError(f"{path}: {problem}")
    return doc


# the manifest's shape: what each key holds ("count": a whole number >= 0), required keys per kind of entry
_COUNT, _NUMBER, _SHA = "count", "number", "sha256"
_TOP = {"complete": bool, "name": str, "config_sha256": str, "generator_version": str, "config": dict,
        "swept_keys": list, "fs_hz": _NUMBER, "length": _COUNT, "records": _COUNT, "records_planned": _COUNT,
        "shard_size": _COUNT, "shards_planned": _COUNT, "shards": list, "empty_shards": list, "failed": list,
        "skipped": list}
_ENTRIES = {  # list key -> (what one entry is called, its required keys, its optional keys)
    "shards": ("shard entry", {"index": _COUNT, "file": "file", "records": _COUNT, "record_start": _COUNT,
                               "record_stop": _COUNT, "bytes": _COUNT, "sha256": _SHA}, {"failed": list}),
    "empty_shards": ("empty shard entry", {"index": _COUNT, "record_start": _COUNT, "record_stop": _COUNT},
                     {"failed": list}),
    "failed": ("failed entry", {"record_index": _COUNT, "reason": str}, {"shard_index": _COUNT, "params": dict}),
    "skipped": ("skipped entry", {"point": _COUNT, "reason": str}, {"params": dict}),
}
_NAMES = {dict: "an object", list: "a list", str: "a text", bool: "true/false", type(None): "null"}


def _what(value: Any) -> str:
    shown = json.dumps(value) if isinstance(value, (str, int, float)) else _NAMES.get(type(value), type(value).__name__)
    return shown if len(shown) <= 40 else shown[:37] + "..."


def _type_problem(value: Any, kind: Any) -> str | None:
    """Why ``value`` is not of ``kind`` (a Python type or one of the names above), else None."""
    if kind == _COUNT:
        ok = isinstance(value, int) and not isinstance(value, bool) and value >= 0
        return None if ok else f"is {_what(value)}, not a whole number"
    if kind == _NUMBER:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        return None if ok else f"is {_what(value)}, not a number"
    if kind == _SHA:
        ok = isinstance(value, str) and len(value) == 64 and all(c in "0123456789abcdef" for c in value)
        return None if ok else f"is {_what(value)}, not a sha256 (64 hex digits)"
    if kind == "file":
        ok = isinstance(value, str) and value not in ("", ".", "..") and "/" not in value and "\\" not in value
        return None if ok else f"is {_what(value)}, not a file name in the corpus folder"
    if not isinstance(value, kind):
        return f"is {_what(value)}, not {_NAMES[kind]}"
    return None


def _shape_problem(doc: Mapping[str, Any]) -> str | None:
    """The first way ``doc`` differs from the shape :class:`ManifestLedger` writes (one phrase), else None."""
    for key, kind in _TOP.items():
        if key in doc:
            why = _type_problem(doc[key], kind)
            if why:
                return f"'{key}' {why}"
    indices: dict[int, str] = {}
    files: set[str] = set()
    for key, (called, required, optional) in _ENTRIES.items():
        for i, entry in enumerate(doc.get(key, [])):
            if not isinstance(entry, dict):
                return f"{called} {i} is {_what(entry)}, not an object"
            for field_, kind in required.items():
                if field_ not in entry:
                    return f"{called} {i} has no '{field_}'"
            for field_, kind in {**required, **optional}.items():
                why = _type_problem(entry[field_], kind) if field_ in entry else None
                if why:
                    return f"{called} {i}: '{field_}' {why}"
            if key in ("shards", "empty_shards"):
                if entry["record_stop"] < entry["record_start"]:
                    return f"{called} {i}: 'record_stop' is below 'record_start'"
                if entry["index"] in indices:
                    return f"{called} {i} repeats shard index {entry['index']} (of {indices[entry['index']]})"
                indices[entry["index"]] = f"{called} {i}"
            if key == "shards":
                if entry["file"] in files:
                    return f"{called} {i} repeats the file {entry['file']}"
                files.add(entry["file"])
    # the totals a reader trusts agree with the entries they sum (a hand-edited manifest)
    listed = sum(e["records"] for e in doc.get("shards", []))
    if "records" in doc and doc["records"] != listed:
        return f"'records' is {doc['records']}, its shard entries hold {listed}"
    if doc.get("complete") and "shards_planned" in doc:
        n = len(doc.get("shards", [])) + len(doc.get("empty_shards", []))
        if n != doc["shards_planned"]:
            return f"marked complete with {n} of its {doc['shards_planned']} planned shards listed"
    return None


def incomplete_note(doc: Mapping[str, Any] | None) -> str | None:
    """``"manifest.json is incomplete (N of M records)"`` for a manifest not marked complete, else None."""
    if doc is None or doc.get("complete", True):
        return None
    return f"{MANIFEST} is incomplete ({doc.get('records', '?')} of {doc.get('records_planned', '?')} records)"


class IncompleteCorpusWarning(UserWarning):
    """A corpus folder whose sweep has not finished: its manifest lists fewer records than planned."""


def warn_if_incomplete(folder: str | Path, doc: Mapping[str, Any] | None) -> None:
    """Warn (one line) that ``folder``'s manifest is incomplete; nothing for a complete or no manifest."""
    warn_incomplete(folder, doc, stacklevel=4)


def warn_incomplete(folder: str | Path, doc: Mapping[str, Any] | None, stacklevel: int = 3) -> None:
    note = incomplete_note(doc)
    if note:
        warnings.warn(IncompleteCorpusWarning(f"{Path(folder) / note}: the sweep has not finished "
                                              "(rerun the same faultgen sweep command to finish it)"),
                      stacklevel=stacklevel)


def refuse_incomplete(paths, allow: bool = False) -> None:
    """ConfigError naming the first corpus folder among ``paths`` whose manifest is incomplete, unless
    ``allow`` (then a one-line warning each, from the dataset that reads it)."""
    for path in [paths] if isinstance(paths, (str, Path)) else paths:
        path = Path(path)
        note = incomplete_note(read_manifest(path)) if path.is_dir() else None
        if note and not allow:
            raise ConfigError(f"{path / note}; finish the sweep (rerun the same faultgen sweep command) "
                              "or pass --allow-incomplete to use the records written so far")


def _write(folder: Path, doc: Mapping[str, Any]) -> Path:
    """Write ``doc`` as ``folder``'s manifest atomically, unless the manifest there holds these bytes already."""
    path = Path(folder) / MANIFEST
    text = json.dumps(doc, indent=1) + "\n"
    try:
        if path.read_bytes() == text.encode("utf-8"):
            return path
    except OSError:
        pass
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def _changed(path: Path, entry: Mapping[str, Any]) -> str | None:
    """How the file at ``path`` differs from its manifest entry (missing, size, sha256), else None."""
    if not path.is_file():
        return "listed in the manifest but missing"
    size, want = path.stat().st_size, entry["bytes"]
    if size < want:
        return f"cut short ({size} of {want} bytes)"
    if size != want:
        return f"{size} bytes, the manifest says {want}"
    if file_sha256(path) != entry["sha256"]:
        return "its bytes differ from the manifest's sha256"
    return None


class ManifestLedger:
    """The shards and failures a sweep has finished; :meth:`write` publishes them as the manifest.

    ``header`` holds :data:`HEADER_KEYS` (what the plan knows before any record is simulated);
    ``point_of(record_index)`` gives a failed record's swept parameters.
    """

    def __init__(self, folder: Path, header: Mapping[str, Any], version: str,
                 point_of: Callable[[int], dict] = lambda i: {}):
        missing = [k for k in HEADER_KEYS if k not in header]
        if missing:
            raise ValueError(f"manifest header lacks {', '.join(missing)}")
        self.folder = Path(folder)
        self.header = dict(header)
        self.version = version
        self.point_of = point_of
        self.shards: dict[int, dict] = {}
        self._failed: dict[int, dict] = {}  # record index -> entry

    @property
    def failed(self) -> list[dict]:
        return [self._failed[i] for i in sorted(self._failed)]

    @property
    def n_records(self) -> int:
        return sum(s.get("records", 0) for s in self.shards.values())

    def adopt(self, old: Mapping[str, Any]) -> int:
        """Take over the shards of an earlier run (``old``: its manifest, from :func:`read_manifest`) whose
        files are still there with their bytes: size, then sha256 (a resume reads every listed shard once).
        A listed shard that is missing, cut short or changed is left to simulate again, with one warning line
        naming it.  Returns the number of shards taken over."""
        for entry in old.get("shards", []):
            path = self.folder / entry["file"]
            problem = _changed(path, entry)
            if problem is None:
                self.shards[entry["index"]] = dict(entry)
            else:
                warn(f"{path}: {problem}; simulated again")
        for entry in old.get("empty_shards", []):
            self.shards[entry["index"]] = dict(entry, file=None)
        for fail in old.get("failed", []):
            shard = fail.get("shard_index")
            if shard in self.shards:
                self._failed[fail["record_index"]] = dict(fail)
        return len(self.shards)

    def listed(self) -> set[str]:
        """The file names of the shards this ledger lists."""
        return {s["file"] for s in self.shards.values() if s["file"] is not None}

    def add(self, res: Mapping[str, Any]) -> None:
        """Record a finished shard: ``index``, ``failed`` ([{record_index, reason}]), ``published`` and,
        when published, ``file`` (None: every record failed), ``records``, ``record_start``,
        ``record_stop``, ``bytes``, ``sha256``."""
        index = res["index"]
        for fail in res["failed"]:
            i = fail["record_index"]
            self._failed[i] = {"record_index": i, "shard_index": index, "reason": fail["reason"],
                               "params": self.point_of(i)}
        if res["published"]:
            self.shards[index] = {"index": index, "file": res["file"], "records": res["records"],
                                  "record_start": res["record_start"], "record_stop": res["record_stop"],
                                  "bytes": res["bytes"], "sha256": res["sha256"],
                                  "failed": [f["record_index"] for f in res["failed"]]}

    def add_file(self, index: int, path: Path, record_start: int, record_stop: int) -> None:
        """Record a shard file already written in the folder (no failed records)."""
        self.add({"index": index, "failed": [], "published": True, "file": Path(path).name,
                  "records": record_stop - record_start, "record_start": record_start,
                  "record_stop": record_stop, "bytes": Path(path).stat().st_size, "sha256": file_sha256(path)})

    def document(self, complete: bool) -> dict:
        h = self.header
        return {
            "file_type": FILE_TYPE,
            "manifest_version": MANIFEST_VERSION,
            "generator_version": self.version,
            "complete": complete,
            "name": h["name"],
            "config_sha256": h["config_sha256"],
            "config": h["config"],
            "swept_keys": list(h["swept_keys"]),
            "fs_hz": h["fs_hz"],
            "length": h["length"],
            "records_planned": h["records_planned"],
            "records": self.n_records,
            "shard_size": h["shard_size"],
            "shards_planned": h["shards_planned"],
            "shards": [self.shards[i] for i in sorted(self.shards) if self.shards[i]["file"] is not None],
            "empty_shards": [{k: v for k, v in self.shards[i].items() if k in ("index", "record_start",
                                                                              "record_stop", "failed")}
                             for i in sorted(self.shards) if self.shards[i]["file"] is None],
            "failed": self.failed,
            "skipped": h["skipped"],
        }

    def write(self, complete: bool) -> Path:
        """Publish the manifest (atomically); nothing is written when the folder's manifest already holds
        exactly these bytes (a finished corpus rerun: no write, so a read-only copy can be rerun)."""
        return _write(self.folder, self.document(complete))


# ---------------------------------------------------------------------------------------------------
# verification (faultgen inspect --verify)
# ---------------------------------------------------------------------------------------------------

def verify(folder: str | Path) -> list[str]:
    """Problems of a corpus folder against its manifest, one line each naming the shard (empty: OK)."""
    folder = Path(folder)
    try:
        doc = read_manifest(folder)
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
    """A shard's records: its rows, or for a shard of simulated lives its lives."""
    import h5py
    import numpy as np

    with h5py.File(path, "r") as f:
        if f.attrs.get("file_type") == LIVES_FILE_TYPE:
            return int(np.unique(f["labels"]["trajectory"][()]).size)
        return int(f["label"].shape[0])


__all__ = ["MANIFEST", "FILE_TYPE", "MANIFEST_VERSION", "SHARD_PATTERN", "HEADER_KEYS",
           "ManifestLedger", "read_manifest", "incomplete_note", "IncompleteCorpusWarning", "warn_if_incomplete",
           "refuse_incomplete", "shard_name", "sweep_files", "verify", "parse_manifest", "warn_incomplete"]
