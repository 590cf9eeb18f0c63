"""Simulated lives: one bearing from new to failed, as a sequence of short records.

A life is drawn from ``(seed, index)`` alone (``numpy.random.SeedSequence(seed, spawn_key=(index, ...))``):
its operating condition, when its spall appears and how fast it grows (:mod:`generator.life.degradation`),
and each snapshot's simulator seed.  Snapshot k (time ``k x interval_s``) is one record of the existing
simulator (:func:`generator.simulate`) with the defect state of that time mapped onto its keys:

======================  ===========================================================
defect state            simulator key
======================  ===========================================================
spall length / depth    ``fault.type`` (``[life] fault_type``), ``fault.size_mm``, ``fault.depth_mm``
roughened surfaces      ``signal.noise_rms`` (white broadband floor at the sensor) and, where
                        ``floor_band_fraction`` > 0, ``background.band_*`` (its band-limited share)
debris knocks           ``background.impact_rate_hz``, ``impact_peak_m_s2``, ``impact_mode_hz``
clearance               ``model.clearance_um``
condition               ``operating.speed_rpm``, ``operating.radial_load_n``
======================  ===========================================================

The record (m/s^2, channels x and y: x horizontal, y along the load, vertical) is written in g, rounded
to the platform's ``quantum_g`` and clipped at ``clip_g``.  The life ends at the first snapshot that
meets the failure criterion (a peak above ``failure_peak_g``, or the spall at ``failure_spall_mm``); as
for the real runs (:attr:`generator.life.runs.Run.life_s`) the life is ``t_last + interval_s`` and each
snapshot's RUL ``life - t``.  Health stage: 0 healthy (no spall), 1 spall, 2 spall of at least
``severe_spall_mm``, 3 the failed snapshot.

Lives are independent: :func:`simulate_lives` runs them on joblib workers and the result does not depend
on their number.  :func:`write_lives` publishes them in one HDF5 file atomically (generator.io.atomic).
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ..errors import ConfigError
from ..io.manifest import LIVES_FILE_TYPE
from ..validation import Option, Table, refuse, unknown
from . import degradation as dg
from .runs import Run

G0 = 9.80665
FILE_TYPE = LIVES_FILE_TYPE
STAGES = ("healthy", "spall", "severe", "failed")
LIFE_KEYS = {"interval_s", "fault_type", "severe_spall_mm", "quantum_g", "clip_g", "max_snapshots", "conditions"}
_OWNED_KEYS = ("fault.type", "fault.size_mm", "fault.depth_mm", "signal.noise_rms", "background.impact_rate_hz",
               "background.impact_peak_m_s2", "background.impact_mode_hz", "model.clearance_um",
               "operating.speed_rpm", "operating.radial_load_n", "seed")


@dataclass(frozen=True)
class LifeSpec:
    """What every life of a corpus shares.  ``static``: flat simulator keys (the bearing, the path, the
    acquisition; not those the life sets itself: ``_OWNED_KEYS``)."""

    static: Mapping[str, Any]
    conditions: tuple[tuple[float, float], ...] = ((1800.0, 4000.0),)
    interval_s: float = 10.0
    fault_type: str = "outer_race"
    severe_spall_mm: float = 1.0
    quantum_g: float = 0.0
    clip_g: float = 0.0
    max_snapshots: int = 20000
    degradation: dg.Degradation = field(default_factory=dg.Degradation)
    seed: int = 0
    name: str = "lives"

    def __post_init__(self):
        """Every value against its declaration in :data:`LIFE_TABLE` (checked, not converted)."""
        owned = sorted(set(self.static) & set(_OWNED_KEYS))
        if owned:
            raise ConfigError(f"[static] {owned[0]}: must be left out (each life's defect state sets it)")
        for option in LIFE_TABLE:
            if option.key in ("seed", "name") or option.section == "life" and "." not in option.name:
                value = getattr(self, option.name)
                option.check([dict(zip(("speed_rpm", "radial_load_n"), c)) for c in value]
                             if option.kind == "tables" else value)
        for i, (speed, load) in enumerate(self.conditions):
            for key, value in (("speed_rpm", speed), ("radial_load_n", load)):
                LIFE_TABLE.by_key[f"life.conditions.{key}"].check(value, f"life.conditions[{i}].{key}")
        duration = float(self.static.get("signal.duration_s", 1.0))
        if duration > self.interval_s:
            raise refuse("signal.duration_s", duration, f"<= life.interval_s = {self.interval_s:g} s (one snapshot "
                         "per interval)")

    def to_json(self) -> str:
        return json.dumps({"name": self.name, "seed": self.seed, "static": dict(self.static),
                           "conditions": [list(c) for c in self.conditions], "interval_s": self.interval_s,
                           "fault_type": self.fault_type, "severe_spall_mm": self.severe_spall_mm,
                           "quantum_g": self.quantum_g, "clip_g": self.clip_g, "max_snapshots": self.max_snapshots,
                           "degradation": self.degradation.to_dict()}, sort_keys=True)


def load_spec(path: str | Path, overrides: Mapping[str, Any] | None = None) -> LifeSpec:
    """A :class:`LifeSpec` from a TOML file (``configs/pronostia.toml``); ``overrides`` replace top-level
    (``seed``), ``life.*``, ``degradation.*`` or simulator (``[static]``) keys."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({type(exc).__name__})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})".splitlines()[0]) from None
    top_keys = ("name", "seed", "static", "life", "degradation")
    for key in doc:
        if key not in top_keys:
            raise unknown(key, "section or key of a lives config", top_keys, as_written=f"{path}: {key}")
    static = _flatten(doc.get("static", {}))
    life = dict(doc.get("life", {}))
    deg = dict(doc.get("degradation", {}))
    top = {"seed": doc.get("seed", 0), "name": doc.get("name", path.stem)}
    for key, value in (overrides or {}).items():
        if key in top:
            top[key] = value
        elif key.startswith("life."):
            life[key[5:]] = value
        elif key.startswith("degradation."):
            deg[key[12:]] = value
        else:
            static[key] = value
    for key in life:
        if f"life.{key}" not in LIFE_TABLE or "." in key:
            raise unknown(f"life.{key}", LIFE_TABLE.noun, [k for k in LIFE_TABLE.by_key if k.count(".") == 1],
                          as_written=f"{path}: life.{key}")
    conditions = ((1800.0, 4000.0),)
    if "conditions" in life:
        conditions = tuple(_condition(c, i) for i, c in enumerate(LIFE_TABLE.check("life.conditions",
                                                                                      life.pop("conditions"))))
    return LifeSpec(static=static, conditions=conditions, degradation=dg.Degradation.from_mapping(deg),
                    seed=LIFE_TABLE.check("seed", top["seed"]), name=LIFE_TABLE.check("name", top["name"]), **life)


