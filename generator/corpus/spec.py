"""Sweep configs: a TOML file of static and swept registry keys -> a checked :class:`SweepSpec`.

Layout of a sweep config (every key and value is checked against :mod:`generator.params`)::

    name = "smoke"          # corpus name: default output folder datasets/<name>/
    seed = 0                # root seed of every record's generator
    repeats = 1             # records per point, each with its own seed
    shard_size = 32         # records per HDF5 shard
    on_invalid = "error"    # or "skip": impossible points are skipped and listed in the manifest
    records = 100           # random draws per grid point (only with random draws)

    [static]                # one value per key, section tables or dotted keys
    signal.fs_hz = 12000

    [sweep]                 # the axes, crossed (first varies slowest; a section's dotted keys stay together)
    operating.speed_rpm = [1730, 1750, 1797]                 # a list
    operating.radial_load_n = {start = 0, stop = 1500, num = 4}  # a range (log = true: geometric)
    signal.snr_db = {uniform = [0, 30]}                      # a random draw (also loguniform, choice)
    fault.type = {all = true, exclude = ["none"]}            # every registry value of a choice key

    [sweep.zip]             # linked keys: vary together, element by element (one axis)
    [[sweep.cases]]         # sub-grids, each crossed with the shared axes, concatenated in order;
                            # a case may set its own repeats and records

A spec's normalised JSON (:func:`spec_json`, hashed by :func:`spec_sha256`) is what the manifest
and every shard store; equal configs written differently (dotted keys or tables, 1750 or 1750.0) hash
the same.  A key that names an input file (:data:`FILE_KEYS`: ``signal.background_file``) names bytes
the records depend on: :func:`with_input_files` adds each named file's SHA-256 (``input_files``) to what
is hashed, so that a corpus resumed after the file was rewritten is refused as another config, never
completed with records of other data.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping

import numpy as np

from ..config import parse_override, read_toml
from ..bearing import own_bearing
from ..errors import ConfigError, warn
from ..io.hashing import canonical_json, canonical_sha256
from ..params import BY_KEY, SECTIONS, Param, lookup
from ..validation import refuse

DEFAULT_SHARD_SIZE = 32
TOP_KEYS = ("name", "description", "seed", "repeats", "records", "shard_size", "on_invalid", "static", "sweep")
DRAW_KINDS = ("uniform", "loguniform", "choice")
SPEC_WORDS = {"start", "stop", "num", "log", "all", "exclude", *DRAW_KINDS}
MAX_RECORDS = 10_000_000
"""The most records one sweep may plan, checked from the counts before any per-point list is built (a
``records = 100000000000`` draw grew the planning process to 6 GB before it was killed).  The plan holds
every point in memory and checks each one in this process (about 0.3 kB and 0.5 ms a point: 3 GB and over
an hour at this limit), and 10^7 records of the shortest useful length (0.05 s at 12 kHz, two float32
channels: 4.8 kB) are 48 GB of shards, 1 s records 960 GB; the corpora of ``configs/`` plan thousands.
A range's ``num`` is held to the same limit before its values are made."""
FILE_KEYS = ("signal.background_file",)
"""Registry keys whose value is an input file's path (as written: a relative path is read from the current
folder); the file's bytes are part of the corpus's config (:func:`with_input_files`)."""
NOT_SWEEPABLE = {
    "seed": "each record's seed is derived from the top-level `seed` and the record's index",
    "signal.fs_hz": "every record of a corpus has the same sample rate and length; set it in [static]",
    "signal.duration_s": "every record of a corpus has the same sample rate and length; set it in [static]",
    "bearing.bore_diameter_mm": "every record of a corpus carries its params/ column or none does; set it in "
                                "[static]",
}


# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Axis:
    """A grid axis: ``values[j]`` gives one value per key (several keys for a ``zip`` group)."""

    keys: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]

    def to_json(self) -> dict:
        return {"keys": list(self.keys), "values": [list(v) for v in self.values]}


@dataclass(frozen=True)
class Draw:
    """A random draw of one key: ``uniform``/``loguniform`` over [a, b] or ``choice`` of a list."""

    key: str
    kind: str
    args: tuple[Any, ...]

    def sample(self, rng: np.random.Generator) -> Any:
        if self.kind == "uniform":
            return float(rng.uniform(self.args[0], self.args[1]))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.args[0]), math.log(self.args[1]))))
        return self.args[int(rng.integers(len(self.args)))]

    def to_json(self) -> dict:
        return {"key": self.key, self.kind: list(self.args)}


