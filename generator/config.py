"""A config's two forms: the flat file form, checked against the registry, and the typed :class:`Config`.

**The flat form** is the file format: TOML, ``--set SECTION.KEY=VALUE``, the HDF5 ``params/`` columns and
the canonical hash all speak it.  A resolved flat config is a dict ``{"section.name": value}`` holding
every registry key (:mod:`generator.params`; defaults filled in, each value type- and range-checked), in
registry order (:func:`resolve`); :func:`nest` turns it into the TOML/JSON shape and :func:`to_json` into
the canonical JSON a record stores and hashes.  The sweep engine plans in this form.

**The typed form** is what the simulation reads: :class:`Config`, frozen dataclasses per section
(``cfg.operating.speed_rpm``, ``cfg.structure.modes[0].hz``), made once at the boundary by
:meth:`Config.from_flat` and turned back by :meth:`Config.to_flat` (the same dict, so the same hash).
Below the boundary nothing indexes a flat config.  :func:`build` is the one way in, for the CLI
(:func:`load`: a TOML path and ``--set`` texts) and for Python callers (a path, a nested or a flat dict,
and overrides); both return a :class:`Config`.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import operator
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

from .io.hashing import canonical_json
from .params import BY_KEY, OMITTED_WHEN_UNSET, PARAMS, SECTIONS, ConfigError, lookup, parse_fault_type
from .bearing import own_bearing
from .errors import warn
from .validation import refuse, unknown


def flatten(doc: Mapping[str, Any], *, source: str = "config") -> dict[str, Any]:
    """{section: {name: v}} (plus top-level scalars) -> {"section.name": v}; unknown keys are errors."""
    flat: dict[str, Any] = {}
    if isinstance(doc.get("sweep"), Mapping) or isinstance(doc.get("static"), Mapping):
        raise ConfigError(f"{source}: a sweep config (it has [{'sweep' if 'sweep' in doc else 'static'}]): run it "
                          "with faultgen sweep, or give a one-record config (configs/cwru_ball.toml, ...)")
    for name, value in doc.items():
        if isinstance(value, Mapping):
            if name not in SECTIONS:
                close = difflib.get_close_matches(name, SECTIONS, n=1)
                hint = f" (did you mean [{close[0]}]?)" if close else ""
                raise ConfigError(f"{name}: unknown section in {source}{hint}")
            for sub, subvalue in value.items():
                key = f"{name}.{sub}"
                if isinstance(subvalue, Mapping):
                    raise ConfigError(f"{key}: unexpected table in {source}")
                lookup(key)
                flat[key] = subvalue
        else:
            if name in SECTIONS:
                raise ConfigError(f"{name}: expected a [{name}] table in {source}, got {value!r}")
            lookup(name)
            flat[name] = value
    return flat


def nest(flat: Mapping[str, Any]) -> dict[str, Any]:
    """{"section.name": v} -> {section: {name: v}}; None values are dropped (TOML has no null)."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        if "." in key:
            section, name = key.split(".", 1)
            out.setdefault(section, {})[name] = value
        else:
            out[key] = value
    return out


def parse_override(text: str, extra_keys: Iterable[str] = ()) -> tuple[str, Any]:
    """``SECTION.KEY=VALUE`` -> (key, value); VALUE is read as a TOML value, else as a bare string.
    The key must be a registry key or one of ``extra_keys``.  ``none`` unsets an optional number (TOML has
    no null: ``--set sensor.angle_deg=none`` is the key left out, its default)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected SECTION.KEY=VALUE")
    key, raw = (s.strip() for s in text.split("=", 1))
    if key not in extra_keys:
        if key not in BY_KEY:  # named as written on the command line, not blamed on a config file
            raise unknown(key, "key", [*BY_KEY, *extra_keys], as_written=f"--set {text}")
        param = lookup(key)
        if raw.lower() == "none" and param.optional and param.kind != "str":
            return key, None
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def resolve(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Every registry key with defaults filled in and each value type- and range-checked.

    Cross-key rules that need no physics are checked here too; the ones that need the bearing or
    the static solution (defect larger than the ball, step size too large) live in
    :func:`generator.simulator.prepare`.
    """
    for key in flat:
        lookup(key)
    cfg = {p.key: p.check(flat.get(p.key, p.default)) for p in PARAMS}
    own_bearing(_bearing_keys(flat))  # a bearing of its own gives its geometry (generator.bearing.own_bearing)
    ftype, size = cfg["fault.type"], cfg["fault.size_mm"]
    if ftype == "none" and size != 0:
        raise refuse("fault.size_mm", size, "0 for a healthy bearing (fault.type = 'none')")
    if ftype != "none" and size <= 0:
        raise refuse("fault.size_mm", size, f"> 0 for fault.type = {ftype!r}")
    return cfg


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file, with one-line errors naming the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark (Windows editors write one) is dropped
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such config file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason}); TOML files are UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML ({exc})") from None


