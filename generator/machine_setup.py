"""A sweep config for the user's own machine, from a record index and a bearing (``faultgen init``), and
the window rule that ``faultgen train`` checks.

What the records decide (:func:`init`):

* the speed range: the index's slowest and fastest ``speed_rpm``, widened by :data:`SPEED_MARGIN` each way;
* the model rate: the lowest rate of the index (every record is filtered down to it by ``evaluate``, none
  is stretched up), divided by the smallest whole number that brings it to :data:`MAX_MODEL_RATE_HZ` or
  below (51.2 kHz records: 25.6 kHz): the envelope bands the classifier reads end there, and every sample
  above costs simulation, memory and training time;
* the anti-alias band: ``acquisition.lowpass_hz`` drawn over 0.417-0.483 of the model rate (what
  configs/cwru_sim2real.toml draws at 12 kHz, 5.0-5.8 kHz: a DAQ's, or the resampler's, cut-off); the
  sensor resonance over 2.5 kHz to 0.35 of the model rate, the interference tone over 0.29-0.46 of it, and
  the classifier's envelope bands (1 kHz wide from 0.5 kHz, :func:`envelope_bands`) up to the cut-off;
* the classes: those the index holds (cases of the sweep and the classifier's outputs);
* the window: :func:`window_rule` at the slowest speed of the corpus.

Everything a rig does not tell (load, clearance, rotor mass, slip, the machine around the bearing, the
background) is drawn per record over the ranges of configs/cwru_sim2real.toml (domain randomisation; its
comments give each range's reason): :data:`MACHINE_RANGES`, which ``tests/test_own_machine.py`` checks
against configs/template_sim2real.toml so the two cannot drift apart.

The window rule (:func:`window_rule`): a window must hold at least :data:`MIN_TURNS` shaft turns and
:data:`MIN_FAULT_PERIODS` periods of the slowest fault line (BPFO, BPFI or BSF) at the slowest speed.  An
envelope spectrum of a window of T seconds resolves 1/T Hz, i.e. 1/turns shaft orders: 8 turns give
0.125 orders, a third of the spacing of a ball fault's cage sidebands (FTF, about 0.4 orders) and an
eighth of an inner-race fault's 1x sidebands; it is what the CWRU recipe has (4096 samples at 12 kHz are
9.8-10.2 turns at 1720-1800 rpm).  16 periods of the slowest line keep its line above a few-impact
envelope's leakage for bearings whose BSF lies below 2 orders (for most bearings the turns bind).  The
window init chooses is the needed length rounded up to a multiple of 1024 samples, never below 4096.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from .errors import ConfigError
from .validation import refuse

MIN_TURNS = 8.0
"""Shaft turns a window must hold at the slowest speed (the module docstring)."""
MIN_FAULT_PERIODS = 16.0
"""Periods of the slowest fault line (BPFO, BPFI, BSF) a window must hold at the slowest speed."""
WINDOW_STEP = 1024
MIN_WINDOW = 4096
SPEED_MARGIN = 0.05
MAX_MODEL_RATE_HZ = 25600.0
RECORD_WINDOWS = 2.9
"""Record length in windows, at least (configs/cwru_sim2real.toml: 1 s records, 2.93 windows of 4096 samples at
12 kHz); rounded up to 0.1 s, never below 1 s."""
DEFAULT_RECORDS_PER_CLASS = 300
CLASS_CASES = {"normal": "none", "outer_race": "outer_race", "inner_race": "inner_race", "ball": "ball"}

# fixed keys of the machine (configs/template_sim2real.toml's [static], the bearing and rate left out)
MACHINE_STATIC: dict[str, Any] = {
    "fault.depth_mm": 0.28, "model.kinematics": "standard", "model.friction_coefficient": 0.0015,
    "model.dt_s": 2e-5, "transfer.housing": True, "acquisition.bits": 16, "acquisition.full_scale_m_s2": 490.3325,
    "acquisition.highpass_order": 2, "background.emi_modulation_order": 2,
}
# drawn per record (configs/template_sim2real.toml's [sweep]; the rate-dependent ones come from MACHINE_RATE_RANGES)
MACHINE_RANGES: dict[str, dict] = {
    "operating.radial_load_n": {"loguniform": [10, 300]},
    "model.clearance_um": {"uniform": [-1.0, 0.0]},
    "model.mass_kg": {"uniform": [1.5, 5.0]},
    "model.slip_percent": {"uniform": [0.5, 2.0]},
    "transfer.resonance_damping_ratio": {"uniform": [0.03, 0.12]},
    "rotor.unbalance_g_mm": {"loguniform": [20, 2000]},
    "rotor.unbalance_phase_deg": {"uniform": [0, 360]},
    "rotor.runout_1x_n": {"loguniform": [2, 150]},
    "rotor.runout_1x_phase_deg": {"uniform": [0, 360]},
    "rotor.misalignment_2x_n": {"uniform": [0, 20]},
    "rotor.misalignment_2x_phase_deg": {"uniform": [0, 360]},
    "motor.em_force_n": {"uniform": [0, 20]},
    "motor.em_harmonics": {"choice": [1, 2, 3]},
    "structure.mode1_hz": {"uniform": [300, 900]},
    "structure.mode1_damping_ratio": {"uniform": [0.01, 0.15]},
    "structure.mode1_gain_x": {"uniform": [-0.5, 0.5]},
    "structure.mode1_gain_y": {"uniform": [0.0, 1.2]},
    "structure.mode2_hz": {"uniform": [1200, 2200]},
    "structure.mode2_damping_ratio": {"uniform": [0.01, 0.15]},
    "structure.mode2_gain_x": {"uniform": [-0.5, 0.5]},
    "structure.mode2_gain_y": {"uniform": [0.0, 1.2]},
    "structure.mode3_hz": {"uniform": [2300, 3400]},
    "structure.mode3_damping_ratio": {"uniform": [0.01, 0.15]},
    "structure.mode3_gain_x": {"uniform": [-0.5, 0.5]},
    "structure.mode3_gain_y": {"uniform": [0.0, 1.2]},
    "structure.direct_gain": {"uniform": [0.02, 0.5]},
    "sensor.angle_deg": {"uniform": [0, 360]},
    "acquisition.lowpass_order": {"choice": [6, 8, 10]},
    "acquisition.highpass_hz": {"uniform": [1, 10]},
    "background.floor_rms": {"loguniform": [0.2, 2.0]},
    "background.slope_db_per_octave": {"uniform": [-6, 0]},
    "background.band_rms": {"uniform": [0, 0.5]},
    "background.band_hz": {"uniform": [1000, 4000]},
    "background.band_width_hz": {"uniform": [300, 2000]},
    "background.emi_rms": {"loguniform": [0.01, 1.0]},
    "background.emi_modulation": {"uniform": [0, 1]},
    "background.impact_rate_hz": {"uniform": [0, 10]},
    "background.impact_peak_m_s2": {"loguniform": [0.2, 5.0]},
    "background.impact_mode_hz": {"uniform": [1000, 5000]},
    "background.shaft_comb_rms": {"loguniform": [0.02, 1.0]},
    "background.shaft_comb_harmonics": {"choice": [12, 24, 40, 60]},
    "background.shaft_comb_mode_hz": {"uniform": [300, 1500]},
    "background.rotor_bar_rms": {"loguniform": [0.02, 0.5]},
    "background.rotor_bars": {"choice": [28, 32, 36, 40, 44, 48, 52, 56]},
}
MACHINE_RATE_RANGES = {  # key -> (low, high) as fractions of the model rate; low may be absolute (Hz) instead
    "transfer.resonance_hz": (2500.0, 0.35),
    "acquisition.lowpass_hz": (0.417, 0.483),
    "background.emi_hz": (0.29, 0.46),
}
FAULT_CASES = {  # per class: the keys of its [[sweep.cases]] table (configs/template_sim2real.toml)
    "none": {},
    "outer_race": {"fault.position_deg": {"choice": [0, 90, 180]}, "fault.size_mm": {"uniform": [0.15, 0.75]}},
    "inner_race": {"fault.size_mm": {"uniform": [0.15, 0.75]}, "fault.position_deg": {"uniform": [0, 360]}},
    "ball": {"fault.size_mm": {"uniform": [0.15, 0.75]}, "fault.ball_wander": {"uniform": [0, 4]}},
}
BEARING_KEYS = ("n_balls", "ball_diameter_mm", "pitch_diameter_mm", "outer_diameter_mm", "contact_angle_deg")


# --- the window rule ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class WindowCheck:
    """What a window of ``window`` samples at ``fs_hz`` holds at ``speed_rpm`` (the slowest speed), and what
    :func:`window_rule` asks of it."""

    window: int
    fs_hz: float
    speed_rpm: float
    turns: float
    line: str | None  # the slowest fault line ("BSF", ...), None without a bearing
    periods: float | None
    needed: int  # the fewest samples that hold MIN_TURNS turns and MIN_FAULT_PERIODS periods
    suggested: int  # the window init would choose: needed rounded up to WINDOW_STEP, at least MIN_WINDOW

    @property
    def enough(self) -> bool:
        return self.window >= self.needed

    def describe(self) -> str:
        """``window of 4096 samples at 51200 Hz = 0.08 s holds 0.8 shaft turns at 600 rpm`` (+ the periods)."""
        text = (f"window of {self.window} samples at {self.fs_hz:g} Hz = {self.window / self.fs_hz:.3g} s holds "
                f"{self.turns:.3g} shaft turns at {self.speed_rpm:g} rpm")
        if self.line is not None:
            text += f" and {self.periods:.3g} periods of {self.line}"
        return text

    def problem(self) -> str | None:
        """The one-line warning of a window too short for the rule, else None."""
        if self.enough:
            return None
        need = f"at least {MIN_TURNS:g} turns" + (f" and {MIN_FAULT_PERIODS:g} periods" if self.line else "")
        return (f"{self.describe()}; {need} are needed to resolve the fault lines: use --window {self.suggested} "
                f"(faultgen init writes it in the training options)")


def window_rule(fs_hz: float, speed_rpm: float, bearings: Iterable = (), window: int | None = None) -> WindowCheck:
    """The window rule (the module docstring) at ``fs_hz`` and the slowest speed ``speed_rpm``, for the
    fault lines of ``bearings`` (:class:`generator.bearing.Bearing`; none: the turns alone); ``window``:
    the samples to check (default: the suggested window)."""
    if not (fs_hz > 0 and math.isfinite(fs_hz)) or not (speed_rpm > 0 and math.isfinite(speed_rpm)):
        raise ConfigError(f"window rule: need a positive rate and speed (got {fs_hz!r} Hz, {speed_rpm!r} rpm)")
    shaft_hz = speed_rpm / 60.0
    need_s = MIN_TURNS / shaft_hz
    line, line_hz = None, None
    for b in bearings:
        f = b.fault_frequencies(shaft_hz, "standard")
        for name in ("bpfo_hz", "bpfi_hz", "bsf_hz"):
            if line_hz is None or f[name] < line_hz:
                line, line_hz = name.removesuffix("_hz").upper(), f[name]
    if line_hz is not None:
        need_s = max(need_s, MIN_FAULT_PERIODS / line_hz)
    needed = int(math.ceil(need_s * fs_hz - 1e-9))
    suggested = max(MIN_WINDOW, -(-needed // WINDOW_STEP) * WINDOW_STEP)
    window = suggested if window is None else int(window)
    seconds = window / fs_hz
    return WindowCheck(window=window, fs_hz=float(fs_hz), speed_rpm=float(speed_rpm), turns=seconds * shaft_hz,
                       line=line, periods=None if line_hz is None else seconds * line_hz, needed=needed,
                       suggested=suggested)


def corpus_window_check(data, window: int) -> WindowCheck | None:
    """:func:`window_rule` for ``window`` on training data ``data`` (a :class:`generator.ml.train.Corpus`, or
    corpus folders, shard files or record indexes, as ``faultgen train --data`` takes them): the slowest record
    speed, the rate, the records' bearings.  None when the data carry no speed."""
    import numpy as np

    from .ml.train import Corpus, record_bearings

    sources = (data if isinstance(data, Corpus) else Corpus(data, verify=False)).sources
    slowest, bearings, fs = None, {}, None
    for s in sources:
        fs = s.fs_hz
        speed = s.columns.get("speed_rpm")
        if speed is None or speed.dtype.kind not in "fiu" or not len(speed):
            continue
        v = speed[np.isfinite(speed.astype(float))].astype(float)
        v = v[v > 0]
        if len(v):
            slowest = float(v.min()) if slowest is None else min(slowest, float(v.min()))
        for b in record_bearings(s.columns, np.arange(s.n_records)):
            bearings.setdefault((b.name,) + tuple(getattr(b, k) for k in BEARING_KEYS), b)
    if slowest is None or fs is None:
        return None
    return window_rule(fs, slowest, bearings.values(), window=window)