@dataclass(frozen=True)
class Case:
    """One sub-grid: the product of ``axes``, ``records`` random draws per grid point (when there are
    draws), ``repeats`` records per point.  A sweep without ``cases`` has exactly one."""

    axes: tuple[Axis, ...]
    draws: tuple[Draw, ...]
    repeats: int
    records: int

    @property
    def n_points(self) -> int:
        return math.prod(len(a.values) for a in self.axes) * self.records

    def to_json(self) -> dict:
        return {"axes": [a.to_json() for a in self.axes], "draws": [d.to_json() for d in self.draws],
                "repeats": self.repeats, "records": self.records}


@dataclass(frozen=True)
class SweepSpec:
    name: str
    seed: int
    shard_size: int
    on_invalid: str
    static: dict[str, Any]
    cases: tuple[Case, ...]
    description: str = ""
    source: str = ""  # the file it was read from, for error messages (not hashed)
    input_files: tuple[tuple[str, str], ...] = ()  # (path as written, sha256) of each FILE_KEYS file (hashed)

    @property
    def swept_keys(self) -> tuple[str, ...]:
        keys: dict[str, None] = {}
        for case in self.cases:
            for axis in case.axes:
                keys.update(dict.fromkeys(axis.keys))
            keys.update(dict.fromkeys(d.key for d in case.draws))
        return tuple(keys)

    def to_json(self) -> dict:
        """The normalised config (what is hashed and stored in the manifest and in every shard); with
        ``input_files`` (path -> sha256) only where the spec names input files, so that the config of a
        sweep without them hashes as it always did."""
        out = {"name": self.name, "seed": self.seed, "shard_size": self.shard_size,
               "on_invalid": self.on_invalid, "static": dict(sorted(self.static.items())),
               "cases": [c.to_json() for c in self.cases]}
        if self.input_files:
            out["input_files"] = dict(self.input_files)
        return out

    def file_paths(self) -> list[str]:
        """Every input file the spec names (a :data:`FILE_KEYS` value, static, on an axis or a choice draw),
        each once, in sorted order."""
        found: set[str] = set()
        for key in FILE_KEYS:
            values = [self.static.get(key)]
            for case in self.cases:
                values += [v[a.keys.index(key)] for a in case.axes if key in a.keys for v in a.values]
                values += [v for d in case.draws if d.key == key for v in d.args]
            found.update(v for v in values if isinstance(v, str) and v)
        return sorted(found)

    def with_shard_size(self, shard_size: int | None) -> "SweepSpec":
        if shard_size is None:
            return self
        _check_count("shard_size", shard_size, low=1)
        return dataclasses.replace(self, shard_size=shard_size)


