"""The one registry of configuration keys.

Every key a config may hold is defined here once: section, name, type, default, unit, valid range and
help text.  The TOML loader, the ``--set`` overrides, the error messages, the HDF5 ``params/`` columns
and the generated docs (``faultgen keys``) all read this table, so they cannot disagree.

A default of ``None`` means "not set": for bearing keys it means "take the preset's value", for
``signal.snr_db`` it means "no noise".
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any

from .errors import ConfigError

DEFECT_KINDS = ("outer_race", "inner_race", "ball")
"""Single defects; ``fault.type`` is ``"none"``, one of these, or several joined by ``+``."""

FAULT_TYPES = ("none",) + DEFECT_KINDS
"""The single-class values of ``fault.type`` (combinations such as ``"outer_race+ball"`` are valid too)."""

CLASSES = ("normal", "outer_race", "inner_race", "ball", "compound")
"""Class names of the ``label`` dataset; ``fault.type = "none"`` is ``normal``, two or more defects are
``compound`` (the record's ``fault_type`` column names them)."""


def parse_fault_type(value: str) -> tuple[str, ...]:
    """``"outer_race+ball"`` -> ("outer_race", "ball"); ``"none"`` -> (); ConfigError if invalid."""
    if value == "none":
        return ()
    parts = tuple(value.split("+"))
    bad = [p for p in parts if p not in DEFECT_KINDS]
    if bad or len(set(parts)) != len(parts):
        raise ConfigError(f"fault.type: {value!r} is not 'none', one of {', '.join(map(repr, DEFECT_KINDS))}, "
                          "or distinct ones joined by '+'")
    return parts


def class_of(fault_type: str) -> str:
    parts = parse_fault_type(fault_type)
    return "normal" if not parts else parts[0] if len(parts) == 1 else "compound"

PRESET_NAMES = ("paper-6205", "cwru-6205-2rs", "cwru-6203-2rs")


@dataclass(frozen=True)
class Param:
    section: str
    name: str
    kind: str  # "float", "int", "bool", "str"
    default: Any
    unit: str
    help: str
    column: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False  # True: value must be > low (not >=)
    choices: tuple[str, ...] | None = None
    optional: bool = False  # None is a valid value

    @property
    def key(self) -> str:
        return f"{self.section}.{self.name}" if self.section else self.name

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"<= {self.high:g}")
        return " and ".join(parts) if parts else "any"

    def check(self, value: Any) -> Any:
        """Return ``value`` coerced to this key's type, or raise ConfigError naming the key."""
        if value is None:
            if self.optional:
                return None
            raise ConfigError(f"{self.key}: a value is required")
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ConfigError(f"{self.key}: expected true or false, got {value!r}")
            return value
        if self.kind == "str":
            if not isinstance(value, str):
                raise ConfigError(f"{self.key}: expected a string, got {value!r}")
            if self.choices and value not in self.choices:
                raise ConfigError(f"{self.key}: {value!r} is not {self.range_text()}")
            if self.key == "fault.type":
                parse_fault_type(value)
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{self.key}: expected a number, got {value!r}")
        if self.kind == "int":
            if isinstance(value, float) and not value.is_integer():
                raise ConfigError(f"{self.key}: expected an integer, got {value!r}")
            value = int(value)
        else:
            value = float(value)
            if not math.isfinite(value):
                raise ConfigError(f"{self.key}: expected a finite number, got {value!r}")
        bad_low = self.low is not None and (value <= self.low if self.low_open else value < self.low)
        bad_high = self.high is not None and value > self.high
        if bad_low or bad_high:
            unit = f" {self.unit}" if self.unit else ""
            raise ConfigError(f"{self.key} = {value!r}{unit} is out of range (must be {self.range_text()})")
        return value


def _p(section, name, kind, default, unit, help, column=None, **kw) -> Param:
    return Param(section, name, kind, default, unit, help, column or name, **kw)