def build(source: str | Path | Mapping[str, Any] | None = None,
          overrides: Mapping[str, Any] | None = None) -> "Config":
    """The typed, resolved config of ``source`` with ``overrides`` applied.

    ``source``: None (every default), a TOML file path, or a dict in TOML's nested shape
    (``{"fault": {"type": "ball"}}``), in the flat shape (``{"fault.type": "ball"}``) or mixed.
    ``overrides``: ``{"section.name": value}``, applied last.  Every key is checked against the
    registry; a mistake raises one :class:`ConfigError` naming the key (or the file).
    """
    if source is None:
        flat: dict[str, Any] = {}
    elif isinstance(source, (str, Path)):
        flat = flatten(read_toml(source), source=str(source))
    elif isinstance(source, Mapping):
        flat = flatten(source)
    else:
        raise ConfigError(f"config: expected a TOML path or a dict, got {type(source).__name__}")
    for key, value in (overrides or {}).items():
        lookup(key)
        flat[key] = value
    cfg = Config.from_flat(flat)
    derived = own_bearing(_bearing_keys(flat))
    if derived:
        warn(derived)
    return cfg


def _bearing_keys(flat: Mapping[str, Any]) -> dict[str, Any]:
    """The ``bearing.*`` keys of a flat config as ``{name: value}``."""
    return {k.split(".", 1)[1]: v for k, v in flat.items() if k.startswith("bearing.")}


def load(path: str | Path | None = None, overrides: Iterable[str] = ()) -> "Config":
    """Read a TOML config (or start from defaults), apply ``--set SECTION.KEY=VALUE`` texts and resolve."""
    return build(path, dict(parse_override(text) for text in overrides))


def to_json(cfg: "Config | Mapping[str, Any]") -> str:
    """Canonical JSON of a resolved config, typed or flat (sorted keys, no whitespace): what a record file
    stores as ``config_json`` (and hashes as ``config_sha256``)."""
    flat = cfg.to_flat() if isinstance(cfg, Config) else cfg
    return canonical_json(nest({k: v for k, v in flat.items() if v is not None or k not in OMITTED_WHEN_UNSET}))


def from_json(text: str) -> dict[str, Any]:
    """Inverse of :func:`to_json` (for reading a config back from a file's attrs)."""
    return resolve(flatten(json.loads(text)))


# --- the typed form ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BearingConfig:
    """``[bearing]``: the preset and any dimension that replaces the preset's (None: the preset's value)."""

    preset: str
    n_balls: int | None
    ball_diameter_mm: float | None
    pitch_diameter_mm: float | None
    bore_diameter_mm: float | None
    outer_diameter_mm: float | None
    contact_angle_deg: float | None
    ball_mass_kg: float | None


@dataclass(frozen=True)
class OperatingConfig:
    """``[operating]``: shaft speed and its profile, external loads."""

    speed_rpm: float
    radial_load_n: float
    lateral_load_n: float
    speed_profile: str
    speed_end_rpm: float | None
    fluctuation_percent: float
    fluctuation_hz: float


@dataclass(frozen=True)
class FaultConfig:
    """``[fault]``: the defect(s); ``kinds`` is ``type`` split into single defects (() for a healthy bearing)."""

    type: str
    size_mm: float
    depth_mm: float
    position_deg: float
    ball_index: int
    ball_wander: float

    @property
    def kinds(self) -> tuple[str, ...]:
        return parse_fault_type(self.type)