def warn_short_window(data, config) -> WindowCheck | None:
    """Warn (one line, :func:`generator.errors.warn`) when the window of ``config`` (a
    :class:`generator.ml.options.TrainConfig`) breaks the window rule on the training data ``data``; returns
    the check (None: a transform that reads no spectrum, e.g. the plain recipe's normalised windows, to which
    the rule's resolution argument does not apply, or data without speeds)."""
    from .errors import warn
    from .ml.transforms import from_spec

    if not from_spec(config.transform).spectral:
        return None
    check = corpus_window_check(data, config.window)
    if check is not None and check.problem():
        warn(check.problem())
    return check


# --- init -------------------------------------------------------------------------------------------------

def model_rate(rates: Iterable[float]) -> tuple[float, int]:
    """(model rate, divisor): the lowest rate, divided by the smallest whole number that brings it to
    :data:`MAX_MODEL_RATE_HZ` or below."""
    lowest = min(rates)
    k = max(1, math.ceil(lowest / MAX_MODEL_RATE_HZ - 1e-9))
    return lowest / k, k


def envelope_bands(fs_hz: float) -> list[list[float]]:
    """The classifier's envelope bands at ``fs_hz``: 1 kHz wide from 0.5 kHz, the last one ending at 0.483 fs
    (rounded to 100 Hz; at 12 kHz exactly :data:`generator.ml.transforms.DEFAULT_BANDS`)."""
    top = round(0.483 * fs_hz / 100.0) * 100.0
    edges = [500.0]
    while edges[-1] + 1000.0 < top - 500.0 + 1e-9:
        edges.append(edges[-1] + 1000.0)
    edges.append(top)
    return [[lo, hi] for lo, hi in zip(edges[:-1], edges[1:])]


