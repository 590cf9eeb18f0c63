"""The record index: a CSV file describing a folder of real records, one row per record.

Columns (header names; order free):

=============  ========  ================================================================================
``path``       required  the record file, relative to the index file's folder (or absolute)
``label``      required  its class (``normal``, ``outer_race``, ``inner_race``, ``ball``)
``fs_hz``      required  sample rate of the file, Hz
``speed_rpm``  required  shaft speed during the record, rpm
``variable``   optional  the array inside the file (see :mod:`generator.realdata.readers`); empty: the
                         file's only signal
``channel``    optional  the sensor's name (``DE``, ``FE``, ``acc_x`` ...), kept as metadata
``scale``      optional  factor to m/s^2 (9.80665 for a record in g); empty: 1
``group``      optional  what records share a physical specimen (one bearing, one run): splits keep a
                         group together
``bearing``    optional  a bearing preset name (:data:`generator.bearing.PRESETS`) or a TOML file
                         (relative to the index's folder): a faultgen config whose ``[bearing]`` table
                         gives the geometry, or the sweep config of the training corpus (its
                         ``[static]`` bearing keys); empty: unknown
=============  ========  ================================================================================

Further columns are kept as per-record metadata (numbers where every row holds a number), for example
the ``record`` number that ``faultgen evaluate --records`` selects.  Registries of known datasets
(:mod:`generator.realdata.cwru`) produce rows; :class:`generator.realdata.source.IndexSource` reads them.
Faults name the index file and the row as a spreadsheet shows it (the header is row 1).  Each row's rate,
speed and scale are checked against physical bounds here (:mod:`generator.realdata.checks`); the files and
signals when they are read (:class:`generator.realdata.source.IndexSource`).
"""

from __future__ import annotations

import csv
import io
import math
import os
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable, Mapping, Sequence, TextIO

from ..errors import ConfigError, warn
from .checks import check_row

COLUMNS = ("path", "label", "fs_hz", "speed_rpm", "variable", "channel", "scale", "group", "bearing")
REQUIRED = ("path", "label", "fs_hz", "speed_rpm")
G = 9.80665
"""Standard gravity, m/s^2: the ``scale`` of a record in g."""


@dataclass(frozen=True)
class IndexRow:
    """One record of an index (see the module docstring for the fields)."""

    path: str
    label: str
    fs_hz: float
    speed_rpm: float
    variable: str | None = None
    channel: str | None = None
    scale: float = 1.0
    group: str | None = None
    bearing: str | None = None
    extra: Mapping[str, object] = field(default_factory=dict)
    where: str = ""  # "index.csv row 3", for messages

    def file(self, base: Path) -> Path:
        p = Path(self.path)
        return p if p.is_absolute() else base / p

    def cells(self) -> dict[str, object]:
        out = {name: getattr(self, name) for name in COLUMNS}
        out.update(self.extra)
        return out


@dataclass
class RecordIndex:
    """Rows and the folder their relative paths start from; ``name`` is what messages call it."""

    rows: list[IndexRow]
    base: Path
    name: str = "index"

    def __len__(self) -> int:
        return len(self.rows)

    def select(self, column: str, values: Iterable) -> "RecordIndex":
        """The rows whose ``column`` (``record``, ``group``, any extra column) is one of ``values``."""
        wanted = {str(v) for v in values}
        if self.rows and not any(column in r.extra or column in COLUMNS for r in self.rows):
            raise ConfigError(f"{self.name}: no {column!r} column to select by")
        rows = [r for r in self.rows if str(r.cells().get(column)) in wanted]
        return RecordIndex(rows, self.base, self.name)

    def select_records(self, records: Iterable | None) -> "RecordIndex":
        """The rows whose ``record`` column is one of ``records`` (None: every row): whole numbers, ranges
        of them (``105-108``, both ends included) or either joined by commas, as ``--records`` takes them; a
        ConfigError naming the index when none is left."""
        ranges = None if records is None else record_ranges(records)
        if ranges is None:
            return self._nonempty(self, None)
        if self.rows and not any("record" in r.extra for r in self.rows):
            raise ConfigError(f"{self.name}: no 'record' column to select by")
        rows = [r for r in self.rows
                if any(lo <= n <= hi for n in _whole(r.extra.get("record")) for lo, hi, _ in ranges)]
        return self._nonempty(RecordIndex(rows, self.base, self.name), records)

    def drop_duplicates(self, warn=None) -> "RecordIndex":
        """The rows without the later ones of any record listed twice (the same array of the same file,
        whatever its label or channel), and one line to ``warn`` naming them; the rows themselves when
        there are none (:func:`generator.realdata.checks.refuse_or_drop`)."""
        from .checks import refuse_or_drop

        keep = refuse_or_drop(self.rows, record_keys(self), self.name, drop=True, warn=warn)
        return self if len(keep) == len(self.rows) else RecordIndex([self.rows[i] for i in keep], self.base, self.name)

    def _nonempty(self, idx: "RecordIndex", records) -> "RecordIndex":
        if not idx.rows:
            raise ConfigError(f"{self.name}: no records" + (" with those record numbers" if records is not None else ""))
        return idx