def _condition(table: Mapping[str, Any], i: int) -> tuple[float, float]:
    """One ``[[life.conditions]]`` table -> (speed_rpm, radial_load_n), each checked."""
    for key in table:
        LIFE_TABLE.lookup(f"life.conditions.{key}", f"life.conditions[{i}].{key}")
    return tuple(float(LIFE_TABLE.check(f"life.conditions.{key}", table.get(key), f"life.conditions[{i}].{key}"))
                 for key in ("speed_rpm", "radial_load_n"))


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"bearing": {"preset": v}}`` (TOML's dotted keys) -> ``{"bearing.preset": v}``; the simulator
    checks the keys and values when the first snapshot is simulated."""
    flat: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _life_fault_type(value: str) -> str | None:
    from ..params import _fault_type_reason

    return "" if value == "none" else _fault_type_reason(value)


_LIFE_DEFAULTS = {f.name: f.default for f in fields(LifeSpec)}
LIFE_TABLE = Table("life", "[life] key", (
    Option("name", "str", None, help="name of the lives (unset: the config file's stem)", optional=True),
    Option("seed", "int", _LIFE_DEFAULTS["seed"], help="root seed: life i is drawn from (seed, i) alone", low=0,
           high=2**63 - 1),
    Option("life.interval_s", "float", _LIFE_DEFAULTS["interval_s"], "s", "time between snapshots", low=0,
           low_open=True),
    Option("life.fault_type", "str", _LIFE_DEFAULTS["fault_type"], help="the defect that grows (the simulator's "
           "fault.type)", range_note="distinct ones of 'outer_race', 'inner_race', 'ball' joined by '+' (a life "
           "needs a defect to grow)", valid=_life_fault_type),
    Option("life.severe_spall_mm", "float", _LIFE_DEFAULTS["severe_spall_mm"], "mm", "health stage 2 (severe) "
           "from this spall length", low=0, low_open=True),
    Option("life.quantum_g", "float", _LIFE_DEFAULTS["quantum_g"], "g", "the snapshots are rounded to this step "
           "(0 or less: not rounded)"),
    Option("life.clip_g", "float", _LIFE_DEFAULTS["clip_g"], "g", "the snapshots are clipped at +-this (0 or "
           "less: not clipped)"),
    Option("life.max_snapshots", "int", _LIFE_DEFAULTS["max_snapshots"], help="a life ends after this many "
           "snapshots at the latest", low=2),
    Option("life.conditions", "tables", [{"speed_rpm": s, "radial_load_n": n} for s, n in
                                         _LIFE_DEFAULTS["conditions"]], help="the operating conditions, one "
           "drawn per life (equally likely): [[life.conditions]] tables of speed_rpm and radial_load_n",
           range_note="at least one, each of speed_rpm and radial_load_n", valid=lambda v: None if v else ""),
    Option("life.conditions.speed_rpm", "float", None, "rpm", "shaft speed of a condition", low=0, low_open=True),
    Option("life.conditions.radial_load_n", "float", None, "N", "radial load of a condition", low=0,
           low_open=True),
), title="Lives: top-level and [life] keys", intro=(
    "A lives config (`configs/pronostia.toml`, read by `faultgen life simulate`): `name`, `seed`, `[static]` "
    "(simulator keys, above, except those each life's defect state sets), `[life]` (here) and "
    "`[degradation]` (below).  `--set life.KEY=VALUE` sets one; a life's keys never enter a record's config "
    "or its hash."))
"""The keys of a lives config as a table of the one option registry (:mod:`generator.validation`)."""


@dataclass(frozen=True, eq=False)  # arrays inside: compared by identity
class Life:
    """One simulated life.  ``acc``: float32 [snapshots, 2, samples] in g (horizontal, vertical)."""

    index: int
    t_s: np.ndarray
    acc: np.ndarray
    fs_hz: float
    speed_rpm: float
    load_n: float
    spall_mm: np.ndarray
    depth_mm: np.ndarray
    floor_rms_g: np.ndarray
    debris_rate_hz: np.ndarray
    clearance_um: np.ndarray
    stage: np.ndarray
    seeds: np.ndarray
    initiation_s: float
    failed_by: str  # "peak" or "spall"
    interval_s: float

    @property
    def life_s(self) -> float:
        return float(self.t_s[-1] + self.interval_s)

    @property
    def rul_s(self) -> np.ndarray:
        return self.life_s - self.t_s

    def to_run(self) -> Run:
        return Run(f"life{self.index:05d}", self.t_s, self.acc, self.fs_hz, ("horizontal", "vertical"), "g",
                   "simulated")


def _seed(spec: LifeSpec, index: int, *key: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(spec.seed, spawn_key=(int(index),) + key)


_BAND_KEYS = ("background.band_rms", "background.band_hz", "background.band_width_hz")


def snapshot_overrides(spec: LifeSpec, state: dg.DefectState, speed_rpm: float, load_n: float, seed: int) -> dict:
    """The simulator keys of one snapshot: ``[static]`` with the defect state and condition on top."""
    deg = spec.degradation
    ov = dict(spec.static)
    band = deg.floor_band_fraction
    ov.update({"operating.speed_rpm": speed_rpm, "operating.radial_load_n": load_n, "seed": int(seed),
               "signal.noise_rms": state.floor_rms_g * G0 * math.sqrt(1.0 - band),
               "model.clearance_um": state.clearance_um})
    if band > 0:
        taken = sorted(k for k in _BAND_KEYS if k in spec.static)
        if taken:
            raise ConfigError(f"[static] {taken[0]}: set by the life's floor where degradation.floor_band_fraction > 0")
        ov.update({"background.band_rms": state.floor_rms_g * G0 * math.sqrt(band),
                   "background.band_hz": deg.floor_band_hz, "background.band_width_hz": deg.floor_band_width_hz})
    if state.initiated:
        ov.update({"fault.type": spec.fault_type, "fault.size_mm": state.spall_mm,
                   "fault.depth_mm": max(state.depth_mm, 1e-3)})
    else:
        ov.update({"fault.type": "none", "fault.size_mm": 0.0})
    if state.debris_rate_hz > 0 and deg.debris_peak_g > 0:
        ov.update({"background.impact_rate_hz": state.debris_rate_hz, "background.impact_peak_m_s2":
                   deg.debris_peak_g * G0, "background.impact_mode_hz": deg.debris_mode_hz})
    return ov


def simulate_life(spec: LifeSpec, index: int) -> Life:
    """Life number ``index`` of ``spec`` (the same for the same spec, seed and index, wherever it runs)."""
    from ..config import build
    from ..simulator import simulate

    deg = spec.degradation
    rng = np.random.default_rng(_seed(spec, index, 0))
    speed, load = spec.conditions[int(rng.integers(len(spec.conditions)))]
    growth = dg.SpallGrowth(deg, load, rng)
    snapshot_seeds = _seed(spec, index, 1).generate_state(spec.max_snapshots, np.uint64) >> np.uint64(1)
    rev_per_interval = speed / 60.0 * spec.interval_s
    rows: dict[str, list] = {k: [] for k in ("acc", "spall", "depth", "floor", "debris", "clearance", "stage")}
    failed_by = ""
    fs = None
    for k in range(spec.max_snapshots):
        a = growth.advance(rev_per_interval) if k else growth.advance(0.0)
        state = dg.state_of(deg, a)
        rec = simulate(build(None, snapshot_overrides(spec, state, speed, load, int(snapshot_seeds[k]))))
        fs = rec.fs_hz
        x = np.asarray(rec.signal, dtype=np.float64) / G0
        if spec.quantum_g > 0:
            x = np.round(x / spec.quantum_g) * spec.quantum_g
        if spec.clip_g > 0:
            x = np.clip(x, -spec.clip_g, spec.clip_g)
        stage = 0 if a == 0 else (2 if a >= spec.severe_spall_mm else 1)
        for key, v in (("acc", x.astype(np.float32)), ("spall", a), ("depth", state.depth_mm),
                       ("floor", state.floor_rms_g), ("debris", state.debris_rate_hz),
                       ("clearance", state.clearance_um), ("stage", stage)):
            rows[key].append(v)
        if np.max(np.abs(x)) > deg.failure_peak_g:
            failed_by = "peak"
        elif a >= deg.failure_spall_mm:
            failed_by = "spall"
        if failed_by:
            rows["stage"][-1] = 3
            break
    else:
        raise ConfigError(f"life {index} has not failed after [life] max_snapshots = {spec.max_snapshots} "
                          "snapshots: raise it, or the degradation's rates")
    n = len(rows["acc"])
    return Life(index=int(index), t_s=np.arange(n) * spec.interval_s, acc=np.stack(rows["acc"]), fs_hz=float(fs),
                speed_rpm=speed, load_n=load, spall_mm=np.array(rows["spall"]), depth_mm=np.array(rows["depth"]),
                floor_rms_g=np.array(rows["floor"]), debris_rate_hz=np.array(rows["debris"]),
                clearance_um=np.array(rows["clearance"]), stage=np.array(rows["stage"], dtype=np.int8),
                seeds=snapshot_seeds[:n].copy(), initiation_s=growth.n_init / (speed / 60.0),
                failed_by=failed_by, interval_s=spec.interval_s)


def simulate_lives(spec: LifeSpec, indices: Iterable[int], jobs: int = 1) -> list[Life]:
    """Lives ``indices`` of ``spec``, on ``jobs`` joblib workers (the result does not depend on ``jobs``)."""
    indices = [int(i) for i in indices]
    if jobs <= 1 or len(indices) <= 1:
        return [simulate_life(spec, i) for i in indices]
    from joblib import Parallel, delayed

    return list(Parallel(n_jobs=jobs)(delayed(simulate_life)(spec, i) for i in indices))


_COLUMNS = {"trajectory": ("", np.int32), "t_s": ("s", np.float64), "rul_s": ("s", np.float64),
            "life_s": ("s", np.float64), "stage": ("", np.int8), "spall_mm": ("mm", np.float64),
            "depth_mm": ("mm", np.float64), "floor_rms_g": ("g", np.float64), "debris_rate_hz": ("1/s", np.float64),
            "clearance_um": ("um", np.float64), "speed_rpm": ("rpm", np.float64), "radial_load_n": ("N", np.float64),
            "seed": ("", np.uint64)}


def _columns(lives: Sequence[Life]) -> dict[str, np.ndarray]:
    cols: dict[str, list] = {k: [] for k in _COLUMNS}
    for life in lives:
        n = life.acc.shape[0]
        for key, v in (("trajectory", np.full(n, life.index)), ("t_s", life.t_s), ("rul_s", life.rul_s),
                       ("life_s", np.full(n, life.life_s)), ("stage", life.stage), ("spall_mm", life.spall_mm),
                       ("depth_mm", life.depth_mm), ("floor_rms_g", life.floor_rms_g),
                       ("debris_rate_hz", life.debris_rate_hz), ("clearance_um", life.clearance_um),
                       ("speed_rpm", np.full(n, life.speed_rpm)), ("radial_load_n", np.full(n, life.load_n)),
                       ("seed", life.seeds)):
            cols[key].append(v)
    return {k: np.concatenate(v).astype(_COLUMNS[k][1]) for k, v in cols.items()}


def write_lives(path: str | Path, spec: LifeSpec, indices: Iterable[int] | None = None, jobs: int = 1,
                lives: Sequence[Life] | None = None) -> Path:
    """Simulate lives ``indices`` of ``spec`` (or take ``lives``) and publish them in one HDF5 file:
    ``signal`` float32 [snapshots, 2, samples] in g and one column per label under ``labels/`` (trajectory
    id, t_s, rul_s, life_s, stage, spall_mm, depth_mm, floor_rms_g, debris_rate_hz, clearance_um,
    speed_rpm, radial_load_n, seed; units in attrs).  Written to a temporary file and moved into place."""
    import h5py

    from .._version import __version__
    from ..io.atomic import atomic_path

    if lives is None:
        if indices is None:
            raise ConfigError("write_lives: give indices or lives")
        lives = simulate_lives(spec, indices, jobs)
    if not lives:
        raise ConfigError("write_lives: no life to write")
    cols = _columns(lives)
    signal = np.concatenate([life.acc for life in lives])
    path = Path(path)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["file_type"] = FILE_TYPE
            f.attrs["version"] = __version__
            f.attrs["fs_hz"] = lives[0].fs_hz
            f.attrs["interval_s"] = spec.interval_s
            f.attrs["channels"] = json.dumps(["horizontal", "vertical"])
            f.attrs["unit"] = "g"
            f.attrs["stages"] = json.dumps(list(STAGES))
            f.attrs["spec"] = spec.to_json()
            f.attrs["failed_by"] = json.dumps({str(life.index): life.failed_by for life in lives})
            f.create_dataset("signal", data=signal, chunks=(1,) + signal.shape[1:], compression="gzip",
                             compression_opts=1, shuffle=True)
            g = f.create_group("labels")
            for key, values in cols.items():
                d = g.create_dataset(key, data=values)
                d.attrs["unit"] = _COLUMNS[key][0]
    return path


def damaged(path: str | Path, what: str, exc: BaseException) -> ConfigError:
    """The one line for a lives file whose ``what`` cannot be read (a damaged or cut-short file)."""
    detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return ConfigError(f"{path}: a damaged or unreadable file of simulated lives: cannot read {what} ({detail}); "
                       "simulate it again (faultgen life simulate; a corpus folder: the same command with --resume)")


class NamedReads:
    """An open h5py file, group, dataset or attribute set whose every read that fails (a damaged chunk, a
    missing entry) is one :func:`damaged` ConfigError naming the file; the rest is the wrapped object's."""

    def __init__(self, obj, path: str | Path, name: str = ""):
        self._obj, self._path, self._name = obj, Path(path), name

    def __getitem__(self, key):
        import h5py

        what = f"{self._name}/{key}".lstrip("/") if isinstance(key, str) else (self._name or "data")
        try:
            value = self._obj[key]
        except (OSError, KeyError, ValueError) as exc:
            raise damaged(self._path, what if isinstance(key, str) or key == () else f"{what}[{_index_text(key)}]",
                          exc) from None
        if isinstance(value, (h5py.Group, h5py.Dataset, h5py.AttributeManager)):
            return NamedReads(value, self._path, what)
        return value

    @property
    def attrs(self):
        return NamedReads(self._obj.attrs, self._path, f"{self._name} attributes".strip())

    def __getattr__(self, name):
        return getattr(self._obj, name)

    def __iter__(self):
        return iter(self._obj)

    def __len__(self):
        return len(self._obj)

    def __contains__(self, key):
        return key in self._obj

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._obj.close()
        return False


def _index_text(key) -> str:
    if isinstance(key, slice):
        return f"{'' if key.start is None else key.start}:{'' if key.stop is None else key.stop}"
    if key == ():
        return ""
    return str(key) if not isinstance(key, (list, np.ndarray)) else f"{len(key)} rows"


def open_lives_h5(path: str | Path) -> NamedReads:
    """``h5py.File(path, "r")`` whose failing reads name the file (:class:`NamedReads`); opening raises the
    h5py OSError as before (its caller names the file)."""
    import h5py

    return NamedReads(h5py.File(path, "r"), path)


def read_lives(path: str | Path, signals: bool = True) -> dict[str, Any]:
    """``{"signal" (or None), "labels": {column: array}, "fs_hz", "interval_s", "spec": dict}`` of a file
    of :func:`write_lives`; a file that is not one, or is damaged, is one ConfigError naming it."""
    path = Path(path)
    try:
        f = open_lives_h5(path)
    except OSError as exc:
        raise ConfigError(f"{path}: not a readable HDF5 file ({exc})".splitlines()[0]) from None
    with f:
        if f.attrs.get("file_type") != FILE_TYPE:
            raise ConfigError(f"{path}: not a file of simulated lives (file_type {f.attrs.get('file_type')!r})")
        try:
            spec = json.loads(f.attrs["spec"])
            fs_hz, interval_s = float(f.attrs["fs_hz"]), float(f.attrs["interval_s"])
        except (TypeError, ValueError) as exc:
            raise damaged(path, "its attributes", exc) from None
        labels = {k: f["labels"][k][()] for k in f["labels"]}
        missing = [k for k in ("trajectory", "t_s") if k not in labels]
        if missing:
            raise damaged(path, f"labels/{missing[0]}", KeyError("no such column"))
        signal = f["signal"][()] if signals else None
        n = labels["trajectory"].shape[0]
        if signal is not None and signal.shape[0] != n:
            raise damaged(path, "signal", ValueError(f"{signal.shape[0]} snapshots for {n} label rows"))
        return {"signal": signal, "labels": labels, "fs_hz": fs_hz, "interval_s": interval_s, "spec": spec}


def runs_from_file(path: str | Path) -> list[Run]:
    """The lives of a :func:`write_lives` file as :class:`~generator.life.runs.Run` objects, each with its
    condition (``speed_rpm``, ``load_n``; of a corpus folder: :func:`generator.life.corpus.read_runs`)."""
    data = read_lives(path)
    labels = data["labels"]
    traj = labels["trajectory"]
    out = []
    for i in np.unique(traj):
        sel = traj == i
        first = int(np.flatnonzero(sel)[0])
        cond = {k: float(labels[col][first]) if col in labels else None
                for k, col in (("speed_rpm", "speed_rpm"), ("load_n", "radial_load_n"))}
        out.append(Run(f"life{int(i):05d}", labels["t_s"][sel], data["signal"][sel], data["fs_hz"],
                       ("horizontal", "vertical"), "g", "simulated", **cond))
    return out