def _rate_range(key: str, fs_hz: float) -> dict:
    lo, hi = MACHINE_RATE_RANGES[key]
    lo = lo if lo > 1 else lo * fs_hz
    return {"uniform": [float(round(lo)), float(round(max(hi * fs_hz, lo + 100.0)))]}


@dataclass
class MachineSetup:
    """What :func:`init` derived; :meth:`sweep_toml` and :meth:`train_toml` are the files it writes."""

    index: str
    bearing: Any  # generator.bearing.Bearing
    bearing_spec: str
    classes: list[str]
    index_speed_rpm: tuple[float, float]
    speed_rpm: tuple[float, float]
    record_rates: list[float]
    fs_hz: float
    divisor: int
    window: WindowCheck
    duration_s: float
    records_per_class: int
    line_hz: float
    name: str
    shortest_record: tuple[str, int] | None = None  # (row, samples at the model rate)
    bands: list[list[float]] = field(default_factory=list)

    def static(self) -> dict[str, Any]:
        from .bearing import PRESETS

        out: dict[str, Any] = {}
        if self.bearing_spec in PRESETS:
            out["bearing.preset"] = self.bearing_spec
        else:
            for k in BEARING_KEYS:
                out[f"bearing.{k}"] = getattr(self.bearing, k)
            out["bearing.bore_diameter_mm"] = self.bearing.inner_diameter_mm  # given or derived: said by init
        out["signal.fs_hz"] = self.fs_hz
        out["signal.duration_s"] = self.duration_s
        out.update(MACHINE_STATIC)
        out["motor.line_hz"] = self.line_hz
        return out

    def ranges(self) -> dict[str, Any]:
        out: dict[str, Any] = {"operating.speed_rpm": {"uniform": list(self.speed_rpm)}}
        for key, value in MACHINE_RANGES.items():
            out[key] = value
            if key == "model.slip_percent":
                out["transfer.resonance_hz"] = _rate_range("transfer.resonance_hz", self.fs_hz)
            if key == "acquisition.lowpass_order":
                out["acquisition.lowpass_hz"] = _rate_range("acquisition.lowpass_hz", self.fs_hz)
            if key == "background.emi_rms":
                out["background.emi_hz"] = _rate_range("background.emi_hz", self.fs_hz)
        return out

    def train_options(self) -> dict[str, Any]:
        from .ml import CLASSES
        from .ml.transforms import DEFAULT_BANDS

        out: dict[str, Any] = {"window": self.window.window}
        if list(self.classes) != list(CLASSES):
            out["classes"] = list(self.classes)
        if self.bands != [list(b) for b in DEFAULT_BANDS]:
            out["transform"] = [{"name": "envorder", "bands": self.bands}]
        return out

    def sweep_toml(self, train_file: str | None = None) -> str:
        w = self.window
        lo, hi = self.index_speed_rpm
        rates = sorted(set(self.record_rates))
        lines = [
            f"# The sim-to-real training corpus of the machine of {self.index} (written by faultgen init).",
            f"# Bearing: {_bearing_text(self)}.",
            f"# Speeds: the index's {lo:g}-{hi:g} rpm, {SPEED_MARGIN:.0%} wider each way.",
            f"# Model rate {self.fs_hz:g} Hz: the records' lowest rate ({', '.join(f'{r:g}' for r in rates)} Hz)"
            + (f" divided by {self.divisor}" if self.divisor > 1 else "")
            + "; evaluate filters the records down to it.",
            "# Anti-alias cut-off, sensor resonance and interference tone drawn relative to it "
            "(generator/machine_setup.py).",
            f"# Records of {self.duration_s:g} s: {RECORD_WINDOWS:g} training windows of {w.window} samples "
            f"({w.describe()};",
            f"#   the window rule asks at least {MIN_TURNS:g} turns and {MIN_FAULT_PERIODS:g} periods of the "
            "slowest fault line).",
            "# Everything a rig does not tell is drawn per record over the ranges of configs/cwru_sim2real.toml.",
        ]
        if train_file:
            lines.append(f"# Train with the options of {train_file}:")
            lines.append(f"#   faultgen train --data CORPUS --config {train_file} --out MODEL.pt")
        lines += [f"name = {_toml(self.name)}", "seed = 0", "shard_size = 100",
                  f"records = {self.records_per_class}                       # records per class", "", "[static]"]
        lines += [f"{k} = {_toml(v)}" for k, v in self.static().items()]
        lines += ["", "[sweep]"]
        lines += [f"{k} = {_toml(v)}" for k, v in self.ranges().items()]
        for cls in self.classes:
            case = CLASS_CASES[cls]
            lines += ["", f"[[sweep.cases]]                     # {cls}", f"fault.type = {_toml(case)}"]
            lines += [f"{k} = {_toml(v)}" for k, v in FAULT_CASES[case].items()]
        return "\n".join(lines) + "\n"

    def train_toml(self, sweep_file: str | None = None) -> str:
        lines = [f"# Training options for the corpus of {sweep_file or 'the sweep config'} (written by faultgen "
                 "init): the default recipe (sim2real)",
                 f"# with the window of the window rule ({self.window.describe()})"
                 + (", the classes of the index" if "classes" in self.train_options() else "")
                 + (" and envelope bands up to the model rate's cut-off" if "transform" in self.train_options()
                    else "") + ".", "[train]"]
        for k, v in self.train_options().items():
            lines.append(f"{k} = {_toml(v)}")
        return "\n".join(lines) + "\n"

    def summary(self, out: str | None = None, train_out: str | None = None) -> str:
        w = self.window
        lo, hi = self.speed_rpm
        rates = sorted(set(self.record_rates))
        lines = []
        if out:
            lines.append(f"wrote {out} and {train_out}")
        lines += [
            f"  bearing: {_bearing_text(self)}",
            f"  classes: {', '.join(self.classes)} ({self.records_per_class} records each of {self.duration_s:g} s)",
            f"  speed: {lo:g}-{hi:g} rpm (the index: {self.index_speed_rpm[0]:g}-{self.index_speed_rpm[1]:g} rpm)",
            f"  model rate: {self.fs_hz:g} Hz (records at {', '.join(f'{r:g}' for r in rates)} Hz"
            + (f", divided by {self.divisor}" if self.divisor > 1 else "") + "); anti-alias cut-off "
            + "-".join(f"{v:g}" for v in _rate_range("acquisition.lowpass_hz", self.fs_hz)["uniform"]) + " Hz",
            f"  window: {w.window} samples ({w.describe()}; at least {MIN_TURNS:g} turns and "
            f"{MIN_FAULT_PERIODS:g} periods needed)",
        ]
        if self.shortest_record is not None:
            where, n = self.shortest_record
            lines.append(f"  shortest record: {where}, {n} samples at {self.fs_hz:g} Hz = {n // w.window} window(s)")
        if out:
            corpus = Path(out).with_suffix("").name + "_corpus"
            model = Path(out).with_suffix(".pt").name
            lines += ["next:", f"  faultgen sweep {out} --out {corpus} --jobs 2",
                      f"  faultgen train --data {corpus} --config {train_out} --out {model}",
                      f"  faultgen evaluate --model {model} --index {self.index}"]
        return "\n".join(lines)


