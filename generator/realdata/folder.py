"""A record index from a folder of any rig's files, by file and folder name patterns (``faultgen index``).

A pattern describes a record file's path relative to the folder, with fields in braces::

    {label}{severity}_{speed_rpm}.mat        IR007_1750.mat -> label IR, severity 007, speed_rpm 1750
    {label}/{speed_rpm}rpm/*.mat             inner/600rpm/run3.mat
    {label:healthy}/{speed_rpm}/*.wav        a literal folder name as the label (then mapped, see below)

* ``{name}`` matches one or more characters within a folder or file name, as few as let the rest match;
  the numeric columns (``fs_hz``, ``speed_rpm``, ``scale``) and ``severity`` match a number only
  (``1750``, ``0.5``); ``{name:REGEX}`` gives the regular expression itself;
* ``*`` matches any characters within one name, ``**/`` any number of folders (none included), ``?`` one
  character; anything else matches itself;
* a pattern without ``/`` matches a file's name in any folder, one with ``/`` the whole relative path;
* a field named like an index column (``label``, ``speed_rpm``, ``fs_hz``, ``scale``, ``group``,
  ``channel``, ``variable``, ``bearing``) fills that column; any other (``severity``, ``load``,
  ``record`` ...) becomes a column of its own, kept as metadata (``record`` is what ``--records`` selects).

Several patterns are tried in order; a file takes the first that matches.  Labels go through a map
(``{"IR": "inner_race"}``) and must end as one of the classes (normal, outer_race, inner_race, ball).
Columns given once (rate, speed, scale or unit, variable, channel, bearing, group) fill what the
patterns do not; ``variable`` and ``group`` may hold fields (``X{record}_DE_time``, ``{label}_{severity}``).
A speed neither gives is the file's own where it states one (a number named like ``rpm`` beside the
signal: ``X097RPM``, ``meas.rpm``; :func:`generator.realdata.readers.file_speed`).

Each file's own rate is read where it states one (:func:`generator.realdata.readers.file_rate`: a ``.wav``
header, a scalar named like a rate in a ``.mat`` struct or file, an ``.npz`` array ``fs_hz``) and written;
a rate from a pattern or the options that disagrees with it is refused naming both.  The array of each
file is resolved from its headers (``variable`` empty: the file's one signal) and written, so the index
says what is read.  Files of a record format that match no pattern are listed in one line.

Rows are :class:`generator.realdata.index.IndexRow`; the CSV is the one :mod:`generator.realdata.index`
reads, written as ``faultgen cwru index`` writes its own (:func:`generator.realdata.index.publish_index`).
"""

from __future__ import annotations

import os
import re
from dataclasses import replace
from pathlib import Path
from typing import Callable, Mapping, Sequence

from ..errors import ConfigError
from .checks import check_rate, check_scale, check_speed
from .index import COLUMNS, G, IndexRow, RecordIndex, publish_index
from .readers import SUFFIXES, file_rate, file_speed, inspect

UNITS = {"m/s^2": 1.0, "m/s2": 1.0, "g": G, "mg": G / 1000.0, "mm/s^2": 1e-3, "mm/s2": 1e-3}
"""``unit`` names and their ``scale`` to m/s^2."""
NUMERIC = ("fs_hz", "speed_rpm", "scale", "severity")
SPEED_TOLERANCE = 0.05
"""How far a speed from a file's name or ``--speed-rpm`` may lie from the speed the file states (a measured
speed lies a little off the nominal one a name carries: CWRU's 1797 rpm records state 1796)."""
_NUMBER = r"[0-9]+(?:\.[0-9]+)?"
_TOKEN = re.compile(r"\{([^{}]*)\}|\*\*/|\*|\?|[^{}*?]+|[{}]")
MAX_LISTED = 5


