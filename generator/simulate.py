"""One record: validate a resolved config, build the kernel's arrays, integrate, make the sensor signal.

``simulate(cfg)`` is the public function; ``prepare(cfg)`` does everything up to the integration and
is where every physics-dependent input check lives (so a bad config fails before any work is done).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .bearing import Bearing, resolve_bearing
from .errors import ConfigError, SimulationError
from .params import CLASSES, PARAMS
from .physics import excitation, static
from .physics.kernel import STATUS_NONFINITE, STATUS_OK, integrate
from .sensor import add_noise, resample

GRAVITY = 9.80665
RK4_STEP_LIMIT = 2.0  # omega_n dt must stay below this (RK4's stability limit is 2.83)
CHANNELS = ("x", "y")
TAIL_S = 0.01  # simulated beyond the record so the resampling filter has no end effect

DERIVED_UNITS = {
    "shaft_hz": "Hz", "ftf_hz": "Hz", "bpfo_hz": "Hz", "bpfi_hz": "Hz", "bsf_hz": "Hz",
    "delta_o_um": "um", "impact_force_n": "N",
}


@dataclass
class Model:
    """Everything the kernel needs, in SI units, plus what the record reports."""

    cfg: dict[str, Any]
    bearing: Bearing
    dt: float
    mass: float
    damping: float
    k_hertz: float  # N/m^n
    exponent: float
    clearance: float  # m
    mu: float
    fx: float
    fy: float  # includes the weight
    shaft_rad_s: float
    cage_rad_s: float
    has_defect: bool
    defect_centre: float  # rad
    half_angle: float  # rad
    ball_radius: float  # m
    race_radius: float  # m
    delta_o: float  # m (0 when deformation is off)
    f_impact: float  # N
    eta: float  # rad
    state0: np.ndarray
    omega_n: float  # rad/s, contact natural frequency at the static point
    frequencies: dict[str, float] = field(default_factory=dict)

    @property
    def runaway_m(self) -> float:
        """Displacement taken as a numerical/physical runaway: 1% of the ball diameter beyond C_r."""
        return self.clearance + 0.02 * self.ball_radius


@dataclass
class Record:
    signal: np.ndarray  # float32 (channels, length), m/s^2
    fs_hz: float
    channels: tuple[str, ...]
    label: int
    params: dict[str, Any]
    config: dict[str, Any]


def check(cfg: dict[str, Any]) -> Bearing:
    """The physics checks of a resolved config that need no static solution (cheap: a sweep runs them
    on every grid point up front); returns the bearing.  :func:`prepare` runs them too."""
    bearing = resolve_bearing(cfg)
    if cfg["fault.size_mm"] >= bearing.ball_diameter_mm:
        raise ConfigError(f"fault.size_mm = {cfg['fault.size_mm']:g} mm is not smaller than the ball "
                          f"(ball diameter {bearing.ball_diameter_mm:g} mm)")
    return bearing


def prepare(cfg: dict[str, Any]) -> Model:
    """Check a resolved config against the physics and build the kernel's constants."""
    bearing = check(cfg)
    size_m = cfg["fault.size_mm"] * 1e-3
    shaft = 2 * math.pi * cfg["operating.speed_rpm"] / 60  # Eq. (19)
    cage = bearing.cage_ratio(cfg["model.kinematics"]) * shaft  # Eq. (20) or standard
    mass = cfg["model.mass_kg"]
    kp = cfg["model.contact_stiffness"] or bearing.hertz_constant(cfg["model.delta_star"])
    exponent = cfg["model.contact_exponent"]
    k_hertz = kp * 1000.0**exponent  # N/mm^n -> N/m^n
    clearance = cfg["model.clearance_um"] * 1e-6
    mu = cfg["model.friction_coefficient"]
    fx = cfg["operating.lateral_load_n"]
    fy = cfg["operating.radial_load_n"] + (mass * GRAVITY if cfg["model.gravity"] else 0.0)
    ball_radius = bearing.ball_diameter_mm * 1e-3 / 2
    race_radius = bearing.outer_raceway_radius_mm * 1e-3
    has_defect = cfg["fault.type"] == "outer_race"
    delta_o = 0.0
    if cfg["model.deformation"]:
        delta_o = bearing.hertz_deformation_mm(cfg["operating.radial_load_n"], cfg["model.delta_star"]) * 1e-3
    half_angle = f_impact = eta = 0.0
    if has_defect:
        half_angle = excitation.defect_half_angle(size_m, race_radius)
        eta = excitation.impact_angle(size_m, ball_radius, race_radius, delta_o)
        if cfg["model.impact_force"]:
            f_impact = excitation.impact_force(bearing.ball_mass_kg, cage, size_m, ball_radius, race_radius,
                                               delta_o)
    if math.hypot(fx, fy) == 0.0:
        raise ConfigError("operating.radial_load_n: the bearing carries no load at all (no radial or "
                          "lateral load, gravity off); the ring's position is undefined")
    xy = static.solve(k_hertz, exponent, clearance, mu, fx, fy, bearing.n_balls)
    omega_n = math.sqrt(static.stiffness(xy, k_hertz, exponent, clearance, mu, bearing.n_balls) / mass)
    dt = cfg["model.dt_s"]
    if omega_n * dt > RK4_STEP_LIMIT:
        raise ConfigError(f"model.dt_s = {dt:g} s is too large to be stable: the contact natural frequency "
                          f"is {omega_n / (2 * math.pi):.0f} Hz, so RK4 needs dt_s <= {RK4_STEP_LIMIT / omega_n:.3g} s")
    fs_sim = 1.0 / dt
    if cfg["signal.fs_hz"] > fs_sim * (1 + 1e-9):
        raise ConfigError(f"signal.fs_hz = {cfg['signal.fs_hz']:g} Hz is above the integration rate "
                          f"1/model.dt_s = {fs_sim:g} Hz")
    freqs = bearing.fault_frequencies(shaft / (2 * math.pi), cfg["model.kinematics"])
    freqs["shaft_hz"] = shaft / (2 * math.pi)
    return Model(cfg=cfg, bearing=bearing, dt=dt, mass=mass, damping=cfg["model.damping_ns_per_m"],
                 k_hertz=k_hertz, exponent=exponent, clearance=clearance, mu=mu, fx=fx, fy=fy,
                 shaft_rad_s=shaft, cage_rad_s=cage, has_defect=has_defect,
                 defect_centre=math.radians(cfg["fault.position_deg"]), half_angle=half_angle,
                 ball_radius=ball_radius, race_radius=race_radius, delta_o=delta_o, f_impact=f_impact,
                 eta=eta, state0=np.array([xy[0], xy[1], 0.0, 0.0]), omega_n=omega_n, frequencies=freqs)


