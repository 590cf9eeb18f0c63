"""Every training option in one place: :class:`TrainConfig`, its declarative checks, and the recipes.

Each option is a dataclass field whose metadata says its kind, valid range or choices and help text
(the model: scikit-learn's declarative ``_parameter_constraints``), so the checks, the ``[train]``
TOML table, the ``faultgen train`` flags, ``--set KEY=VALUE`` and the error messages are all generated
from one table and cannot disagree.  Options of the augmentation step live in the ``augment`` group:
the TOML table ``[train.augment]``, the keys ``augment.NAME`` (attribute ``augment_NAME``).

A recipe is a named preset of the config:

* ``sim2real`` (the default): what works on real machines when no real record is trained on.  Every
  record of the corpora in memory, random-offset windows drawn afresh every epoch, a sensor-agnostic
  augmentation (:func:`generator.ml.sim2real.augment`: gain and sign; the machine around the bearing is
  simulated in the corpus, not imitated at training time), band envelope order spectra
  (:class:`generator.ml.transforms.BandEnvelopeOrder`), an ensemble of 6 WDCNNs with the order as an
  extra input channel;
* ``plain``: fixed windows on a grid, no augmentation, one WDCNN on normalised raw windows, 20 % of the
  records held out for validation.

Precedence: the recipe's values, then the ``[train]`` table of ``--config``, then ``--set`` and the
dedicated flags.  The declarations make :data:`TABLE`, the training options' table of the one option registry
(:mod:`generator.validation`): a bad value is a :class:`generator.errors.ConfigError` in its one wording, naming
the option as the user wrote it (``--epochs 0: must be an integer >= 1``, ``train.toml: train.lr = -1: must be
a number > 0 and <= 3.40282e+38``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..errors import ConfigError
from ..validation import Option, Table, refuse, written as _written
from . import CLASSES

RECIPES_HELP = {"sim2real": "random windows, random gain and sign, band envelope order spectra, "
                            "a 6-model ensemble (the default: the best recipe for real machines)",
                "plain": "grid windows, no augmentation, one WDCNN on normalised windows, 20 % validation"}
GROUPS = ("augment",)

# ``faultgen adapt``'s methods and their sources (here, torch-free, so that the CLI's parser imports no torch;
# implemented in :mod:`generator.ml.adapt`)
ADAPT_METHODS = {
    "adabn": "AdaBN: Li, Wang, Shi, Liu & Hou, ICLR workshop 2017 (arXiv 1603.04779); Pattern Recognition 80 (2018)",
    "cbst": "AdaBN, then record-level class-balanced self-training: Zou, Yu, Vijaya Kumar & Wang, ECCV 2018",
    "coral": "AdaBN, then Deep CORAL: Sun & Saenko, ECCV 2016 workshops (LNCS 9915)",
}
DEFAULT_ADAPT_METHOD = "cbst"


FLOAT32_MAX = 3.4028234663852886e38


def corpus_arguments(parser, allow_incomplete: bool = True) -> None:
    """The options of every command that reads a corpus (``--data``): ``--no-verify`` (dest ``no_verify``) and,
    with ``allow_incomplete``, ``--allow-incomplete`` (dest ``allow_incomplete``).  Pass them on as
    ``verify=not args.no_verify, allow_incomplete=args.allow_incomplete`` to
    :func:`generator.io.snapshot.open_corpus` (or :class:`generator.ml.train.Corpus`, :func:`generator.ml.train.train`)."""
    parser.add_argument("--no-verify", action="store_true",
                        help="do not check each shard's sha256 against the corpus manifest when it is opened (for a "
                             "corpus checked already, e.g. by faultgen inspect --verify; sizes and file identity are "
                             "still checked)")
    if allow_incomplete:
        parser.add_argument("--allow-incomplete", action="store_true",
                            help="read a corpus whose sweep has not finished (default: refuse, naming it)")


def opt(default, kind: str, help: str, *, low=None, high=None, low_open: bool = False, high_open: bool = False,
        choices=None,
        optional: bool = False, flag: str | None = None, group: str | None = None, execution: bool = False):
    """A config field with its declaration: ``kind`` one of int, float, bool, str, strs (list of str),
    pair (two floats), transform (a chain string or spec list); ``optional``: None allowed;
    ``execution``: changes how, not what, is computed (kept out of the config hash)."""
    spec = dict(kind=kind, help=help, low=low, high=high, low_open=low_open, high_open=high_open, choices=choices,
                optional=optional, whole_floats=False)
    meta = dict(spec=spec, kind=kind, help=help, choices=choices, flag=flag, group=group, execution=execution)
    if callable(default):
        return field(default_factory=default, metadata=meta)
    return field(default=default, metadata=meta)


def _sim2real_transform():
    from .transforms import BandEnvelopeOrder

    return [BandEnvelopeOrder().spec()]


@dataclass
class TrainConfig:
    """Every option of ``faultgen train`` (defaults: the ``sim2real`` recipe); see the module docstring."""

    recipe: str = opt("sim2real", "str", "the preset the other options start from", choices=("sim2real", "plain"))
    # what the network sees
    window: int = opt(4096, "int", "samples per window", low=1)
    windows: str = opt("random", "str", "how training windows are drawn: 'grid' (every stride samples, fixed) "
                       "or 'random' (windows_per_record random offsets per record, new every epoch)",
                       choices=("grid", "random"))
    stride: int | None = opt(None, "int", "samples between grid window starts (unset: the window)", low=1,
                             optional=True)
    windows_per_record: int = opt(4, "int", "random windows per record and epoch", low=1)
    channels: list[str] | None = opt(None, "strs", "signal channels to train on (unset: sensor, else y, else the "
                                     "first)", optional=True, flag="--channel")
    transform: Any = opt(_sim2real_transform, "transform", "window transform: normalize, envelope, order, "
                         "envorder, none, a comma chain such as envelope,normalize, or a list of spec tables")
    classes: list[str] = opt(lambda: list(CLASSES), "strs", "class names, in the model's output order", flag="")
    # the network and the optimiser
    members: int = opt(6, "int", "models trained side by side and averaged (an ensemble when > 1)", low=1)
    coord: bool = opt(True, "bool", "give the network the position along its input (the order, for a spectrum) "
                      "as an extra channel")
    epochs: int = opt(12, "int", "passes over the training windows", low=1)
    batch_size: int = opt(64, "int", "windows per optimiser step", low=1)
    # the optimiser steps in float32: a rate or decay beyond float32's range cannot be applied at all
    lr: float = opt(1e-3, "float", "peak learning rate of the one-cycle schedule", low=0, low_open=True,
                    high=FLOAT32_MAX)
    weight_decay: float = opt(1e-4, "float", "AdamW weight decay", low=0, high=FLOAT32_MAX)
    class_weights: str = opt("balanced", "str", "weight the loss by inverse class frequency ('balanced') or not",
                             choices=("balanced", "none"))
    seed: int = opt(0, "int", "seed of the weights, dropout, shuffling, window offsets, augmentation and split",
                    low=0)
    # validation
    val_fraction: float = opt(0.0, "float", "share of records held out for validation, split by record or "
                              "group (0: none)",
                              low=0, high=1, high_open=True)
    group_by: list[str] | None = opt(None, "strs", "keep records sharing this params column on one side of the "
                                     "split (repeatable; default: a record index's group column where it has one)",
                                     optional=True)
    num_workers: int = opt(0, "int", "DataLoader worker processes (grid windows)", low=0, flag="--workers",
                           execution=True)
    # the augmentation step (generator.ml.sim2real.augment); [train.augment] in TOML, augment.NAME in --set
    augment_kind: str = opt("sim2real", "str", "the augmentation of every training window: 'sim2real' (sensor-"
                            "agnostic: a random gain and sign; the machine is in the corpus) or 'none'",
                            choices=("sim2real", "none"), group="augment")
    augment_gain: tuple = opt((0.5, 2.0), "pair", "log-uniform range of the factor each window is multiplied by "
                              "(a sensor's sensitivity, g or m/s^2), [low, high]; [1, 1]: off", low=0,
                              low_open=True, group="augment")
    augment_polarity: float = opt(0.5, "float", "probability that a window's sign is flipped (a sensor mounted "
                                  "the other way round)", low=0, high=1, group="augment")

    # --- presets ----------------------------------------------------------------------------------------
    @classmethod
    def preset(cls, recipe: str = "sim2real", **values) -> "TrainConfig":
        """The config of ``recipe`` with ``values`` (attribute names) replaced; checked."""
        TABLE.by_key["recipe"].check(recipe, "--recipe")
        cfg = dataclasses.replace(cls(), recipe=recipe, **RECIPES[recipe])
        for name, value in values.items():
            cfg.set(key_of(name), value)
        cfg.check()
        return cfg

    # --- keys, values, checks ---------------------------------------------------------------------------
    def set(self, key: str, value: Any, origin: str | None = None) -> None:
        """Set option ``key`` (``epochs``, ``augment.polarity``) after checking ``value``; ``origin`` names the
        option as the user wrote it, for the error message (default ``key = value``)."""
        option = TABLE.lookup(key, as_written=origin)
        setattr(self, FIELDS[key].name, option.check(value, as_written=origin))

    def get(self, key: str) -> Any:
        return getattr(self, FIELDS[key].name)

    def check(self) -> None:
        """Every value against its declaration, then the rules between options."""
        for key, f in FIELDS.items():
            TABLE.by_key[key].check(getattr(self, f.name))
        lo, hi = self.augment_gain
        if lo > hi:
            raise refuse("augment.gain", list(self.augment_gain), "[low, high] with low <= high")
        if self.augment_kind == "sim2real" and self.windows == "grid":
            raise refuse("augment.kind", self.augment_kind, "'none' with windows = 'grid' (sim2real draws fresh "
                         "windows every epoch: windows = 'random')")

    def group(self, name: str) -> dict[str, Any]:
        """The options of one group without the prefix: ``group("augment")["polarity"]``."""
        return {key.split(".", 1)[1]: getattr(self, f.name) for key, f in FIELDS.items()
                if f.metadata["group"] == name}

    def to_dict(self) -> dict[str, Any]:
        """{key: value} of every option, JSON types (what the model file records)."""
        out = {}
        for key, f in FIELDS.items():
            v = getattr(self, f.name)
            out[key] = list(v) if isinstance(v, tuple) else v
        return out

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> "TrainConfig":
        """The inverse of :meth:`to_dict` (a model file's ``train_config``).  Options of :data:`RETIRED`
        (a model file of an earlier version) are left out: see :func:`retired_options`."""
        cfg = cls.preset(doc.get("recipe", "sim2real"))
        for key, value in doc.items():
            if key in RETIRED:
                continue
            cfg.set(key, value)
        cfg.check()
        return cfg

    def identity(self) -> dict[str, Any]:
        """:meth:`to_dict` without the execution options (what the config hash covers)."""
        return {k: v for k, v in self.to_dict().items() if not FIELDS[k].metadata["execution"]}


RETIRED = frozenset(f"augment.{name}" for name in (
    "mix_directions", "am_shaft", "am_line", "line_hz", "rev_impacts", "colored", "spikes", "emi", "tones",
    "ball_gate", "weak", "weak_ratio", "shaft_comb", "rotating_load"))
"""Training options that model files of versions that imitated the machine at training time carry and this version no longer has: the
training-time physics imitations, now in the corpus.  They only shaped the training windows, so such a
model still evaluates as before; adapting or fine-tuning it draws source windows with today's augmentation."""


def retired_options(doc: Mapping[str, Any]) -> list[str]:
    """The keys of :data:`RETIRED` in a model file's ``train_config``."""
    return sorted(k for k in doc if k in RETIRED)


RECIPES: dict[str, dict[str, Any]] = {
    "sim2real": {},  # the field defaults
    "plain": dict(window=2048, windows="grid", epochs=10, members=1, coord=False, transform="normalize",
                  val_fraction=0.2, augment_kind="none"),
}


def key_of(name: str) -> str:
    """Attribute name -> option key (``augment_gain`` -> ``augment.gain``)."""
    for g in GROUPS:
        if name.startswith(g + "_"):
            return f"{g}.{name[len(g) + 1:]}"
    return name


FIELDS: dict[str, dataclasses.Field] = {key_of(f.name): f for f in dataclasses.fields(TrainConfig)}
"""Option key -> dataclass field, in declaration order."""


def flag_of(key: str) -> str | None:
    """The dedicated command-line flag of a top-level option ('' in the metadata: none; groups: --set only)."""
    f = FIELDS[key]
    if f.metadata["group"] is not None or f.metadata["flag"] == "":
        return None
    return f.metadata["flag"] or "--" + key.replace("_", "-")


def _transform_reason(value) -> str | None:
    """None when ``value`` is a transform chain or spec list :mod:`generator.ml.transforms` builds, else why not."""
    from .transforms import from_spec

    try:
        from_spec(value)
    except (ConfigError, ValueError) as exc:
        return str(exc)
    return None


TABLE = Table("training", "training option", tuple(
    Option(key, f.metadata["spec"]["kind"], f.default_factory if f.default is dataclasses.MISSING else f.default,
           **{k: v for k, v in f.metadata["spec"].items() if k != "kind"}, flag=flag_of(key),
           valid=_transform_reason if f.metadata["kind"] == "transform" else None)
    for key, f in FIELDS.items()), title="Training options", intro=(
    "The options of `faultgen train` (the fault classifier): the `[train]` table of `--config TRAIN.toml` "
    "(`[train.augment]` for the `augment.` ones), `--set KEY=VALUE`, the flag named here, and "
    "`generator.train(options=...)`.  Defaults are the `sim2real` recipe's; `--recipe plain` changes some."))
"""The training options as a table of the one option registry (:mod:`generator.validation`)."""


def check_value(f: dataclasses.Field, value: Any, origin: str) -> Any:
    """``value`` checked against the declaration of field ``f`` and normalised; ConfigError naming ``origin``
    (the option as the user wrote it)."""
    return TABLE.by_key[key_of(f.name)].check(value, as_written=origin)


def read_table(path: str | Path) -> dict[str, Any]:
    """The ``[train]`` table of a TOML file as {key: value} (``[train.augment]`` as ``augment.NAME``)."""
    from ..config import read_toml

    doc = read_toml(path)
    table = doc.get("train")
    if not isinstance(table, dict):
        raise ConfigError(f"{path}: no [train] table")
    out = {}
    for name, value in table.items():
        if name in GROUPS and isinstance(value, dict):
            out.update({f"{name}.{k}": v for k, v in value.items()})
        else:
            out[name] = value
    return out


def parse_set(text: str, example: str = "augment.polarity=0.3") -> tuple[str, Any]:
    """``KEY=VALUE`` -> (key, value); VALUE is a TOML value, else a bare string (``example``: the one a
    refusal shows)."""
    import tomllib

    key, sep, raw = (s.strip() for s in text.partition("="))
    if not sep or not key:
        raise ConfigError(f"--set {text!r}: expected KEY=VALUE, e.g. --set {example}")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def resolve(recipe: str | None = None, config_file: str | Path | None = None, sets: Iterable[str] = (),
            flags: Mapping[str, tuple[Any, str]] | None = None) -> TrainConfig:
    """The config of a ``faultgen train`` call: the recipe (``--recipe``, else the file's ``recipe``, else
    ``sim2real``), then the file's ``[train]`` table, then ``--set KEY=VALUE``, then the dedicated flags
    (``flags``: {key: (value, as written)})."""
    table = read_table(config_file) if config_file is not None else {}
    flags = dict(flags or {})
    if recipe is None:
        recipe = table.get("recipe", "sim2real")
        TABLE.by_key["recipe"].check(recipe, as_written=f"{config_file}: {_written('train.recipe', recipe)}")
    else:
        TABLE.by_key["recipe"].check(recipe, "--recipe")
    cfg = TrainConfig.preset(recipe)
    for key, value in table.items():
        if key != "recipe":
            cfg.set(key, value, f"{config_file}: {_written('train.' + key, value)}")
    for text in sets:
        key, value = parse_set(text)
        if key == "recipe":
            raise ConfigError(f"--set {text}: give the recipe with --recipe")
        cfg.set(key, value, f"--set {text}")
    for key, (value, written) in flags.items():
        cfg.set(key, value, written)
    cfg.check()
    return cfg