def compile_pattern(pattern: str) -> tuple[re.Pattern, list[str]]:
    """(regular expression over a relative path, field names in order) of a name pattern (module docstring);
    a ConfigError naming the pattern for a malformed one."""
    parts, fields = [], []
    for m in _TOKEN.finditer(pattern):
        tok = m.group(0)
        if m.group(1) is not None:
            name, colon, rx = m.group(1).partition(":")
            name = name.strip()
            if not name.isidentifier():
                raise ConfigError(f"--pattern {pattern}: {{{m.group(1)}}} is not a field (write {{name}} or "
                                  "{name:REGEX}, name a word such as label or speed_rpm)")
            if name == "path":
                raise ConfigError(f"--pattern {pattern}: the path is the file itself, not a field")
            if name in fields:
                parts.append(f"(?P={name})")  # the same field twice: the same text both times
                continue
            if colon:
                try:
                    re.compile(rx)
                except re.error as exc:
                    raise ConfigError(f"--pattern {pattern}: {{{m.group(1)}}}: not a regular expression ({exc})") \
                        from None
            else:
                rx = _NUMBER if name in NUMERIC else r"[^/]+?"
            fields.append(name)
            parts.append(f"(?P<{name}>{rx})")
        elif tok == "**/":
            parts.append(r"(?:[^/]+/)*")
        elif tok == "*":
            parts.append(r"[^/]*")
        elif tok == "?":
            parts.append(r"[^/]")
        elif tok in "{}":
            raise ConfigError(f"--pattern {pattern}: unbalanced {tok!r}")
        else:
            parts.append(re.escape(tok))
    if not pattern.strip():
        raise ConfigError("--pattern: empty")
    prefix = "" if "/" in pattern else r"(?:[^/]+/)*"
    return re.compile(prefix + "".join(parts)), fields


def record_files(directory: Path, exclude: Sequence[Path] = ()) -> tuple[list[str], int]:
    """(relative POSIX paths of the files under ``directory`` in a record format, sorted; how many files of
    other formats it holds); hidden files and folders (``.name``), record indexes (CSV files with an index's
    header) and ``exclude`` are left out."""
    skip = {os.path.realpath(p) for p in exclude}
    out, other = [], 0
    for root, dirs, files in os.walk(directory):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        for name in files:
            full = os.path.join(root, name)
            if name.startswith(".") or os.path.realpath(full) in skip:
                continue
            if Path(name).suffix.lower() in SUFFIXES and not _is_index(full):
                out.append(Path(os.path.relpath(full, directory)).as_posix())
            else:
                other += 1
    return sorted(out), other


def _is_index(path: str) -> bool:
    """Whether ``path`` is a record index (a CSV file whose header names path, label, fs_hz and speed_rpm),
    not a record."""
    if not path.lower().endswith(".csv"):
        return False
    try:
        with open(path, encoding="utf-8-sig", errors="replace") as fh:
            header = {h.strip() for h in fh.readline().split(",")}
    except OSError:
        return False
    return {"path", "label", "fs_hz", "speed_rpm"} <= header


def _fill(template: str | None, fields: Mapping[str, str], what: str, where: str) -> str | None:
    if template is None:
        return None
    try:
        return template.format(**fields)
    except KeyError as exc:
        raise ConfigError(f"{where}: {what} {template!r} names the field {exc.args[0]!r}, which its pattern "
                          f"does not give (it gives {', '.join(fields) or 'none'})") from None
    except (ValueError, IndexError) as exc:
        raise ConfigError(f"{what} {template!r}: not a template ({exc})") from None


def _number(where: str, name: str, text) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: {name} {text!r} is not a number") from None


def parse_labels(specs: Sequence[str] | Mapping[str, str] | None) -> dict[str, str]:
    """``["IR=inner_race", ...]`` (or a dict) as {name in the file names: class}, each class one of
    :data:`generator.ml.CLASSES`."""
    from ..params import DIAGNOSIS_CLASSES as CLASSES

    if isinstance(specs, Mapping):
        pairs = list(specs.items())
    else:
        pairs = []
        for spec in specs or ():
            raw, eq, cls = str(spec).partition("=")
            if not eq or not raw.strip():
                raise ConfigError(f"--label {spec}: write NAME=CLASS (e.g. IR=inner_race)")
            pairs.append((raw.strip(), cls.strip()))
    out: dict[str, str] = {}
    for raw, cls in pairs:
        if cls not in CLASSES:
            raise ConfigError(f"--label {raw}={cls}: {cls!r} is not one of {', '.join(CLASSES)}")
        if raw in out and out[raw] != cls:
            raise ConfigError(f"--label {raw}: given twice ({out[raw]} and {cls})")
        out[raw] = cls
    return out