def record_keys(index: RecordIndex, variables: Sequence[str | None] | None = None) -> list[tuple[str, str]]:
    """What makes each row one record (:func:`generator.realdata.checks.record_key`): its file and the array
    read from it, ``variables`` where the caller resolved them, else the row's ``variable`` resolved from the
    file's headers for rows whose files repeat (an empty cell reads the file's one signal)."""
    import collections

    from .checks import record_key
    from .readers import inspect

    files = [r.file(index.base) for r in index.rows]
    if variables is None:
        counts = collections.Counter(os.path.realpath(f) for f in files)
        variables = []
        for r, f in zip(index.rows, files):
            var = r.variable
            if counts[os.path.realpath(f)] > 1:
                try:
                    var = inspect(f, r.variable)[0]
                except ConfigError as exc:
                    raise ConfigError(f"{r.where}: {exc}") from None
            variables.append(var)
    return [record_key(f, v) for f, v in zip(files, variables)]


def record_ranges(specs: Iterable) -> list[tuple[int, int, bool]] | None:
    """``--records`` values (``["105", "106-108", "3001,3002"]``) as (low, high, a range?) triples, both
    ends included; ``["all"]`` is None (every record).  The one reader of them, for an index's ``record``
    column and for the CWRU registry (:func:`generator.realdata.cwru.parse_records`)."""
    parts = [p.strip() for spec in specs for p in str(spec).split(",") if p.strip()]
    if parts == ["all"]:
        return None
    out = []
    for part in parts:
        is_range = part.find("-") > 0  # "-5" is a (negative) number
        lo, _, hi = part.partition("-") if is_range else (part, "", part)
        try:
            out.append((int(lo), int(hi), is_range))
        except ValueError:
            raise ConfigError(f"--records {part}: not a record number or range (e.g. 105 or 105-108)") from None
    return out


def _whole(cell) -> list[int]:
    """[the cell as a whole number], or [] when it is none (blank, a name)."""
    try:
        return [int(str(cell).strip())]
    except ValueError:
        return []


def _number(where: str, name: str, text: str, positive: bool = True) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{where}: {name} {text!r} is not a number") from None
    if not math.isfinite(value) or (positive and value <= 0) or value == 0:
        raise ConfigError(f"{where}: {name} {text!r} must be a finite {'positive ' if positive else 'non-zero '}number")
    return value


def _typed(values: list[str]) -> list:
    """A metadata column as ints or floats where every non-empty cell is one, else as given."""
    for kind in (int, float):
        try:
            return [None if v == "" else kind(v) for v in values]
        except ValueError:
            continue
    return [None if v == "" else v for v in values]