def _bearing_text(s: MachineSetup) -> str:
    from .bearing import PRESETS, describe

    if s.bearing_spec in PRESETS:
        return describe(s.bearing_spec, s.bearing)
    return describe(None, {k: getattr(s.bearing, k) for k in BEARING_KEYS})


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v)
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {v!r}")


def _resolve_bearing(spec: str | None, index) -> tuple[Any, str]:
    from .bearing import KINEMATIC_GEOMETRY, describe
    from .realdata.index import resolve_bearing

    cells = {r.bearing for r in index.rows}
    if spec:
        given = resolve_bearing(spec, Path.cwd(), "--bearing")
        for row in index.rows:  # the corpus is simulated with one bearing: the records' own must be that one
            if row.bearing is None:
                continue
            named = resolve_bearing(row.bearing, index.base, row.where)
            if any(not math.isclose(getattr(named, k), getattr(given, k), rel_tol=1e-9, abs_tol=1e-12)
                   for k in KINEMATIC_GEOMETRY):
                raise ConfigError(f"--bearing {spec} ({describe(None, given)}): "
                                  f"{row.where} names bearing {row.bearing} "
                                  f"({describe(None, named)}); the corpus "
                                  "would be of another bearing than the records: give the records' bearing, or "
                                  "correct the index's bearing column")
        return given, spec
    if len(cells) == 1 and None not in cells:
        (cell,) = cells
        return resolve_bearing(cell, index.base, index.rows[0].where), cell
    if cells == {None}:
        raise ConfigError(f"{index.name}: no bearing column to read the bearing from: give --bearing (a preset "
                          "or a TOML file with a [bearing] table of its dimensions)")
    raise ConfigError(f"{index.name}: its rows name {len(cells - {None})} bearings ({', '.join(sorted(map(str, cells - {None})))}"
                      f"{' and none' if None in cells else ''}): give the machine's one with --bearing")


