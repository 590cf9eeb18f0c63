"""The one registry of configuration keys.

Every key a config may hold is defined here once: section, name, type, default, unit, valid range and
help text.  The TOML loader, the ``--set`` overrides, the error messages, the HDF5 ``params/`` columns
and the generated docs (``faultgen keys``) all read this table, so they cannot disagree.

A default of ``None`` means "not set": for bearing keys it means "take the preset's value", for
``signal.snr_db`` it means "no noise".
"""

from __future__ import annotations

from typing import Any

from .bearing import PRESETS
from .errors import ConfigError  # noqa: F401  (generator.config imports it from here)
from .validation import Option, Table, refuse

DEFECT_KINDS = ("outer_race", "inner_race", "ball")
"""Single defects; ``fault.type`` is ``"none"``, one of these, or several joined by ``+``."""

FAULT_TYPES = ("none",) + DEFECT_KINDS
"""The single-class values of ``fault.type`` (combinations such as ``"outer_race+ball"`` are valid too)."""

CLASSES = ("normal", "outer_race", "inner_race", "ball", "compound")
"""Class names of the ``label`` dataset; ``fault.type = "none"`` is ``normal``, two or more defects are
``compound`` (the record's ``fault_type`` column names them)."""

DIAGNOSIS_CLASSES = CLASSES[:4]
"""The four classes the classifier, the record index and the CWRU evaluation use (``generator.ml.CLASSES``)."""


def _fault_type_reason(value: str) -> str | None:
    parts = tuple(value.split("+"))
    return None if value == "none" or (all(p in DEFECT_KINDS for p in parts) and len(set(parts)) == len(parts)) \
        else ""


FAULT_TYPE_TEXT = "'none', or distinct ones of " + ", ".join(map(repr, DEFECT_KINDS)) + " joined by '+'"
"""The valid values of ``fault.type`` in words."""


def parse_fault_type(value: str) -> tuple[str, ...]:
    """``"outer_race+ball"`` -> ("outer_race", "ball"); ``"none"`` -> (); ConfigError if invalid."""
    if not isinstance(value, str) or _fault_type_reason(value) is not None:
        raise refuse("fault.type", value, FAULT_TYPE_TEXT)
    return () if value == "none" else tuple(value.split("+"))


def class_of(fault_type: str) -> str:
    parts = parse_fault_type(fault_type)
    return "normal" if not parts else parts[0] if len(parts) == 1 else "compound"

PRESET_NAMES = tuple(PRESETS)
"""The bearing presets (:data:`generator.bearing.PRESETS`), in their order there."""


Param = Option
"""A simulator key: an :class:`generator.validation.Option` whose ``section`` and ``name`` make its key and whose
``column`` names its ``params/`` column."""


PREFIXED_SECTIONS = ("rotor", "motor", "structure", "sensor", "acquisition", "background")
"""Sections whose ``params/`` columns carry the section's name (``sensor_angle_deg``, ``acquisition_bits``)."""


def _p(section, name, kind, default, unit, help, column=None, **kw) -> Param:
    if column is None:
        column = f"{section}_{name}" if section in PREFIXED_SECTIONS else name
    return Option(f"{section}.{name}" if section else name, kind, default, unit, help, column=column, **kw)