def parse_index(text: str, base: Path, name: str = "index") -> RecordIndex:
    """A :class:`RecordIndex` from CSV text (``name`` is used in messages)."""
    reader = csv.reader(io.StringIO(text))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise ConfigError(f"{name}: empty index (needs a header with {', '.join(REQUIRED)})") from None
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise ConfigError(f"{name}: no {missing[0]!r} column (the header needs {', '.join(REQUIRED)})")
    dupes = sorted({h for h in header if header.count(h) > 1})
    if dupes:
        raise ConfigError(f"{name}: column {dupes[0]!r} appears twice")
    raw: list[tuple[str, dict[str, str]]] = []
    for lineno, cells in enumerate(reader, start=2):
        if not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
            continue
        where = f"{name} row {lineno}"
        if len(cells) != len(header):
            raise ConfigError(f"{where}: {len(cells)} cells, the header has {len(header)}")
        raw.append((where, {h: c.strip() for h, c in zip(header, cells)}))
    extra_names = [h for h in header if h not in COLUMNS]
    extras = {h: _typed([cells[h] for _, cells in raw]) for h in extra_names}
    rows = []
    for i, (where, c) in enumerate(raw):
        for col in ("path", "label"):
            if not c[col]:
                raise ConfigError(f"{where}: empty {col}")
        row = IndexRow(
            path=c["path"], label=c["label"],
            fs_hz=_number(where, "fs_hz", c["fs_hz"]), speed_rpm=_number(where, "speed_rpm", c["speed_rpm"]),
            variable=c.get("variable") or None, channel=c.get("channel") or None,
            scale=_number(where, "scale", c["scale"], positive=False) if c.get("scale") else 1.0,
            group=c.get("group") or None, bearing=c.get("bearing") or None,
            extra={h: extras[h][i] for h in extra_names}, where=f"{where} ({c['path']})")
        check_row(row)  # rate, speed and scale within physical bounds (generator.realdata.checks)
        rows.append(row)
    return RecordIndex(rows, base, name)