def index_folder(directory: str | Path, patterns: Sequence[str], labels: Sequence[str] | Mapping[str, str] = (),
                 fs_hz: float | None = None, speed_rpm: float | None = None, scale: float | None = None,
                 unit: str | None = None, variable: str | None = None, channel: str | None = None,
                 bearing: str | None = None, group: str | None = None, out: str | Path | None = None,
                 warn: Callable[[str], None] | None = None) -> RecordIndex:
    """The record index of the files under ``directory`` that match ``patterns`` (tried in order; module
    docstring), with ``labels`` mapping names to classes and the other arguments filling the columns the
    patterns leave empty.  Rows are sorted by path (relative to ``directory``, the index's ``base``).
    ``out``: also write the index there as CSV (atomically; paths relative to its folder).  ``warn``
    receives one line listing the record files that matched no pattern.  Every fault is a one-line
    ConfigError naming the file, the option or the pattern."""
    from ..params import DIAGNOSIS_CLASSES as CLASSES
    from .index import resolve_bearing

    directory = Path(directory)
    if not directory.is_dir():
        raise ConfigError(f"{directory}: no such folder")
    if isinstance(patterns, str):
        patterns = [patterns]
    if not patterns:
        raise ConfigError("give at least one --pattern (e.g. '{label}{severity}_{speed_rpm}.mat')")
    compiled = [(p, *compile_pattern(p)) for p in patterns]
    label_map = parse_labels(labels)
    if scale is not None and unit is not None:
        raise ConfigError(f"--scale {scale:g} and --unit {unit}: give one (the unit sets the scale)")
    if unit is not None:
        if unit not in UNITS:
            raise ConfigError(f"--unit {unit}: one of {', '.join(UNITS)} (else give --scale, the factor to m/s^2)")
        scale = UNITS[unit]
    if fs_hz is not None:
        check_rate("--fs-hz", float(fs_hz), name="")
    if speed_rpm is not None:
        check_speed("--speed-rpm", float(speed_rpm), name="")
    if scale is not None:
        check_scale("--scale", float(scale), name="")
    if bearing is not None:  # a preset, or a file: checked now, written as a path the index's folder reaches
        resolve_bearing(bearing, Path.cwd(), where="--bearing")
        from ..bearing import PRESETS

        if bearing not in PRESETS:
            bearing = os.path.abspath(bearing)
    files, others = record_files(directory, exclude=[out] if out is not None else [])
    rows, unmatched, unknown = [], [], {}
    for rel in files:
        hit = next(((p, m) for p, rx, _ in compiled if (m := rx.fullmatch(rel))), None)
        if hit is None:
            unmatched.append(rel)
            continue
        pattern, m = hit
        where = str(directory / rel)
        fields = {k: v for k, v in m.groupdict().items()}
        raw = fields.get("label")
        if raw is None:
            import difflib

            close = difflib.get_close_matches("label", list(fields), n=1, cutoff=0.6)
            if close:  # a misspelt {label}: any other name is an extra column, so say which field it was
                raise ConfigError(f"--pattern {pattern}: {{{close[0]}}} is an extra column, not the label (did you "
                                  "mean {label}?)")
            raise ConfigError(f"{where}: --pattern {pattern} gives no label (a {{label}} field, or a literal one "
                              "as {label:healthy})")
        label = label_map.get(raw, raw)
        if label not in CLASSES:
            unknown.setdefault(raw, rel)
            continue
        got = dict(fields, label=label, stem=Path(rel).stem, name=Path(rel).name)  # what templates may name
        var = fields.get("variable") or _fill(variable, got, "--variable", where)
        try:
            var, _ = inspect(directory / rel, var)
            stated = file_rate(directory / rel, var)
            if "speed_rpm" in fields and speed_rpm is not None:
                raise ConfigError(f"{where}: --speed-rpm {speed_rpm:g} and a {{speed_rpm}} field in --pattern "
                                  f"{pattern} both give the speed: give one")
            speed = _number(where, "speed_rpm", fields["speed_rpm"]) if "speed_rpm" in fields else speed_rpm
            own = file_speed(directory / rel, var)  # the file's own (CWRU's X097RPM, a struct's rpm field)
            if speed is None:
                speed = own[0] if own else None
            elif own and abs(own[0] - float(speed)) > SPEED_TOLERANCE * own[0]:
                src = "its name" if "speed_rpm" in fields else "--speed-rpm"
                raise ConfigError(f"{where}: speed_rpm {float(speed):g} from {src}, but the file states "
                                  f"{own[0]:g} rpm ({own[1]}), more than {SPEED_TOLERANCE:.0%} apart")
        except ConfigError as exc:
            hint = "; give --variable" if "name one in the index's variable column" in str(exc) else ""
            raise ConfigError(f"{exc}{hint}") from None
        if speed is None:
            raise ConfigError(f"{where}: no speed (a {{speed_rpm}} field in --pattern {pattern}, --speed-rpm, or a "
                              "number named like rpm in the file)")
        check_speed(where, float(speed))
        given = _number(where, "fs_hz", fields["fs_hz"]) if "fs_hz" in fields else fs_hz
        if given is not None and stated is not None and abs(stated[0] - float(given)) > 1e-9 * stated[0]:
            src = "its name" if "fs_hz" in fields else "--fs-hz"
            raise ConfigError(f"{where}: fs_hz {float(given):g} from {src}, but the file is sampled at "
                              f"{stated[0]:g} Hz ({stated[1]})")
        rate = float(given) if given is not None else (stated[0] if stated is not None else None)
        if rate is None:
            raise ConfigError(f"{where}: the file states no sample rate: give --fs-hz (or an {{fs_hz}} field)")
        check_rate(where, rate)
        sc = _number(where, "scale", fields["scale"]) if "scale" in fields else scale
        sc = 1.0 if sc is None else float(sc)
        check_scale(where, sc)
        extra = {k: v for k, v in fields.items() if k not in COLUMNS}
        rows.append(IndexRow(
            path=rel, label=label, fs_hz=rate, speed_rpm=float(speed), variable=var,
            channel=fields.get("channel") or channel, scale=sc,
            group=fields.get("group") or _fill(group, got, "--group", where),
            bearing=fields.get("bearing") or bearing, extra=extra, where=where))
    if unknown:
        names = ", ".join(f"{raw!r} ({rel})" for raw, rel in list(unknown.items())[:MAX_LISTED])
        first = next(iter(unknown))
        raise ConfigError(f"{directory}: label{'s' * (len(unknown) > 1)} {names} not one of {', '.join(CLASSES)}: "
                          f"map {'each' if len(unknown) > 1 else 'it'} to a class with --label NAME=CLASS (--label "
                          f"{first}=...)")
    if not rows:
        seen = f"{len(files)} record files, e.g. {files[0]}" if files else \
            f"no record files ({', '.join(SUFFIXES)}){f'; {others} of other formats' if others else ''}"
        raise ConfigError(f"{directory}: no file matches --pattern {' or '.join(patterns)} ({seen})")
    if unmatched and warn is not None:
        listed = ", ".join(unmatched[:MAX_LISTED]) + (f" and {len(unmatched) - MAX_LISTED} more"
                                                         if len(unmatched) > MAX_LISTED else "")
        warn(f"{len(unmatched)} record file{'s' * (len(unmatched) > 1)} matched no pattern: {listed}")
    extra_names = list(dict.fromkeys(k for r in rows for k in r.extra))
    rows = [replace(r, extra={k: r.extra.get(k) for k in extra_names}) for r in rows]
    index = RecordIndex(rows, directory.resolve(), name=str(directory))
    if out is not None:
        publish_index(index, out)
    return index