def init(index: str | Path, bearing: str | None = None, out: str | Path | None = None,
         train_out: str | Path | None = None, *, records_per_class: int = DEFAULT_RECORDS_PER_CLASS,
         classes: Sequence[str] | None = None, line_hz: float = 60.0, name: str | None = None) -> MachineSetup:
    """The sweep config of the machine of record index ``index`` (the module docstring), with ``bearing`` (a
    preset's name or a TOML file with a ``[bearing]`` table; default: the index's ``bearing`` column);
    written to ``out`` and its training options to ``train_out`` (default: ``out`` with ``.train.toml``),
    together or not at all, when ``out`` is given.  ``classes``: the classes to simulate (default: those the
    index holds)."""
    from .io.atomic import atomic_path, published_together
    from .ml import CLASSES
    from .realdata.index import read_index
    from .realdata.source import IndexSource

    if records_per_class < 1:
        raise refuse("--records", records_per_class, "an integer >= 1")
    if line_hz not in (50, 60):
        raise ConfigError(f"--line-hz {line_hz:g}: a supply is 50 or 60 Hz")
    idx = read_index(index)
    if not idx.rows:
        raise ConfigError(f"{idx.name}: no records")
    unknown = [r for r in idx.rows if r.label not in CLASSES]
    if unknown:
        raise ConfigError(f"{unknown[0].where}: label {unknown[0].label!r} is not one of {', '.join(CLASSES)}")
    present = [c for c in CLASSES if any(r.label == c for r in idx.rows)]
    if classes is None:
        classes = present
    else:
        bad = [c for c in classes if c not in CLASSES]
        if bad:
            raise ConfigError(f"--classes {','.join(classes)}: {bad[0]!r} is not one of {', '.join(CLASSES)}")
        classes = [c for c in CLASSES if c in classes]
    if len(classes) < 2:
        raise ConfigError(f"{idx.name}: only {', '.join(classes) or 'no class'} to learn; a classifier needs two "
                          "classes (give --classes to simulate more than the index holds)")
    b, spec = _resolve_bearing(bearing, idx)
    speeds = [r.speed_rpm for r in idx.rows]
    index_speed = (min(speeds), max(speeds))
    speed = (round(index_speed[0] * (1 - SPEED_MARGIN), 1), round(index_speed[1] * (1 + SPEED_MARGIN), 1))
    rates = [r.fs_hz for r in idx.rows]
    fs, k = model_rate(rates)
    check = window_rule(fs, speed[0], [b])
    duration = max(1.0, math.ceil(RECORD_WINDOWS * check.window / fs * 10 - 1e-9) / 10)
    src = IndexSource(idx, fs_hz=fs)  # every file readable, its array found, its length at the model rate known
    lengths = [int(n) for n in src.lengths]
    i = min(range(len(lengths)), key=lengths.__getitem__)
    if lengths[i] < check.window:
        raise ConfigError(f"{idx.rows[i].where}: {lengths[i]} samples at the model rate {fs:g} Hz, shorter than one "
                          f"window of the window rule ({check.describe()}; at least {MIN_TURNS:g} turns at the "
                          "slowest speed): give longer records")
    setup = MachineSetup(index=str(index), bearing=b, bearing_spec=spec, classes=list(classes),
                         index_speed_rpm=index_speed, speed_rpm=speed, record_rates=rates, fs_hz=fs, divisor=k,
                         window=check, duration_s=duration, records_per_class=int(records_per_class),
                         line_hz=float(line_hz), name=name or (Path(out).stem if out else "my_machine"),
                         shortest_record=(idx.rows[i].where, lengths[i]), bands=envelope_bands(fs))
    if out is not None:
        out = Path(out)
        train_out = Path(train_out) if train_out is not None else out.with_suffix(".train.toml")
        if out.resolve() == train_out.resolve():
            raise ConfigError(f"--train-out {train_out}: the same file as --out")
        with published_together():
            with atomic_path(out) as tmp:
                tmp.write_text(setup.sweep_toml(train_file=str(train_out)))
            with atomic_path(train_out) as tmp:
                tmp.write_text(setup.train_toml(sweep_file=str(out)))
    return setup