PARAMS: tuple[Param, ...] = (
    _p("", "seed", "int", 0, "", "root random seed (noise, slip jitter)", low=0, high=2**63 - 1),
    # bearing: None means "take the preset's value" (a bearing given by its dimensions alone: see
    # generator.bearing.own_bearing)
    _p("bearing", "preset", "str", "paper-6205", "", "bearing geometry preset", column="bearing",
       choices=PRESET_NAMES),
    _p("bearing", "n_balls", "int", None, "", "number of rolling elements", low=3, high=64, optional=True),
    _p("bearing", "ball_diameter_mm", "float", None, "mm", "rolling element diameter D_r",
       low=0, low_open=True, high=200, optional=True),
    _p("bearing", "pitch_diameter_mm", "float", None, "mm", "pitch circle diameter d_m",
       low=0, low_open=True, high=2000, optional=True),
    _p("bearing", "bore_diameter_mm", "float", None, "mm", "bore (inner ring inside diameter) D_i; with "
       "outer_diameter_mm it gives the pitch diameter (D_i + D_o)/2 where that is not set",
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
       "joined by '+' (e.g. 'outer_race+ball')", column="fault_type",
       range_note=FAULT_TYPE_TEXT, valid=_fault_type_reason),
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
       "'standard' = omega/2 (1 - D_r cos(alpha)/d_m), the data-sheet form that faultgen init, signatures and "
       "evaluate use (give it for a bearing of your own)", choices=("paper", "standard")),
    _p("model", "impact_force", "bool", True, "", "apply the impact force F_s of Eqs. 18, 22"),
    _p("model", "dt_s", "float", 1e-5, "s", "fixed RK4 step", low=0, low_open=True, high=1e-3),
    _p("model", "mass_kg", "float", 0.6, "kg", "mass m moved by the contacts (inner ring, balls, shaft share)",
       low=0, low_open=True, high=1e4),
    _p("model", "damping_ns_per_m", "float", 1500.0, "N s/m", "bearing support damping C_b (not used when "
       "model.damping_per_stiffness_s is set)", low=0, high=1e7),
    _p("model", "damping_per_stiffness_s", "float", None, "s", "C_b as a multiple of the bearing's contact "
       "stiffness at its static point (the largest eigenvalue of the stiffness matrix): C_b = this x k; "
       "rolling bearings 0.25e-5 to 2.5e-5 s (Kraemer, Dynamics of Rotors and Foundations, 1993); set, it "
       "replaces model.damping_ns_per_m (unset: that key)", low=0, high=1e-4, optional=True),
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
    # rotor and motor excitation, in the equations of motion (general kernel; off by default)
    _p("rotor", "unbalance_g_mm", "float", 0.0, "g mm", "rotor unbalance U = m e (ISO 21940-11: a G6.3 motor "
       "rotor of 8 kg at 1800 rpm may carry about 270 g mm): a force U omega^2 on the inner ring that turns "
       "with the shaft, so the load zone turns with it", low=0, high=1e7),
    _p("rotor", "unbalance_phase_deg", "float", 0.0, "deg", "direction of the unbalance force at t = 0, from "
       "the load direction (+y) towards +x", low=-360, high=360),
    _p("rotor", "runout_1x_n", "float", 0.0, "N", "bent shaft / misalignment: amplitude of a force turning at "
       "1 x shaft speed (independent of speed, unlike the unbalance)", low=0, high=1e6),
    _p("rotor", "runout_1x_phase_deg", "float", 0.0, "deg", "direction of the 1 x force at t = 0 from +y",
       low=-360, high=360),
    _p("rotor", "misalignment_2x_n", "float", 0.0, "N", "misalignment: amplitude of a force turning at 2 x shaft "
       "speed (the coupling's twice-per-revolution reaction)", low=0, high=1e6),
    _p("rotor", "misalignment_2x_phase_deg", "float", 0.0, "deg", "direction of the 2 x force at t = 0 from +y",
       low=-360, high=360),
    _p("motor", "line_hz", "float", 60.0, "Hz", "supply (line) frequency of the induction motor: 60 in the "
       "Americas (CWRU), 50 elsewhere", low=1, high=1000),
    _p("motor", "em_force_n", "float", 0.0, "N", "electromagnetic (unbalanced magnetic pull) force on the rotor at "
       "2 x line frequency, along the load direction (+y, the static eccentricity's)", low=0, high=1e6),
    _p("motor", "em_harmonics", "int", 1, "", "number of harmonics 2 k x line frequency, k = 1..em_harmonics",
       low=1, high=20),
    _p("motor", "em_harmonic_ratio", "float", 0.5, "", "amplitude of harmonic k+1 over harmonic k", low=0, high=1),
    # structural modes between the housing and the sensor (a linear stage at the integration rate)
    *[q for k, hz in ((1, 1000.0), (2, 2500.0), (3, 4500.0)) for q in (
        _p("structure", f"mode{k}_hz", "float", hz, "Hz", f"natural frequency of structural mode {k}",
           low=0, low_open=True, high=1e6),
        _p("structure", f"mode{k}_damping_ratio", "float", 0.05, "", f"damping ratio of structural mode {k}",
           low=0, low_open=True, high=1),
        _p("structure", f"mode{k}_gain_x", "float", 0.0, "", f"mode {k}'s shape along x: it is driven by gain_x a_x + "
           "gain_y a_y and adds gain_x (gain_y) times its response to the x (y) channel, so a mode with both gains "
           "couples x and y: its gain at resonance from input i to channel j is gain_i gain_j (both 0: mode off)",
           low=-1e3, high=1e3),
        _p("structure", f"mode{k}_gain_y", "float", 0.0, "", f"mode {k}'s shape along y (see mode{k}_gain_x)",
           low=-1e3, high=1e3),
        _p("structure", f"mode{k}_form", "str", "bandpass", "", f"mode {k}'s response, gain 1 at mode{k}_hz: "
           "'bandpass' 2 zeta w s / (s^2 + 2 zeta w s + w^2) (falls as 1/f on both sides) or 'accelerance' "
           "2 zeta s^2 / (s^2 + 2 zeta w s + w^2), a force-driven mode's acceleration (rises as f^2 below the "
           "resonance, flat at 2 zeta above it: the impacts' broadband content passes)",
           choices=("bandpass", "accelerance")))],
    _p("structure", "direct_gain", "float", 1.0, "", "gain of the direct path (the kernel's sensor acceleration) "
       "beside the structural modes; used only when a mode is on", low=0, high=1e3),
    # the accelerometer and the acquisition chain (at the output rate)
    _p("sensor", "angle_deg", "float", None, "deg", "accelerometer axis from the load direction (+y) towards +x: "
       "the record's channels become 'sensor' (acceleration along it) and 'cross' (along angle + 90 deg); "
       "0 gives y and x, 90 gives x and -y; unset: the channels are x and y", low=-360, high=360, optional=True),
    _p("acquisition", "highpass_hz", "float", 0.0, "Hz", "high-pass (AC coupling) cut-off of the DAQ, a causal "
       "Butterworth; 0: off", low=0, high=1e6),
    _p("acquisition", "highpass_order", "int", 1, "", "order of the high-pass", low=1, high=8),
    _p("acquisition", "lowpass_hz", "float", 0.0, "Hz", "anti-alias low-pass cut-off of the DAQ, a causal "
       "Butterworth (-3 dB); below signal.fs_hz / 2; 0: off", low=0, high=1e6),
    _p("acquisition", "lowpass_order", "int", 8, "", "order of the anti-alias low-pass", low=1, high=16),
    _p("acquisition", "bits", "int", 0, "", "ADC resolution: quantise to 2^bits levels over +-full_scale and "
       "clip there; 0: no quantisation", low=0, high=32, range_note="0 (off), or 2 to 32"),
    _p("acquisition", "full_scale_m_s2", "float", 490.3325, "m/s^2", "ADC full scale (+-), 50 g by default",
       low=0, low_open=True, high=1e7),
    # background sources that are not white (added at the output rate, before the acquisition chain)
    _p("background", "floor_rms", "float", 0.0, "m/s^2", "RMS of a coloured noise floor (Gaussian) with power "
       "spectral density proportional to f^(slope_db_per_octave / 3.01) above floor_corner_hz and flat below",
       low=0, high=1e6),
    _p("background", "slope_db_per_octave", "float", 0.0, "dB/octave", "spectral slope of the noise floor "
       "(0: white, -3: pink)", low=-24, high=24),
    _p("background", "floor_corner_hz", "float", 20.0, "Hz", "frequency below which the floor's density is flat",
       low=0, low_open=True, high=1e6),
    _p("background", "band_rms", "float", 0.0, "m/s^2", "RMS of band-limited Gaussian noise (flat density from "
       "band_hz - band_width_hz/2 to band_hz + band_width_hz/2): broadband machine noise through a structure",
       low=0, high=1e6),
    _p("background", "band_hz", "float", 1000.0, "Hz", "centre of the noise band", low=0, low_open=True, high=1e6),
    _p("background", "band_width_hz", "float", 1000.0, "Hz", "width of the noise band", low=0, low_open=True,
       high=1e6),
    _p("background", "emi_rms", "float", 0.0, "m/s^2", "RMS of an electromagnetic-interference tone at emi_hz, "
       "amplitude-modulated at a multiple of motor.line_hz", low=0, high=1e6),
    _p("background", "emi_hz", "float", 4200.0, "Hz", "carrier frequency of the interference tone",
       low=0, low_open=True, high=1e6),
    _p("background", "emi_modulation", "float", 0.5, "", "depth of the tone's amplitude modulation at "
       "emi_modulation_order x motor.line_hz", low=0, high=1),
    _p("background", "emi_modulation_order", "int", 2, "", "the modulation's multiple of the line frequency "
       "(2: the supply's power pulsates at twice the line frequency)", low=1, high=20),
    _p("background", "impact_rate_hz", "float", 0.0, "1/s", "mean rate of random aperiodic impacts (a Poisson "
       "process: debris, looseness elsewhere in the machine), each ringing impact_mode_hz", low=0, high=1e5),
    _p("background", "impact_peak_m_s2", "float", 1.0, "m/s^2", "peak acceleration of one random impact",
       low=0, high=1e6),
    _p("background", "impact_mode_hz", "float", 2000.0, "Hz", "structural mode the random impacts ring",
       low=0, low_open=True, high=1e6),
    _p("background", "impact_damping_ratio", "float", 0.05, "", "damping ratio of that mode", low=0,
       low_open=True, high=1),
    _p("background", "shaft_comb_rms", "float", 0.0, "m/s^2", "RMS of a shaft-synchronous source (looseness, the "
       "coupling, the fan): equal harmonics 1..shaft_comb_harmonics x shaft speed with random phases, through "
       "the structural mode shaft_comb_mode_hz", low=0, high=1e6),
    _p("background", "shaft_comb_harmonics", "int", 12, "", "number of shaft harmonics in the comb", low=1,
       high=1000),
    _p("background", "shaft_comb_mode_hz", "float", 1000.0, "Hz", "structural mode the comb passes through",
       low=0, low_open=True, high=1e6),
    _p("background", "shaft_comb_damping_ratio", "float", 0.1, "", "damping ratio of that mode", low=0,
       low_open=True, high=1),
    _p("background", "rotor_bar_rms", "float", 0.0, "m/s^2", "RMS of the induction motor's rotor-bar passing line "
       "at background.rotor_bars x shaft speed (the rotor slots modulating the air-gap field), its phase drawn "
       "per record and channel; it follows the shaft angle", low=0, high=1e6),
    _p("background", "rotor_bars", "int", None, "", "number of rotor bars of the motor: the order of the "
       "rotor-bar line; required when background.rotor_bar_rms > 0", low=1, high=1000, optional=True),
    # signal
    _p("signal", "duration_s", "float", 1.0, "s", "record length", low=0, low_open=True, high=3600),
    _p("signal", "fs_hz", "float", 12000.0, "Hz", "output sample rate (anti-alias filtered)",
       low=0, low_open=True, high=1e7),
    _p("signal", "snr_db", "float", None, "dB", "additive white Gaussian noise; unset: no noise",
       low=-60, high=200, optional=True),
    _p("signal", "noise_rms", "float", 0.0, "m/s^2", "additive white Gaussian noise of a fixed RMS (a sensor "
       "floor, the same for every class; added after snr_db's noise)", low=0, high=1e6),
    _p("signal", "background_file", "str", None, "", "a recorded healthy signal (.npz with 'signal' and "
       "'fs_hz', or a faultgen .h5) into which the simulated response is mixed; a relative path is read from "
       "the folder the command runs in", optional=True),
    _p("signal", "background_scale", "float", 1.0, "", "factor converting the background to m/s^2 "
       "(9.80665 for a record in g)", low=0, high=1e6),
)