def _check_count(where: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise refuse(where, value, f"an integer >= {low}")
    return value


def _choices(param: Param) -> tuple[Any, ...] | None:
    if param.key == "fault.type":
        from .. import params

        return tuple(params.FAULT_TYPES)  # read at run time: new fault types join `{all = true}` sweeps
    if param.kind == "bool":
        return (False, True)
    return param.choices


def _grid_values(key: str, param: Param, value: Any, where: str) -> list[Any]:
    """The list of values a grid spec stands for (unchecked)."""
    if isinstance(value, list):
        if not value:
            raise ConfigError(f"{where}: empty list of values")
        return value
    if not isinstance(value, Mapping):
        return [value]
    words = set(value)
    if "all" in words:
        choices = _choices(param)
        if choices is None:
            raise ConfigError(f"{where}: {{all = true}} needs a key with a fixed set of values")
        if value["all"] is not True or not words <= {"all", "exclude"}:
            raise ConfigError(f"{where}: expected {{all = true}} or {{all = true, exclude = [...]}}")
        exclude = value.get("exclude", [])
        if not isinstance(exclude, list) or any(x not in choices for x in exclude):
            raise ConfigError(f"{where}: exclude must be a list of {', '.join(map(repr, choices))}")
        values = [c for c in choices if c not in exclude]
        if not values:
            raise ConfigError(f"{where}: every value is excluded")
        return values
    missing = {"start", "stop", "num"} - words
    if missing or not words <= {"start", "stop", "num", "log"}:
        raise ConfigError(f"{where}: a range is {{start, stop, num}} (optionally log = true); "
                          f"got {{{', '.join(sorted(words))}}}")
    if param.kind not in ("float", "int"):
        raise ConfigError(f"{where}: a range needs a numeric key")
    num = _check_count(f"{where}.num", value["num"], low=1)
    if num > MAX_RECORDS:
        raise ConfigError(f"{where}.num: {num} values, more than the {MAX_RECORDS} records a sweep may plan "
                          "(split the range over several corpora)")
    start, stop, log = value["start"], value["stop"], value.get("log", False)
    for name, v in (("start", start), ("stop", stop)):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise refuse(f"{where}.{name}", v, "a number")
    if log:
        if start <= 0 or stop <= 0:
            raise refuse(where, value, "a range with start and stop > 0 (log = true)")
        raw = np.geomspace(start, stop, num)
    else:
        raw = np.linspace(start, stop, num)
    return [round(float(v), 12) for v in raw]


def _draw(key: str, param: Param, value: Mapping, where: str) -> Draw:
    (kind,) = value  # caller checked there is exactly one word
    args = value[kind]
    if not isinstance(args, list) or not args:
        raise ConfigError(f"{where}: {kind} needs a list, e.g. {kind} = [a, b]")
    if kind == "choice":
        return Draw(key, kind, tuple(_checked(param, v, where) for v in args))
    if param.kind != "float":
        raise ConfigError(f"{where}: {kind} draws need a real-valued key; use choice = [...]")
    if len(args) != 2:
        raise refuse(f"{where}.{kind}", args, "two numbers [low, high]")
    low, high = (_checked(param, v, where) for v in args)
    if not low < high:
        raise refuse(f"{where}.{kind}", args, "[low, high] with low < high")
    if kind == "loguniform" and low <= 0:
        raise refuse(f"{where}.loguniform", args, "[low, high] with low > 0")
    return Draw(key, kind, (low, high))


def _checked(param: Param, value: Any, where: str) -> Any:
    try:
        return param.check(value)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


class _Scope:
    """Axes and draws collected from one [sweep] table or one case, with its own key set."""

    def __init__(self, where: str):
        self.where = where
        self.axes: list[Axis] = []
        self.draws: list[Draw] = []
        self.keys: set[str] = set()

    def claim(self, key: str, where: str) -> Param:
        if key in NOT_SWEEPABLE:
            raise ConfigError(f"{where}: {key} cannot be swept ({NOT_SWEEPABLE[key]})")
        try:
            param = lookup(key)
        except ConfigError as exc:
            raise ConfigError(f"{self.where}.{exc}") from None
        if key in self.keys:
            raise ConfigError(f"{where}: {key} is swept twice")
        self.keys.add(key)
        return param


def _leaves(table: Mapping, prefix: str) -> Iterator[tuple[str, Any]]:
    """(dotted key, spec) for every leaf of a table whose sub-tables are registry sections."""
    for name, value in table.items():
        key = f"{prefix}.{name}" if prefix else name
        if isinstance(value, Mapping) and not (set(value) & SPEC_WORDS):
            if prefix or name not in SECTIONS:
                lookup(key)  # "unknown key", with a suggestion
                raise ConfigError(f"{key}: expected a value, a list, a range {{start, stop, num}}, "
                                  f"{{all = true}} or a random draw, got the table {dict(value)!r}")
            yield from _leaves(value, key)
        else:
            yield key, value


def _parse_scope(table: Mapping, where: str, *, extra: tuple[str, ...] = ()) -> tuple[_Scope, dict]:
    """Parse axes/draws/zip groups of ``table``; returns the scope and the ``extra`` words found."""
    scope = _Scope(where)
    found: dict[str, Any] = {}
    for name, value in table.items():
        if name in extra:
            found[name] = value
        elif name == "zip":
            groups = value if isinstance(value, list) else [value]
            for n, group in enumerate(groups):
                gwhere = f"{where}.zip" + (f"[{n}]" if isinstance(value, list) else "")
                if not isinstance(group, Mapping):
                    raise ConfigError(f"{gwhere}: expected a table of equal-length lists")
                _parse_zip(scope, group, gwhere)
        else:
            try:
                leaves = list(_leaves({name: value}, ""))
            except ConfigError as exc:
                raise ConfigError(f"{where}.{exc}") from None
            for key, spec in leaves:
                kwhere = f"{where}.{key}"
                param = scope.claim(key, kwhere)
                if isinstance(spec, Mapping) and len(set(spec) & set(DRAW_KINDS)) == 1 and len(spec) == 1:
                    scope.draws.append(_draw(key, param, spec, kwhere))
                elif isinstance(spec, Mapping) and set(spec) & set(DRAW_KINDS):
                    raise ConfigError(f"{kwhere}: a random draw is one of {{uniform = [a, b]}}, "
                                      "{loguniform = [a, b]}, {choice = [...]}")
                else:
                    values = _grid_values(key, param, spec, kwhere)
                    scope.axes.append(Axis((key,), tuple((_checked(param, v, kwhere),) for v in values)))
    return scope, found


def _parse_zip(scope: _Scope, group: Mapping, where: str) -> None:
    try:
        leaves = list(_leaves(group, ""))
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc}") from None
    if len(leaves) < 2:
        raise ConfigError(f"{where}: a zip group links two or more keys")
    columns = []
    for key, spec in leaves:
        kwhere = f"{where}.{key}"
        param = scope.claim(key, kwhere)
        if isinstance(spec, Mapping) and set(spec) & set(DRAW_KINDS):
            raise ConfigError(f"{kwhere}: random draws cannot be zipped")
        if not isinstance(spec, (list, Mapping)):
            raise ConfigError(f"{kwhere}: expected a list of values (a zip group varies its keys together)")
        columns.append([_checked(param, v, kwhere) for v in _grid_values(key, param, spec, kwhere)])
    lengths = {len(c) for c in columns}
    if len(lengths) != 1:
        sizes = ", ".join(f"{k} {len(c)}" for (k, _), c in zip(leaves, columns))
        raise ConfigError(f"{where}: zipped lists must have the same length (got {sizes})")
    scope.axes.append(Axis(tuple(k for k, _ in leaves), tuple(zip(*columns))))