PARAMS: tuple[Param, ...] = (
    _p("", "seed", "int", 0, "", "root random seed (noise, slip jitter)", low=0, high=2**63 - 1),
    # bearing: None means "take the preset's value"
    _p("bearing", "preset", "str", "paper-6205", "", "bearing geometry preset", column="bearing",
       choices=PRESET_NAMES),
    _p("bearing", "n_balls", "int", None, "", "number of rolling elements", low=3, high=64, optional=True),
    _p("bearing", "ball_diameter_mm", "float", None, "mm", "rolling element diameter D_r",
       low=0, low_open=True, high=200, optional=True),
    _p("bearing", "pitch_diameter_mm", "float", None, "mm", "pitch circle diameter d_m",
       low=0, low_open=True, high=2000, optional=True),
    _p("bearing", "outer_diameter_mm", "float", None, "mm", "outer ring diameter D_o (the paper's R_o = D_o/2)",
       low=0, low_open=True, high=3000, optional=True),
    _p("bearing", "contact_angle_deg", "float", None, "deg", "contact angle alpha", low=0, high=45,
       optional=True),
    _p("bearing", "ball_mass_kg", "float", None, "kg", "mass of one rolling element m_b",
       low=0, low_open=True, high=10, optional=True),
    # operating conditions
    _p("operating", "speed_rpm", "float", 1750.0, "rpm", "inner ring (shaft) speed n",
       low=0, low_open=True, high=60000),
    _p("operating", "radial_load_n", "float", 500.0, "N", "external radial load F_y (along +y, the load zone)",
       low=0, high=1e6),
    _p("operating", "lateral_load_n", "float", 0.0, "N", "external lateral load F_x", low=-1e6, high=1e6),
    _p("operating", "speed_profile", "str", "constant", "", "shaft speed over time: 'constant', 'ramp' "
       "(linear from speed_rpm to speed_end_rpm) or 'sine' (speed_rpm +/- fluctuation)",
       choices=("constant", "ramp", "sine")),
    _p("operating", "speed_end_rpm", "float", None, "rpm", "ramp end speed (speed_profile = 'ramp')",
       low=0, low_open=True, high=60000, optional=True),
    _p("operating", "fluctuation_percent", "float", 0.0, "%", "sine speed fluctuation amplitude",
       low=0, high=50),
    _p("operating", "fluctuation_hz", "float", 1.0, "Hz", "sine speed fluctuation frequency", low=0, high=1000),
    # fault
    _p("fault", "type", "str", "none", "", "'none', 'outer_race', 'inner_race', 'ball', or several defects "
       "joined by '+' (e.g. 'outer_race+ball')", column="fault_type"),
    _p("fault", "size_mm", "float", 0.0, "mm", "defect width L along the race (0 for a healthy bearing)",
       column="defect_size_mm", low=0, high=100),
    _p("fault", "depth_mm", "float", 0.28, "mm", "defect depth: the ball cannot drop deeper than the pit "
       "(CWRU's EDM pits are 0.28 mm deep)", column="defect_depth_mm", low=0, low_open=True, high=10),
    _p("fault", "position_deg", "float", 0.0, "deg",
       "outer-race defect centre from the load-zone centre (+y) in the cage's direction (CWRU @6 = 0, "
       "@3 = 90, @12 = 180); inner-race defect's angle at t = 0", column="defect_position_deg",
       low=-360, high=360),
    _p("fault", "ball_index", "int", 0, "", "which ball carries a ball defect", low=0, high=63),
    _p("fault", "ball_wander", "float", 0.0, "", "spin-axis wander of a defective ball: at its m-th contact "
       "passage the contact track runs ball_wander sin(theta_m) pit radii beside the pit's centre, theta_m "
       "a seeded random walk (0.25 rad per passage); the pit's chord along the track shortens, and the "
       "defect misses the track where the offset exceeds its radius (0: fixed spin axis, the defect on "
       "the track every time)", low=0, high=20),
    # model
    _p("model", "deformation", "bool", True, "", "include the contact-deformation terms delta_o (Eqs. 4-8, 18)"),
    _p("model", "kinematics", "str", "paper", "", "cage speed: 'paper' = Eq. 20 with R_o = D_o/2, "
       "'standard' = omega/2 (1 - D_r cos(alpha)/d_m)", choices=("paper", "standard")),
    _p("model", "impact_force", "bool", True, "", "apply the impact force F_s of Eqs. 18, 22"),
    _p("model", "dt_s", "float", 1e-5, "s", "fixed RK4 step", low=0, low_open=True, high=1e-3),
    _p("model", "mass_kg", "float", 0.6, "kg", "mass m moved by the contacts (inner ring, balls, shaft share)",
       low=0, low_open=True, high=1e4),
    _p("model", "damping_ns_per_m", "float", 1500.0, "N s/m", "bearing support damping C_b",
       low=0, high=1e7),
    _p("model", "friction_coefficient", "float", 0.1, "", "ball/outer-race friction factor mu (Eq. 26)",
       low=0, high=1),
    _p("model", "clearance_um", "float", 0.0, "um", "operating radial clearance C_r (Eq. 24): a CN bearing "
       "(5-20 um unmounted) on an interference-fit shaft keeps about none; negative: preload", low=-50, high=1000),
    _p("model", "contact_stiffness", "float", None, "N/mm^1.5", "Hertz constant K_p (Eq. 25); unset: "
       "2.15e5 sum_rho^-1/2 delta*^-3/2 from the preset", low=0, low_open=True, high=1e12, optional=True),
    _p("model", "contact_exponent", "float", 1.5, "", "Hertz exponent n (Eq. 25)", low=1, high=2),
    _p("model", "delta_star", "float", 0.1, "", "dimensionless contact deformation delta* (Eq. 4)",
       low=0, low_open=True, high=10),
    _p("model", "gravity", "bool", True, "", "include the weight m g along +y (Eq. 21)"),
    _p("model", "slip_percent", "float", 0.0, "%", "random slip of the cage and balls: the interval between "
       "successive ball passes varies by this percentage (real bearings slip 1-2%)", low=0, high=10),
    _p("model", "settle_s", "float", 0.05, "s", "simulated time discarded before the record starts",
       low=0, high=100),
    # transfer path: housing and sensor resonance (Sawalhi & Randall 2008)
    _p("transfer", "housing", "bool", False, "", "add a housing DOF (x, y) and a sensor resonator; off: the "
       "paper's 2-DOF model with the outer ring fixed and the inner ring's acceleration as the signal"),
    _p("transfer", "housing_mass_kg", "float", 6.0, "kg", "housing (pedestal) mass", low=0, low_open=True,
       high=1e5),
    _p("transfer", "housing_stiffness_n_per_m", "float", 1.5e7, "N/m", "housing support stiffness",
       low=0, low_open=True, high=1e12),
    _p("transfer", "housing_damping_ns_per_m", "float", 2200.0, "N s/m", "housing support damping",
       low=0, high=1e8),
    _p("transfer", "resonance_hz", "float", 3400.0, "Hz", "sensor-path resonance (a 1 kg resonator on the "
       "housing whose acceleration is the signal)", low=0, low_open=True, high=1e6),
    _p("transfer", "resonance_damping_ratio", "float", 0.06, "", "damping ratio of the sensor resonance",
       low=0, low_open=True, high=1),
    # signal
    _p("signal", "duration_s", "float", 1.0, "s", "record length", low=0, low_open=True, high=3600),
    _p("signal", "fs_hz", "float", 12000.0, "Hz", "output sample rate (anti-alias filtered)",
       low=0, low_open=True, high=1e7),
    _p("signal", "snr_db", "float", None, "dB", "additive white Gaussian noise; unset: no noise",
       low=-60, high=200, optional=True),
    _p("signal", "noise_rms", "float", 0.0, "m/s^2", "additive white Gaussian noise of a fixed RMS (a sensor "
       "floor, the same for every class; added after snr_db's noise)", low=0, high=1e6),
    _p("signal", "background_file", "str", None, "", "a recorded healthy signal (.npz with 'signal' and "
       "'fs_hz', or a faultgen .h5) into which the simulated response is mixed", optional=True),
    _p("signal", "background_scale", "float", 1.0, "", "factor converting the background to m/s^2 "
       "(9.80665 for a record in g)", low=0, high=1e6),
)

BY_KEY: dict[str, Param] = {p.key: p for p in PARAMS}
SECTIONS = tuple(dict.fromkeys(p.section for p in PARAMS if p.section))

assert len({p.column for p in PARAMS}) == len(PARAMS), "registry columns must be unique"


def lookup(key: str) -> Param:
    """The Param for ``key`` ("section.name"), or ConfigError suggesting the nearest key."""
    try:
        return BY_KEY[key]
    except KeyError:
        close = difflib.get_close_matches(key, BY_KEY, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(f"{key}: unknown key{hint}") from None


def defaults() -> dict[str, Any]:
    """A flat {key: default} dict of every registry key."""
    return {p.key: p.default for p in PARAMS}


def markdown_table() -> str:
    """The registry as a Markdown table (used for the docs)."""
    rows = ["| key | type | default | unit | range | help |", "| --- | --- | --- | --- | --- | --- |"]
    for p in PARAMS:
        rows.append(f"| `{p.key}` | {p.kind} | {p.default!r} | {p.unit} | {p.range_text()} | {p.help} |")
    return "\n".join(rows)