@dataclass(frozen=True)
class ModelConfig:
    """``[model]``: the bearing model's switches and constants, the integration step and settle time."""

    deformation: bool
    kinematics: str
    impact_force: bool
    dt_s: float
    mass_kg: float
    damping_ns_per_m: float
    damping_per_stiffness_s: float | None
    friction_coefficient: float
    clearance_um: float
    contact_stiffness: float | None
    contact_exponent: float
    delta_star: float
    gravity: bool
    slip_percent: float
    settle_s: float


@dataclass(frozen=True)
class TransferConfig:
    """``[transfer]``: the housing and the sensor resonator of the general kernel."""

    housing: bool
    housing_mass_kg: float
    housing_stiffness_n_per_m: float
    housing_damping_ns_per_m: float
    resonance_hz: float
    resonance_damping_ratio: float


@dataclass(frozen=True)
class RotorConfig:
    """``[rotor]``: forces on the inner ring that turn with the shaft."""

    unbalance_g_mm: float
    unbalance_phase_deg: float
    runout_1x_n: float
    runout_1x_phase_deg: float
    misalignment_2x_n: float
    misalignment_2x_phase_deg: float


@dataclass(frozen=True)
class MotorConfig:
    """``[motor]``: the supply frequency and the electromagnetic pull."""

    line_hz: float
    em_force_n: float
    em_harmonics: int
    em_harmonic_ratio: float


@dataclass(frozen=True)
class ModeConfig:
    """One structural mode (``structure.mode<k>_*``); off when both gains are 0."""

    hz: float
    damping_ratio: float
    gain_x: float
    gain_y: float
    form: str

    @property
    def is_on(self) -> bool:
        return self.gain_x != 0.0 or self.gain_y != 0.0


@dataclass(frozen=True)
class StructureConfig:
    """``[structure]``: the structural modes between housing and sensor (``modes[k - 1]`` is mode k) and the
    direct path's gain."""

    modes: tuple[ModeConfig, ...]
    direct_gain: float


@dataclass(frozen=True)
class SensorConfig:
    """``[sensor]``: the accelerometer's direction (None: channels x and y)."""

    angle_deg: float | None


@dataclass(frozen=True)
class AcquisitionConfig:
    """``[acquisition]``: the DAQ's filters and the ADC (0: off)."""

    highpass_hz: float
    highpass_order: int
    lowpass_hz: float
    lowpass_order: int
    bits: int
    full_scale_m_s2: float


@dataclass(frozen=True)
class BackgroundConfig:
    """``[background]``: the machine's sources that are not white (each off at a level of 0)."""

    floor_rms: float
    slope_db_per_octave: float
    floor_corner_hz: float
    band_rms: float
    band_hz: float
    band_width_hz: float
    emi_rms: float
    emi_hz: float
    emi_modulation: float
    emi_modulation_order: int
    impact_rate_hz: float
    impact_peak_m_s2: float
    impact_mode_hz: float
    impact_damping_ratio: float
    shaft_comb_rms: float
    shaft_comb_harmonics: int
    shaft_comb_mode_hz: float
    shaft_comb_damping_ratio: float
    rotor_bar_rms: float
    rotor_bars: int | None

    @property
    def is_on(self) -> bool:
        return any(level > 0 for level in (self.floor_rms, self.band_rms, self.emi_rms, self.impact_rate_hz,
                                           self.shaft_comb_rms, self.rotor_bar_rms))


@dataclass(frozen=True)
class SignalConfig:
    """``[signal]``: the record's length and rate, white noise, a recorded background."""

    duration_s: float
    fs_hz: float
    snr_db: float | None
    noise_rms: float
    background_file: str | None
    background_scale: float


N_MODES = sum(1 for p in PARAMS if p.section == "structure" and re.fullmatch(r"mode\d+_hz", p.name))
"""The structural modes the registry defines (``structure.mode1_*`` .. ``structure.mode<N>_*``)."""