def parse_spec(doc: Mapping[str, Any], *, default_name: str = "sweep") -> SweepSpec:
    """A sweep config (parsed TOML) -> SweepSpec; ConfigError naming the key on any mistake."""
    import difflib

    for name in doc:
        if name not in TOP_KEYS:
            close = difflib.get_close_matches(name, TOP_KEYS, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            where = " ([static] and [sweep] hold the registry keys)" if not hint and name in SECTIONS else ""
            raise ConfigError(f"{name}: unknown sweep-config key{hint}{where}")
    seed = BY_KEY["seed"].check(doc.get("seed", 0))
    repeats = _check_count("repeats", doc.get("repeats", 1), low=1)
    records = doc.get("records")
    shard_size = _check_count("shard_size", doc.get("shard_size", DEFAULT_SHARD_SIZE), low=1)
    on_invalid = doc.get("on_invalid", "error")
    if on_invalid not in ("error", "skip"):
        raise ConfigError(f"on_invalid: expected 'error' or 'skip', got {on_invalid!r}")
    name = doc.get("name", default_name)
    if not isinstance(name, str) or not name or "/" in name or name.startswith("."):
        raise ConfigError(f"name: expected a folder name, got {name!r}")

    static_doc = doc.get("static", {})
    if not isinstance(static_doc, Mapping):
        raise ConfigError("static: expected a table")
    static: dict[str, Any] = {}
    try:
        leaves = list(_leaves(static_doc, ""))
    except ConfigError as exc:
        raise ConfigError(f"static.{exc}") from None
    for key, value in leaves:
        if key in TOP_KEYS:
            raise ConfigError(f"static.{key}: {key} is a top-level key; write it before the first [table]")
        try:
            param = lookup(key)
        except ConfigError as exc:
            raise ConfigError(f"static.{exc}") from None
        if isinstance(value, (list, Mapping)):
            raise ConfigError(f"static.{key}: a static key takes one value; put lists and ranges in [sweep]")
        static[key] = _checked(param, value, f"static.{key}")

    sweep_doc = doc.get("sweep", {})
    if not isinstance(sweep_doc, Mapping):
        raise ConfigError("sweep: expected a table")
    for key in sweep_doc:
        if key in TOP_KEYS and key not in NOT_SWEEPABLE:
            raise ConfigError(f"sweep.{key}: {key} is a top-level key; write it before the first [table]")
    shared, found = _parse_scope(sweep_doc, "sweep", extra=("cases",))
    case_docs = found.get("cases", [{}])
    if not isinstance(case_docs, list) or not case_docs or not all(isinstance(c, Mapping) for c in case_docs):
        raise ConfigError("sweep.cases: expected [[sweep.cases]] tables")
    cases = []
    for n, case_doc in enumerate(case_docs):
        where = f"sweep.cases[{n}]" if "cases" in found else "sweep"
        scope, extra = _parse_scope(case_doc, where, extra=("repeats", "records")) if "cases" in found \
            else (_Scope(where), {})
        for key in sorted(scope.keys & shared.keys):
            raise ConfigError(f"{where}.{key}: {key} is swept both in [sweep] and in this case")
        axes = tuple(shared.axes + scope.axes)
        draws = tuple(shared.draws + scope.draws)
        for key in sorted((shared.keys | scope.keys) & set(static)):
            raise ConfigError(f"static.{key}: {key} is also swept in [sweep]")
        case_repeats = _check_count(f"{where}.repeats", extra.get("repeats", repeats), low=1)
        case_records = extra.get("records", records)
        if draws:
            if case_records is None:
                raise ConfigError(f"records: random draws ({', '.join(d.key for d in draws)}) need "
                                  "`records = N`, the number of draws per grid point")
            case_records = _check_count(f"{where}.records" if "records" in extra else "records",
                                        case_records, low=1)
        elif "records" in extra:
            raise ConfigError(f"{where}.records: records = N counts random draws, and this case has none "
                              "(use repeats for several records per point)")
        cases.append(Case(axes, draws, case_repeats, case_records if draws else 1))
    if records is not None and not any(c.draws for c in cases):
        raise ConfigError("records: records = N counts random draws, and [sweep] has none "
                          "(use repeats for several records per point)")
    _check_total(cases, "cases" in found)
    description = doc.get("description", "")
    return SweepSpec(name, seed, shard_size, on_invalid, static, tuple(cases),
                     description if isinstance(description, str) else "")


def _check_total(cases: list[Case], with_cases: bool) -> None:
    """Refuse a sweep of more than :data:`MAX_RECORDS` records, from its counts alone (nothing is listed),
    naming the count and the case that holds most of it."""
    sizes = [c.n_points * c.repeats for c in cases]
    total = sum(sizes)
    if total <= MAX_RECORDS:
        return
    n = max(range(len(cases)), key=sizes.__getitem__)
    case = cases[n]
    grid = case.n_points // case.records
    parts = [f"{grid} grid point{'s' if grid != 1 else ''}"]
    if case.draws:
        parts.append(f"records = {case.records}")
    parts.append(f"repeats = {case.repeats}")
    where = f"sweep.cases[{n}]" if with_cases else "sweep"
    share = f", of {total} in all" if len(cases) > 1 else ""
    raise ConfigError(f"{where}: {sizes[n]} records ({' x '.join(parts)}{share}), more than the {MAX_RECORDS} "
                      "records a sweep may plan (split it into several corpora)")


OVERRIDABLE_TOP = tuple(k for k in TOP_KEYS if k not in ("description", "static", "sweep"))  # --set KEY=V


def apply_overrides(doc: dict[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """``--set KEY=VALUE`` on a parsed sweep config: a top-level key (seed, name, records, ...) replaces
    its value, a registry key sets (or replaces) that key in ``[static]``.  A key that [sweep] varies (an
    axis, a zip group, a case) cannot be fixed this way: one ConfigError naming the --set."""
    doc = dict(doc)
    static = {k: dict(v) if isinstance(v, Mapping) else v for k, v in doc.get("static", {}).items()}
    for text in overrides:
        key, value = parse_override(text, extra_keys=OVERRIDABLE_TOP)
        if key in OVERRIDABLE_TOP:
            if key in ("records", "repeats"):
                _case_counts_kept(doc.get("sweep"), key, text)
            doc[key] = value
            continue
        section, name = key.split(".", 1)
        if _swept(doc.get("sweep"), section, name):
            raise ConfigError(f"--set {key}: {key} is swept in [sweep]; a --set fixes [static] keys only (edit "
                              "[sweep] to change what is swept)")
        table = static.setdefault(section, {})
        if not isinstance(table, dict):
            raise ConfigError(f"--set {key}: static.{section} is not a table in the config")
        table[name] = value
    doc["static"] = static
    return doc


def _case_counts_kept(sweep_doc: Any, key: str, text: str) -> None:
    """A ``--set records=N`` / ``repeats=N`` reaches only the cases that do not set their own: an error when
    every case sets it (the --set would change nothing), a warning naming the cases that keep theirs."""
    cases = sweep_doc.get("cases") if isinstance(sweep_doc, Mapping) else None
    if not isinstance(cases, list) or not cases:
        return
    own = [i for i, c in enumerate(cases, 1) if isinstance(c, Mapping) and key in c]
    if key == "records":  # records counts random draws: a case without any (its own or [sweep]'s) has no use for it
        shared = _has_draws({k: v for k, v in sweep_doc.items() if k != "cases"})
        users = [i for i, c in enumerate(cases, 1) if i not in own and (shared or _has_draws(c))]
        if not users:
            raise ConfigError(f"--set {text}: no [[sweep.cases]] uses the top-level records (each sets its own "
                              "or draws nothing), so it would change nothing (edit the cases' values)")
    if len(own) == len(cases):
        raise ConfigError(f"--set {text}: every [[sweep.cases]] sets its own {key}, so the top-level {key} is "
                          "used by none (edit the cases' values)")
    if own:
        from ..errors import warn

        which = f"case {own[0]} of [[sweep.cases]] keeps its" if len(own) == 1 else \
            f"cases {', '.join(map(str, own))} of [[sweep.cases]] keep their"
        warn(f"--set {text}: {which} own {key}")


def _has_draws(scope: Any) -> bool:
    """Whether a raw [sweep] table or case draws a value at random (a ``{uniform = ...}`` and the like), zip
    groups included."""
    if isinstance(scope, Mapping):
        return any(k in DRAW_KINDS for k in scope) or any(_has_draws(v) for v in scope.values())
    if isinstance(scope, list):
        return any(_has_draws(v) for v in scope)
    return False


def _swept(sweep_doc: Any, section: str, name: str) -> bool:
    """Whether the raw ``[sweep]`` table (or one of its ``[[sweep.cases]]``) varies ``section.name``."""
    if not isinstance(sweep_doc, Mapping):
        return False
    scopes = [sweep_doc] + [c for c in sweep_doc.get("cases", []) if isinstance(c, Mapping)]
    for s in list(scopes):
        zipped = s.get("zip", [])
        scopes += [g for g in (zipped if isinstance(zipped, list) else [zipped]) if isinstance(g, Mapping)]
    return any(isinstance(s.get(section), Mapping) and name in s[section] for s in scopes)


def load_spec(path: str | Path, overrides: Iterable[str] = ()) -> SweepSpec:
    """Read a sweep TOML file, with ``--set`` overrides (:func:`apply_overrides`); errors are one line
    starting with the file name."""
    path = Path(path)
    doc = read_toml(path)
    overrides = list(overrides)
    for text in overrides:  # a --set's own mistake (a key misspelt, no '='), not blamed on the file
        parse_override(text, extra_keys=OVERRIDABLE_TOP)
    try:
        spec = dataclasses.replace(parse_spec(apply_overrides(doc, overrides), default_name=path.stem),
                                   source=str(path))
        if not any(k.startswith("bearing.") for k in spec.swept_keys):  # one bearing: its derived dimensions said
            derived = own_bearing({k.split(".", 1)[1]: v for k, v in spec.static.items() if k.startswith("bearing.")})
            if derived:
                warn(derived)
        return spec
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def with_input_files(spec: SweepSpec) -> SweepSpec:
    """The spec with the SHA-256 of every input file it names (:meth:`SweepSpec.file_paths`) in its
    ``input_files``: the file's contents become part of the config, so that a corpus is never resumed with
    records made from other data than its first shards were (rewritten file, same path: another
    config_sha256, refused as such).  Read here, in the driver, once per run.  A missing or unreadable file
    hashes as None: the plan's checks name it, or skip its points under ``on_invalid = "skip"`` (as
    ``--dry-run`` does); should it appear later, the config has changed."""
    from ..io.hashing import file_sha256

    hashes = []
    for path in spec.file_paths():
        try:
            hashes.append((path, file_sha256(path)))
        except OSError:
            hashes.append((path, None))
    return dataclasses.replace(spec, input_files=tuple(hashes))


def spec_json(spec: SweepSpec) -> str:
    """The canonical JSON of the spec's normalised config (stored in the manifest and every shard)."""
    return canonical_json(spec.to_json())


def spec_sha256(spec: SweepSpec) -> str:
    """SHA-256 of :func:`spec_json`: the corpus's ``config_sha256``."""
    return canonical_sha256(spec.to_json())


__all__ = ["Axis", "Draw", "Case", "SweepSpec", "FILE_KEYS", "MAX_RECORDS", "parse_spec", "load_spec", "apply_overrides",
           "spec_json", "spec_sha256", "with_input_files"]
