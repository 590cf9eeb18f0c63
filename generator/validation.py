"""One declarative description of an option, and one wording of every refusal.

Every option faultgen takes is an :class:`Option`: its name, type, default, unit, valid range or choices,
help text and source.  The simulator's config keys (:data:`generator.params.TABLE`), a life's ``[life]``
keys and its ``[degradation]`` parameters, the training, adaptation and RUL options are each a
:class:`Table` of them (one registry, separate tables: the simulator's resolved config and its hash hold the
simulator's keys only).  ``faultgen keys`` prints every table; :meth:`Option.check` coerces a value and
refuses a bad one.

Every refusal is one :class:`generator.errors.ConfigError` of one sentence shape, the option as it was
written, a colon, and what it must be (or that it is unknown)::

    operating.speed_rpm = -5: must be a number > 0 and <= 60000 rpm
    --epochs 0: must be an integer >= 1
    windows = 'sliding': must be one of 'grid', 'random'
    fault.size_mx: unknown key (did you mean 'fault.size_mm'?)
    seed: must be set

A key of a file or mapping is written ``NAME = VALUE`` (VALUE as TOML writes it), a command-line flag
``--flag VALUE``; a caller may pass the whole text as the user wrote it (``--set augment.gain=[0, 1]``,
``train.toml: train.lr = -1``).  The value of a wrong type, out of range or not one of the choices gets the
same sentence: what the option accepts, in full.  Rules between options (a range's low end above its high
end, an initial spall above the failure size) are worded with :func:`refuse` the same way.

Written here rather than taken from a validation library (pydantic, attrs validators): the options are a
few dozen declarations whose one-line refusals the CLI prints, and the tables also generate the docs.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .errors import ConfigError

KINDS = ("int", "float", "bool", "str", "strs", "pair", "transform", "tables")
"""``strs``: a list of names (one name reads as a list of it); ``pair``: two numbers ``[low, high]``;
``transform``: a transform chain name or a list of transform specs; ``tables``: a list of TOML tables
(each checked by the table's own options)."""


# --- the one wording -------------------------------------------------------------------------------------

def value_text(value: Any) -> str:
    """A value as TOML writes it (``'fast'``, ``-5``, ``true``, ``[0, 1]``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(value_text(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {value_text(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _flag_text(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return " ".join(_flag_text(v) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def written(name: str, value: Any) -> str:
    """The option as the user wrote it: ``--flag VALUE`` for a command-line flag, else ``NAME = VALUE``."""
    if name.startswith("-"):
        return f"{name} {_flag_text(value)}"
    return f"{name} = {value_text(value)}"


def refuse(name: str, value: Any, requirement: str, *, as_written: str | None = None) -> ConfigError:
    """``NAME = VALUE: must be REQUIREMENT`` (``as_written`` replaces ``NAME = VALUE``)."""
    return ConfigError(f"{as_written or written(name, value)}: must be {requirement}")


def missing(name: str) -> ConfigError:
    """``NAME: must be set``."""
    return ConfigError(f"{name}: must be set")


def unknown(name: str, noun: str, known: Iterable[str], *, as_written: str | None = None) -> ConfigError:
    """``NAME: unknown NOUN (did you mean 'X'?)``; without a close match the hint lists a short set of
    known names, else points at ``faultgen keys``."""
    known = list(known)
    prefix = name.split(".", 1)[0] + "." if "." in name else ""  # a table's own prefix is no likeness
    if prefix and known and all(k.startswith(prefix) for k in known):
        close = [prefix + c for c in difflib.get_close_matches(name[len(prefix):], [k[len(prefix):] for k in known],
                                                                 n=1)]
    else:
        close = difflib.get_close_matches(name, known, n=1)
    if close:
        hint = f"did you mean '{close[0]}'?"
    elif len(known) <= 8:
        hint = "known: " + ", ".join(known)
    else:
        hint = "faultgen keys lists them"
    return ConfigError(f"{as_written or name}: unknown {noun} ({hint})")


# --- one option --------------------------------------------------------------------------------------------

def _number(kind: str, v: float) -> str:
    return f"{int(v):d}" if kind == "int" else f"{v:g}"


@dataclass(frozen=True)
class Option:
    """One option: ``key`` as its table spells it (``operating.speed_rpm``, ``epochs``, ``augment.gain``).

    ``low``/``high``: bounds (inclusive unless ``low_open``/``high_open``); ``choices``: the accepted values of
    a str (each name of a strs); ``optional``: None is a value (unset); ``range_note``: the valid values in
    words where the bounds do not say them all; ``valid``: a further test of the value, returning None or the
    reason it fails; ``whole_floats``: an int accepts 2.0 as 2; ``flag``: the command-line flag, where the
    option has one; ``column``: the ``params/`` column of a record file (simulator keys); ``source``: where
    the default comes from."""

    key: str
    kind: str
    default: Any
    unit: str = ""
    help: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[Any, ...] | None = None
    optional: bool = False
    range_note: str | None = None
    valid: Callable[[Any], str | None] | None = field(default=None, compare=False, repr=False)
    whole_floats: bool = True
    flag: str | None = None
    column: str | None = None
    source: str = ""

    def __post_init__(self):
        assert self.kind in KINDS, self.kind

    @property
    def section(self) -> str:
        """The part of the key before its first dot ("" for a key without one)."""
        return self.key.split(".", 1)[0] if "." in self.key else ""

    @property
    def name(self) -> str:
        """The key without its section."""
        return self.key.split(".", 1)[1] if "." in self.key else self.key

    def default_value(self) -> Any:
        return self.default() if callable(self.default) else self.default

    def range_text(self) -> str:
        """The valid values in words, as the docs' range column says them (``> 0 and <= 60000``)."""
        if self.range_note:
            return self.range_note
        if self.choices:
            return "one of " + ", ".join(value_text(c) for c in self.choices)
        if self.kind == "bool":
            return "true or false"
        if self.kind in ("strs", "transform", "tables"):
            return {"strs": "a list of names", "transform": "a chain or a list of specs",
                    "tables": "a list of tables"}[self.kind]
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {_number(self.kind, self.low)}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {_number(self.kind, self.high)}")
        return " and ".join(parts) if parts else {"str": "any text", "int": "any integer"}.get(self.kind, "any number")

    def expects(self) -> str:
        """What a value must be, in full: the one text of every refusal of a value of this option."""
        bounded = self.low is not None or self.high is not None
        if self.kind == "bool":
            return "true or false"
        if self.kind == "str":
            return self.range_note or (self.range_text() if self.choices else "a string")
        if self.kind == "strs":
            return "a list of names" + (f", each {self.range_text()}" if self.choices else "")
        if self.kind == "transform":
            return "a transform chain or a list of transform specs"
        if self.kind == "tables":
            return "a list of tables" + (f" ({self.range_note})" if self.range_note else "")
        noun = {"int": "an integer", "float": "a number", "pair": "two numbers [low, high]"}[self.kind]
        unit = f" {self.unit}" if self.unit else ""
        if self.range_note:
            return f"{noun}: {self.range_note}{unit}"
        if bounded:
            return f"{noun}{', each' if self.kind == 'pair' else ''} {self.range_text()}{unit}"
        return noun + (f" (in {self.unit})" if self.unit else "")

    def check(self, value: Any, name: str | None = None, *, as_written: str | None = None) -> Any:
        """``value`` coerced to this option's type, or one :class:`ConfigError`.  ``name``: the name shown
        (a command-line flag, a prefixed key; default the key); ``as_written``: the whole option as the user
        wrote it (replaces ``NAME = VALUE`` in the message)."""
        name = name or self.key
        if value is None:
            if self.optional:
                return None
            raise missing(as_written or name)

        def bad(reason: str | None = None):
            return refuse(name, value, self.expects() + (f" ({reason})" if reason else ""), as_written=as_written)

        def number(v, kind):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise bad()
            if kind == "int":
                if isinstance(v, float):
                    if not (self.whole_floats and v.is_integer()):
                        raise bad()
                    v = int(v)
            else:
                v = float(v)
                if not math.isfinite(v):
                    raise bad()
            lo, hi = self.low, self.high
            if ((lo is not None and (v < lo or (self.low_open and v == lo)))
                    or (hi is not None and (v > hi or (self.high_open and v == hi)))):
                raise bad()
            return v

        kind = self.kind
        if kind in ("int", "float"):
            value_out = number(value, kind)
        elif kind == "bool":
            if not isinstance(value, bool):
                raise bad()
            value_out = value
        elif kind == "str":
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise bad()
            value_out = value
        elif kind == "strs":
            items = [value] if isinstance(value, str) else value
            if (not isinstance(items, (list, tuple)) or not items
                    or not all(isinstance(v, str) and v for v in items)
                    or (self.choices and any(v not in self.choices for v in items))):
                raise bad()
            value_out = list(items)
        elif kind == "pair":
            if not isinstance(value, (list, tuple)) or len(value) != 2:
                raise bad()
            value_out = tuple(number(v, "float") for v in value)
        elif kind == "transform":
            if not isinstance(value, (str, list, tuple, dict)):
                raise bad()
            value_out = [dict(v) if isinstance(v, Mapping) else v for v in value] \
                if isinstance(value, (list, tuple)) else value
        else:  # tables
            if not isinstance(value, (list, tuple)) or not all(isinstance(v, Mapping) for v in value):
                raise bad()
            value_out = value
        if self.valid is not None:
            reason = self.valid(value_out)
            if reason is not None:
                raise bad(reason or None)
        return value_out


# --- a table of options ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Table:
    """The options of one option set.  ``noun``: what an option of it is called in a refusal ("key",
    "training option"); ``title``/``intro``: its section of the configuration reference."""

    name: str
    noun: str
    options: tuple[Option, ...]
    title: str = ""
    intro: str = ""

    def __post_init__(self):
        keys = [o.key for o in self.options]
        assert len(set(keys)) == len(keys), f"{self.name}: an option declared twice"
        object.__setattr__(self, "by_key", {o.key: o for o in self.options})

    def __iter__(self):
        return iter(self.options)

    def __contains__(self, key: str) -> bool:
        return key in self.by_key

    def lookup(self, key: str, name: str | None = None, *, as_written: str | None = None) -> Option:
        """The option ``key``, or :func:`unknown` naming it as ``name`` (default ``key``)."""
        try:
            return self.by_key[key]
        except KeyError:
            shown = as_written or name
            if shown is None or shown == key:
                raise unknown(key, self.noun, self.by_key) from None
            raise unknown(key, self.noun, self.by_key, as_written=shown) from None

    def check(self, key: str, value: Any, name: str | None = None, *, as_written: str | None = None) -> Any:
        """:meth:`lookup` then :meth:`Option.check`."""
        return self.lookup(key, name, as_written=as_written).check(value, name, as_written=as_written)

    def check_all(self, values: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
        """Every value of ``values`` checked and coerced; names shown as ``prefix + key``."""
        return {key: self.check(key, v, prefix + key if prefix else None) for key, v in values.items()}

    def defaults(self) -> dict[str, Any]:
        return {o.key: o.default_value() for o in self.options}

    def markdown(self, key_prefix: str = "", rows: Iterable[Option] | None = None) -> str:
        """The options as a Markdown table: key, type, default, unit, range, then the flag, ``params/``
        column and source where any option has one, and the help text."""
        opts = list(self.options if rows is None else rows)
        extra = [(title, attr) for title, attr in (("flag", "flag"), ("`params/` column", "column"),
                                                    ("source", "source"))
                 if any(getattr(o, attr) for o in self.options)]
        head = ["key", "type", "default", "unit", "range"] + [t for t, _ in extra] + ["help"]
        lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
        for o in opts:
            cells = [f"`{key_prefix}{o.key}`", o.kind, _cell(default_text(o)), o.unit, _cell(o.range_text())]
            for _, attr in extra:
                v = getattr(o, attr)
                cells.append(f"`{v}`" if v and attr != "source" else _cell(v or ""))
            cells.append(_cell(o.help))
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)


def default_text(o: Option) -> str:
    """The default as the docs show it: Python's repr (a transform spec list by its names)."""
    v = o.default_value()
    if o.kind == "transform" and isinstance(v, list):
        return ",".join(str(s.get("name", "?")) for s in v)
    return repr(v)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")