@dataclass(frozen=True)
class Config:
    """A resolved config, typed: one frozen dataclass per registry section, the root ``seed`` beside them.

    Made from the flat form by :meth:`from_flat` (which resolves it: defaults, checks) and turned back by
    :meth:`to_flat`, the same dict in registry order (so :func:`to_json` and the hash are unchanged)."""

    seed: int
    bearing: BearingConfig
    operating: OperatingConfig
    fault: FaultConfig
    model: ModelConfig
    transfer: TransferConfig
    rotor: RotorConfig
    motor: MotorConfig
    structure: StructureConfig
    sensor: SensorConfig
    acquisition: AcquisitionConfig
    background: BackgroundConfig
    signal: SignalConfig

    @classmethod
    def from_flat(cls, flat: Mapping[str, Any]) -> "Config":
        """The typed config of a flat one (resolved here: defaults filled in, every value checked)."""
        cfg = resolve(flat)
        sections = {name: kind(*[cfg[key] for key in keys]) for name, kind, keys in _LAYOUT}
        modes = tuple(ModeConfig(*[cfg[key] for key in keys]) for keys in _MODE_KEYS)
        return cls(seed=cfg["seed"], structure=StructureConfig(modes, cfg["structure.direct_gain"]), **sections)

    def to_flat(self) -> dict[str, Any]:
        """The resolved flat form, every registry key in registry order: what :func:`resolve` returns."""
        values: dict[str, Any] = {"seed": self.seed, "structure.direct_gain": self.structure.direct_gain}
        for name, kind, keys in _LAYOUT:
            values.update(zip(keys, _FIELDS_OF[kind](getattr(self, name))))
        for mode, keys in zip(self.structure.modes, _MODE_KEYS):
            values.update(zip(keys, _FIELDS_OF[ModeConfig](mode)))
        return {key: values[key] for key in _REGISTRY_ORDER}

    def with_keys(self, overrides: Mapping[str, Any]) -> "Config":
        """This config with registry keys replaced (``{"fault.size_mm": 0.3}``), resolved and checked again."""
        for key in overrides:
            lookup(key)
        return Config.from_flat({**self.to_flat(), **overrides})


_SECTION_CLASSES = {"bearing": BearingConfig, "operating": OperatingConfig, "fault": FaultConfig,
                    "model": ModelConfig, "transfer": TransferConfig, "rotor": RotorConfig, "motor": MotorConfig,
                    "sensor": SensorConfig, "acquisition": AcquisitionConfig, "background": BackgroundConfig,
                    "signal": SignalConfig}
_LAYOUT = tuple((name, kind, tuple(f"{name}.{g.name}" for g in dataclasses.fields(kind)))
                for name, kind in _SECTION_CLASSES.items())
"""Each plain section: its name, its class, the flat keys of its fields in field order."""
_MODE_KEYS = tuple(tuple(f"structure.mode{k}_{m.name}" for m in dataclasses.fields(ModeConfig))
                   for k in range(1, N_MODES + 1))
_REGISTRY_ORDER = tuple(p.key for p in PARAMS)


def _getter(kind):
    names = [g.name for g in dataclasses.fields(kind)]
    get = operator.attrgetter(*names)
    return get if len(names) > 1 else (lambda obj: (get(obj),))  # attrgetter of one name gives the value itself


_FIELDS_OF = {kind: _getter(kind) for kind in (*_SECTION_CLASSES.values(), ModeConfig)}
"""A section's field values as a tuple, in field order."""
_TYPED_KEYS = ["seed", "structure.direct_gain", *(k for keys in _MODE_KEYS for k in keys),
               *(k for _, _, keys in _LAYOUT for k in keys)]
if sorted(_TYPED_KEYS) != sorted(BY_KEY):
    raise AssertionError("generator.config.Config and the registry disagree: registry keys without a field "
                         f"{sorted(set(BY_KEY) - set(_TYPED_KEYS))}, fields without a registry key "
                         f"{sorted(set(_TYPED_KEYS) - set(BY_KEY))}")


__all__ = ["ConfigError", "Config", "BearingConfig", "OperatingConfig", "FaultConfig", "ModelConfig", "TransferConfig",
           "RotorConfig", "MotorConfig", "ModeConfig", "StructureConfig", "SensorConfig", "AcquisitionConfig",
           "BackgroundConfig", "SignalConfig", "N_MODES", "build", "load", "resolve", "flatten", "nest",
           "parse_override", "to_json", "from_json", "read_toml", "BY_KEY"]