TABLE = Table("simulator", "key", PARAMS, title="Simulator keys", intro=(
    "Every key a config file, a sweep's `[static]` and `[sweep]` tables, `--set SECTION.KEY=VALUE` and the "
    "Python API take, with its type, default, unit and valid range.  Each key is stored with every record as "
    "the `params/` column named here ([record format](../record-format.md)); these keys, and only these, make "
    "a record's config and its hash."))
"""The simulator's keys as a table of the one option registry (:mod:`generator.validation`)."""

OMITTED_WHEN_UNSET = ("bearing.bore_diameter_mm",)
"""Keys added after the record format and the config hash were fixed: a config's canonical JSON (its hash)
and a record's ``params/`` columns hold them only where they are set, so that every config that leaves
them out keeps its hash, and its records and corpora their bytes."""

BY_KEY: dict[str, Param] = TABLE.by_key
SECTIONS = tuple(dict.fromkeys(p.section for p in PARAMS if p.section))

assert len({p.column for p in PARAMS}) == len(PARAMS), "registry columns must be unique"


def lookup(key: str) -> Param:
    """The Param for ``key`` ("section.name"), or ConfigError suggesting the nearest key."""
    return TABLE.lookup(key)


def defaults() -> dict[str, Any]:
    """A flat {key: default} dict of every registry key."""
    return {p.key: p.default for p in PARAMS}


def markdown_table() -> str:
    """The registry as a Markdown table (used for the docs)."""
    return TABLE.markdown()