def run_kernel(model: Model, n_steps: int) -> np.ndarray:
    """Integrate ``n_steps`` from the static state; returns (n_steps, 4): x, y, ax, ay (SI)."""
    out = np.empty((n_steps, 4))
    status, done = integrate(model.state0, n_steps, model.dt, model.mass, model.damping, model.k_hertz,
                             model.exponent, model.clearance, model.mu, model.fx, model.fy,
                             model.bearing.n_balls, 0.0, model.cage_rad_s, model.has_defect,
                             model.defect_centre, model.half_angle, model.ball_radius, model.race_radius,
                             model.delta_o, model.f_impact, model.eta, model.runaway_m, out)
    if status != STATUS_OK:
        cfg = model.cfg
        what = "non-finite state" if status == STATUS_NONFINITE else (
            f"inner-ring orbit beyond {model.runaway_m * 1e6:.0f} um")
        raise SimulationError(
            f"unstable integration ({what} at t = {done * model.dt:.4g} s) with "
            f"operating.speed_rpm={cfg['operating.speed_rpm']:g}, model.damping_ns_per_m={model.damping:g}, "
            f"model.mass_kg={model.mass:g}, model.friction_coefficient={model.mu:g}, "
            f"model.dt_s={model.dt:g}: raise the damping, lower the friction or the step")
    return out


def record_params(model: Model, seed: int) -> dict[str, Any]:
    """The per-record ``params/`` columns: every registry key plus the derived truth."""
    cfg = model.cfg
    out: dict[str, Any] = {p.column: cfg[p.key] for p in PARAMS}
    out["seed"] = seed
    out.update(model.frequencies)
    out["delta_o_um"] = model.delta_o * 1e6
    out["impact_force_n"] = model.f_impact
    return out


def simulate(cfg: dict[str, Any]) -> Record:
    """Simulate one record from a resolved config (see :func:`generator.config.load`)."""
    model = prepare(cfg)
    dt = model.dt
    n_settle = int(round(cfg["model.settle_s"] / dt))
    n_record = int(round(cfg["signal.duration_s"] / dt))
    n_tail = int(round(TAIL_S / dt))
    raw = run_kernel(model, n_settle + n_record + n_tail)
    acc = raw[:, 2:4].T
    fs = cfg["signal.fs_hz"]
    # resample from a little before the record start so the filter's start-up lies in the settle time
    lead = min(n_settle, int(round(TAIL_S / dt)))
    sig = resample(acc[:, n_settle - lead:], 1.0 / dt, fs)
    skip = int(round(lead * dt * fs))
    n_out = int(round(cfg["signal.duration_s"] * fs))
    sig = sig[:, skip:skip + n_out]
    if sig.shape[1] != n_out:
        raise AssertionError(f"resampled {sig.shape[1]} samples, expected {n_out}")
    rng = np.random.default_rng(np.random.SeedSequence(cfg["seed"]))
    sig = add_noise(sig, cfg["signal.snr_db"], rng)
    label = CLASSES.index("normal" if cfg["fault.type"] == "none" else cfg["fault.type"])
    return Record(signal=sig.astype(np.float32), fs_hz=fs, channels=CHANNELS, label=label,
                  params=record_params(model, cfg["seed"]), config=cfg)


def simulate_raw(cfg: dict[str, Any], duration_s: float | None = None) -> tuple[Model, np.ndarray]:
    """The kernel's output at the integration rate, settle time included (for tests and plots)."""
    model = prepare(cfg)
    dur = cfg["signal.duration_s"] if duration_s is None else duration_s
    return model, run_kernel(model, int(round(dur / model.dt)))




def column_units() -> dict[str, str]:
    """Unit of every ``params/`` column a record carries."""
    units = {p.column: p.unit for p in PARAMS}
    units.update(DERIVED_UNITS)
    return units


def save(path, records: list[Record], config_json: str, config_sha256: str, attrs=None):
    """Write records (same rate, channels and length) to one HDF5 file of the data contract."""
    from . import shards

    first = records[0]
    columns = list(first.params)
    return shards.write_records(
        path, np.stack([r.signal for r in records]), [r.label for r in records], CLASSES,
        first.channels, first.fs_hz, {c: [r.params[c] for r in records] for c in columns},
        column_units(), config_json, config_sha256, attrs)


__all__ = ["simulate", "check", "prepare", "simulate_raw", "save", "Record", "Model", "SimulationError"]