def read_index(path: str | Path, text_filter=None) -> RecordIndex:
    """Read an index file; relative record paths start from its folder.  ``text_filter(text, name)``, if
    given, rewrites the CSV text before it is parsed (``faultgen adapt`` drops the label columns there)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # -sig: Excel's "CSV UTF-8" starts with a byte-order mark
    except FileNotFoundError:
        raise ConfigError(f"{path}: index file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not a readable index file ({type(exc).__name__})") from None
    if "\x00" in text:
        raise ConfigError(f"{path}: not a text file (it holds NUL bytes): a record index is a CSV file")
    if text_filter is not None:
        text = text_filter(text, str(path))
    return parse_index(text, path.resolve().parent, name=str(path))


def write_index(rows: Sequence[IndexRow], out: TextIO) -> None:
    """Write rows as CSV: the standard columns, then the extra columns of the first row, in order."""
    extra: list[str] = []
    for r in rows:
        extra += [k for k in r.extra if k not in extra]
    w = csv.writer(out, lineterminator="\n")
    w.writerow(list(COLUMNS) + extra)
    for r in rows:
        cells = r.cells()
        w.writerow(["" if cells.get(k) is None else _cell(cells.get(k)) for k in list(COLUMNS) + extra])


def _cell(v) -> str:
    if isinstance(v, float):
        return repr(v) if not v.is_integer() else f"{v:.1f}"
    return str(v)


def rebase(rows: Sequence[IndexRow], base: Path) -> list[IndexRow]:
    """Rows with their paths, and bearing cells that are absolute file paths, made relative to the folder
    ``base`` (``../`` where needed; symlinks kept)."""
    base_abs = os.path.abspath(base)

    def rel(p: str) -> str:
        return Path(os.path.relpath(os.path.abspath(p), base_abs)).as_posix()

    return [replace(r, path=rel(r.path), bearing=rel(r.bearing) if r.bearing and os.path.isabs(r.bearing)
                    else r.bearing) for r in rows]


def absolute_rows(index: RecordIndex) -> list[IndexRow]:
    """The rows of ``index`` with absolute paths (and bearing files, where a cell names one)."""
    from ..bearing import PRESETS

    def bearing(b: str | None) -> str | None:
        if not b or b in PRESETS or os.path.isabs(b):
            return b
        return os.path.abspath(index.base / b)

    return [replace(r, path=os.path.abspath(r.file(index.base)), bearing=bearing(r.bearing)) for r in index.rows]


def combined(first: RecordIndex, second: RecordIndex) -> RecordIndex:
    """The rows of ``first`` then ``second`` (paths made absolute; the extra columns of both, empty where a
    row has none); a record listed in both is a ConfigError naming the pair
    (:func:`generator.realdata.checks.refuse_or_drop`)."""
    from .checks import refuse_or_drop

    rows = absolute_rows(first) + absolute_rows(second)
    names = list(dict.fromkeys(k for r in rows for k in r.extra))
    rows = [replace(r, extra={k: r.extra.get(k) for k in names}) for r in rows]
    out = RecordIndex(rows, Path("/"), name=first.name)
    try:
        refuse_or_drop(out.rows, record_keys(out), out.name, drop=False)
    except ConfigError as exc:  # the hint of a command that reads an index does not apply to one being written
        raise ConfigError(str(exc).replace("(--drop-duplicates keeps the first)",
                                           f"({first.name} lists it already)")) from None
    return out


def appended_text(earlier: str | Path, index: RecordIndex) -> str:
    """The text of the index file ``earlier`` with the rows of ``index`` after its own, which are kept byte for
    byte (their cells as written, ``050`` stays ``050``; its header, line ends and any byte-order mark too): the
    new rows in its header's columns, paths relative to its folder.  A column the new rows fill that its header
    lacks is a ConfigError naming it."""
    earlier = Path(earlier)
    text = earlier.read_bytes().decode("utf-8")  # not read_text: its newline translation would turn CRLF to LF
    header = [h.strip() for h in next(csv.reader(io.StringIO(text.lstrip("\ufeff"))), [])]
    rows = rebase(absolute_rows(index), earlier.resolve().parent)
    for r in rows:
        for name, value in r.cells().items():
            if name not in header and value is not None and not (name == "scale" and value == 1.0):
                raise ConfigError(f"--append: {earlier} has no {name!r} column, which the new rows fill "
                                  f"({r.where or r.path}): write a new index, or append rows of its columns")
    newline = "\r\n" if "\r\n" in text else "\n"
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator=newline)
    for r in rows:
        cells = r.cells()
        w.writerow(["" if cells.get(k) is None else _cell(cells.get(k)) for k in header])
    if text and not text.endswith(("\n", "\r")):
        text += newline
    return text + buf.getvalue()


def index_text(index: RecordIndex, folder: str | Path | None = None) -> str:
    """The CSV text of ``index``: paths relative to ``folder`` (None: absolute)."""
    rows = absolute_rows(index)
    buf = io.StringIO()
    write_index(rows if folder is None else rebase(rows, Path(folder)), buf)
    return buf.getvalue()


def publish_index(index: RecordIndex, out: str | Path) -> Path:
    """Write ``index`` to ``out`` as CSV, atomically, with paths relative to ``out``'s folder (what
    ``faultgen cwru index --out`` and ``faultgen index --out`` write)."""
    from ..io.atomic import atomic_path

    out = Path(out)
    text = index_text(index, out.resolve().parent)
    with atomic_path(out) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return out


def resolve_bearing(spec: str | None, base: Path, where: str = ""):
    """The :class:`generator.bearing.Bearing` of an index's ``bearing`` cell (None when empty): a preset's
    name, a faultgen TOML file with a ``[bearing]`` table, or a sweep config (the corpus's own: the bearing
    keys of its ``[static]`` table)."""
    from ..bearing import PRESETS
    from ..bearing import resolve_bearing as from_config

    if not spec:
        return None
    if spec in PRESETS:
        return PRESETS[spec]
    path = Path(spec) if Path(spec).is_absolute() else base / spec
    if not path.is_file():
        raise ConfigError(f"{where}: bearing {spec!r} is neither a preset ({', '.join(PRESETS)}) nor a file")
    from ..config import build, read_toml

    try:
        doc = read_toml(path)
        if "static" in doc or "sweep" in doc:  # a sweep config (the corpus's own): its fixed bearing keys
            sweep = doc.get("sweep", {})
            if "bearing" in sweep or any("bearing" in case for case in sweep.get("cases", [])):
                raise ConfigError("its bearing keys vary in [sweep]: name one bearing (a preset or a [bearing] file)")
            doc = {"bearing": doc.get("static", {}).get("bearing", {})}
            if not doc["bearing"]:
                raise ConfigError("its [static] table gives no bearing keys (bearing.preset or the bearing's "
                                  "dimensions), so it names no bearing")
        elif not doc.get("bearing"):
            raise ConfigError(f"no [bearing] table (has {', '.join(f'[{k}]' for k in doc) or 'nothing'}): "
                              "give bearing.preset or the bearing's dimensions")
        else:
            doc = {"bearing": doc["bearing"]}
        with warnings.catch_warnings(record=True) as said:  # a derived dimension is said naming the file
            warnings.simplefilter("always")
            bearing = from_config(build(doc))
        for w in said:
            warn(f"bearing file {spec}: {w.message}")  # once per file, not per row naming it
        return bearing
    except ConfigError as exc:
        raise ConfigError(f"{where}: bearing file {spec}: {exc}") from None
