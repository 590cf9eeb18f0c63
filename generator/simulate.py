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
from .params import CLASSES, PARAMS, class_of, parse_fault_type
from .physics import excitation, general, static
from .physics.kernel import STATUS_NONFINITE, STATUS_OK, integrate
from .sensor import add_noise, background_segment, load_background, resample

GRAVITY = 9.80665
RK4_STEP_LIMIT = 2.0  # omega_n dt must stay below this (RK4's stability limit is 2.83)
CHANNELS = ("x", "y")
TAIL_S = 0.01  # simulated beyond the record so the resampling filter has no end effect
RESONATOR_MASS_KG = 1.0  # Sawalhi & Randall's unit-mass sensor resonator
SLIP_STREAM, NOISE_STREAM, BACKGROUND_STREAM, WANDER_STREAM = 1, 2, 3, 4  # spawn keys of a record's random streams
WANDER_STEP_RAD = 0.25  # the spin-axis wander's random-walk step per contact passage (fault.ball_wander)

DERIVED_UNITS = {
    "shaft_hz": "Hz", "ftf_hz": "Hz", "bpfo_hz": "Hz", "bpfi_hz": "Hz", "bsf_hz": "Hz",
    "delta_o_um": "um", "impact_force_n": "N",
}


@dataclass
class Model:
    """Everything the kernels need, in SI units, plus what the record reports.

    The scalar fields up to ``eta`` describe the paper's 2-DOF model with at most one outer-race defect
    (the fast kernel of :mod:`generator.physics.kernel`); ``p``, ``dfx``, ``housing``, ``slip_sigma``
    describe the general model of :mod:`generator.physics.general`.  ``paper_compatible`` says whether
    the fast kernel computes exactly this model.
    """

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
    has_defect: bool  # one outer-race defect (the fast kernel's only defect)
    defect_centre: float  # rad
    half_angle: float  # rad
    ball_radius: float  # m
    race_radius: float  # m
    delta_o: float  # m (0 when deformation is off)
    f_impact: float  # N
    eta: float  # rad
    state0: np.ndarray  # [x, y, vx, vy] (paper model; the general state adds housing and resonators)
    omega_n: float  # rad/s, contact natural frequency at the static point
    frequencies: dict[str, float] = field(default_factory=dict)
    defects: list[dict[str, float]] = field(default_factory=list)
    housing: bool = False
    p: np.ndarray | None = None
    dfx: np.ndarray | None = None
    state0_general: np.ndarray | None = None
    slip_sigma: float = 0.0  # rad
    paper_compatible: bool = True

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
    kinds = parse_fault_type(cfg["fault.type"])
    if cfg["fault.size_mm"] >= bearing.ball_diameter_mm:
        raise ConfigError(f"fault.size_mm = {cfg['fault.size_mm']:g} mm is not smaller than the ball "
                          f"(ball diameter {bearing.ball_diameter_mm:g} mm)")
    limits = {"outer_race": ("the outer ring's section under the raceway", bearing.outer_section_mm),
              "inner_race": ("the inner ring's section under the raceway", bearing.inner_section_mm),
              "ball": ("the ball's radius", bearing.ball_diameter_mm / 2)}
    for kind in kinds:
        what, limit = limits[kind]
        if cfg["fault.depth_mm"] >= limit:
            raise ConfigError(f"fault.depth_mm = {cfg['fault.depth_mm']:g} mm is deeper than physical for a "
                              f"{kind} defect ({what} is {limit:.3g} mm)")
    if "ball" in kinds and cfg["fault.ball_index"] >= bearing.n_balls:
        raise ConfigError(f"fault.ball_index = {cfg['fault.ball_index']} is not a ball of a "
                          f"{bearing.n_balls}-ball bearing (0-{bearing.n_balls - 1})")
    if cfg["operating.speed_profile"] == "ramp" and cfg["operating.speed_end_rpm"] is None:
        raise ConfigError("operating.speed_end_rpm: required when operating.speed_profile = 'ramp'")
    dt = cfg["model.dt_s"]
    if cfg["transfer.housing"] and cfg["transfer.resonance_hz"] >= 0.5 / dt:
        raise ConfigError(f"transfer.resonance_hz = {cfg['transfer.resonance_hz']:g} Hz is above the Nyquist "
                          f"frequency of the integration step (1/(2 model.dt_s) = {0.5 / dt:g} Hz)")
    if cfg["signal.background_file"]:
        load_background(cfg["signal.background_file"], cfg["signal.fs_hz"], len(CHANNELS),
                        int(round(cfg["signal.duration_s"] * cfg["signal.fs_hz"])))
    return bearing


def _defect_rows(cfg, bearing: Bearing, shaft: float, cage: float) -> list[dict[str, float]]:
    """The defect table of the general kernel (one row per pit contact; a ball pit has two)."""
    size = cfg["fault.size_mm"] * 1e-3
    rr = bearing.ball_diameter_mm * 1e-3 / 2
    ro = bearing.outer_raceway_radius_mm * 1e-3
    ri = bearing.inner_raceway_radius_mm * 1e-3
    depth = cfg["fault.depth_mm"] * 1e-3
    load = cfg["operating.radial_load_n"]
    deform = cfg["model.deformation"]
    d_out = bearing.hertz_deformation_mm(load, cfg["model.delta_star"], "outer") * 1e-3 if deform else 0.0
    d_in = bearing.hertz_deformation_mm(load, cfg["model.delta_star"], "inner") * 1e-3 if deform else 0.0
    impact = cfg["model.impact_force"]
    mb = bearing.ball_mass_kg
    position = math.radians(cfg["fault.position_deg"])
    rows = []
    for kind in parse_fault_type(cfg["fault.type"]):
        if kind == "outer_race":
            half = excitation.defect_half_angle(size, ro)
            rows.append(dict(kind=general.OUTER, lead=position - half, half=half, body_r=ro, race_r=ro,
                             sigma=1.0, delta=d_out, depth=depth, ball=0,
                             eta=excitation.impact_angle(size, rr, ro, d_out),
                             fimp=excitation.impact_force(mb, cage, size, rr, ro, d_out) if impact else 0.0))
        elif kind == "inner_race":
            half = excitation.defect_half_angle(size, ri)
            rows.append(dict(kind=general.INNER, lead=position - half, half=half, body_r=ri, race_r=ri,
                             sigma=-1.0, delta=d_in, depth=depth, ball=0,
                             eta=excitation.impact_angle(size, rr, ri, d_in),
                             fimp=excitation.impact_force_impulse(mb, shaft - cage, half, ri, rr, ri, -1.0, d_in,
                                                                  size) if impact else 0.0))
        else:  # ball: the pit meets the outer race at spin angle 0 and the inner race at pi
            half = excitation.defect_half_angle(size, rr)
            spin = bearing.spin_ratio() * shaft
            for phase, race_r, sigma, delta in ((0.0, ro, 1.0, d_out), (math.pi, ri, -1.0, d_in)):
                rows.append(dict(kind=general.BALL, lead=phase - half, half=half, body_r=rr, race_r=race_r,
                                 sigma=sigma, delta=delta, depth=depth, ball=cfg["fault.ball_index"],
                                 eta=excitation.impact_angle(size, rr, rr, delta) if size < rr else 0.0,
                                 fimp=excitation.impact_force_impulse(mb, spin, half, rr, rr, race_r, sigma,
                                                                      delta, size) if impact else 0.0))
    return rows


def prepare(cfg: dict[str, Any]) -> Model:
    """Check a resolved config against the physics and build the kernels' constants."""
    bearing = check(cfg)
    size_m = cfg["fault.size_mm"] * 1e-3
    shaft = 2 * math.pi * cfg["operating.speed_rpm"] / 60  # Eq. (19)
    cage_ratio = bearing.cage_ratio(cfg["model.kinematics"])
    cage = cage_ratio * shaft  # Eq. (20) or standard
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
    defects = _defect_rows(cfg, bearing, shaft, cage)
    kinds = parse_fault_type(cfg["fault.type"])
    has_defect = kinds == ("outer_race",)
    delta_o = 0.0
    if cfg["model.deformation"]:
        delta_o = bearing.hertz_deformation_mm(cfg["operating.radial_load_n"], cfg["model.delta_star"]) * 1e-3
    half_angle = f_impact = eta = 0.0
    if has_defect:
        half_angle, f_impact, eta = defects[0]["half"], defects[0]["fimp"], defects[0]["eta"]
    if math.hypot(fx, fy) == 0.0:
        raise ConfigError("operating.radial_load_n: the bearing carries no load at all (no radial or "
                          "lateral load, gravity off); the ring's position is undefined")
    xy = static.solve(k_hertz, exponent, clearance, mu, fx, fy, bearing.n_balls)
    omega_n = math.sqrt(static.stiffness(xy, k_hertz, exponent, clearance, mu, bearing.n_balls) / mass)
    dt = cfg["model.dt_s"]
    if omega_n * dt > RK4_STEP_LIMIT:
        raise ConfigError(f"model.dt_s = {dt:g} s is too large to be stable: the contact natural frequency "
                          f"is {omega_n / (2 * math.pi):.0f} Hz, so RK4 needs dt_s <= {RK4_STEP_LIMIT / omega_n:.3g} s")
    if cfg["signal.fs_hz"] > (1.0 / dt) * (1 + 1e-9):
        raise ConfigError(f"signal.fs_hz = {cfg['signal.fs_hz']:g} Hz is above the integration rate "
                          f"1/model.dt_s = {1.0 / dt:g} Hz")
    freqs = bearing.fault_frequencies(shaft / (2 * math.pi), cfg["model.kinematics"])
    freqs["shaft_hz"] = shaft / (2 * math.pi)

    housing = cfg["transfer.housing"]
    p = np.zeros(general.N_PARAMS)
    p[general.P_MASS], p[general.P_DAMPING], p[general.P_K], p[general.P_EXP] = (
        mass, cfg["model.damping_ns_per_m"], k_hertz, exponent)
    p[general.P_CLEAR], p[general.P_MU], p[general.P_FX], p[general.P_FY] = clearance, mu, fx, fy
    omega_r = 2 * math.pi * cfg["transfer.resonance_hz"]
    p[general.P_MH], p[general.P_KH], p[general.P_CH] = (
        cfg["transfer.housing_mass_kg"], cfg["transfer.housing_stiffness_n_per_m"],
        cfg["transfer.housing_damping_ns_per_m"])
    p[general.P_MR] = RESONATOR_MASS_KG
    p[general.P_KR] = RESONATOR_MASS_KG * omega_r**2
    p[general.P_CR] = 2 * cfg["transfer.resonance_damping_ratio"] * RESONATOR_MASS_KG * omega_r
    p[general.P_CAGE_RATIO] = cage_ratio
    p[general.P_SPIN_RATIO] = bearing.spin_ratio() / cage_ratio
    p[general.P_RUNAWAY] = clearance + 0.02 * ball_radius
    p[general.P_BALL_R] = ball_radius
    if housing and omega_r * dt > RK4_STEP_LIMIT:
        raise ConfigError(f"transfer.resonance_hz = {cfg['transfer.resonance_hz']:g} Hz is too high for "
                          f"model.dt_s = {dt:g} s (RK4 needs 2 pi f dt <= {RK4_STEP_LIMIT})")
    cols = ("kind", "lead", "half", "body_r", "race_r", "sigma", "delta", "depth", "fimp", "eta", "ball")
    dfx = np.array([[row[c] for c in cols] for row in defects], dtype=float).reshape(len(defects), len(cols))
    state0_general = np.zeros(12)
    hx, hy = (fx / p[general.P_KH], fy / p[general.P_KH]) if housing else (0.0, 0.0)
    state0_general[:6] = xy[0] + hx, xy[1] + hy, hx, hy, hx, hy
    max_drop = max((excitation.defect_profile(r["half"], r["half"], r["body_r"], ball_radius, r["race_r"],
                                              r["sigma"], r["delta"], math.inf) for r in defects), default=0.0)
    paper_compatible = (not housing and kinds in ((), ("outer_race",)) and cfg["model.slip_percent"] == 0
                        and cfg["operating.speed_profile"] == "constant" and max_drop < cfg["fault.depth_mm"] * 1e-3)
    return Model(cfg=cfg, bearing=bearing, dt=dt, mass=mass, damping=cfg["model.damping_ns_per_m"],
                 k_hertz=k_hertz, exponent=exponent, clearance=clearance, mu=mu, fx=fx, fy=fy,
                 shaft_rad_s=shaft, cage_rad_s=cage, has_defect=has_defect,
                 defect_centre=math.radians(cfg["fault.position_deg"]), half_angle=half_angle,
                 ball_radius=ball_radius, race_radius=race_radius, delta_o=delta_o, f_impact=f_impact,
                 eta=eta, state0=np.array([xy[0], xy[1], 0.0, 0.0]), omega_n=omega_n, frequencies=freqs,
                 defects=defects, housing=housing, p=p, dfx=dfx, state0_general=state0_general,
                 slip_sigma=cfg["model.slip_percent"] / 100 * 2 * math.pi / bearing.n_balls,
                 paper_compatible=paper_compatible)


def shaft_motion(cfg: dict[str, Any], n_half_steps: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Shaft angle (rad) and speed (rad/s) at every half-step t_k = k dt/2, k = 0..n_half_steps.

    constant: omega0.  ramp: omega0 during the settle time, then linear to the end speed over the
    record, then constant.  sine: omega0 (1 + a sin(2 pi f t)).  Angles are the exact integrals.
    """
    t = np.arange(n_half_steps + 1) * (0.5 * dt)
    w0 = 2 * math.pi * cfg["operating.speed_rpm"] / 60
    profile = cfg["operating.speed_profile"]
    a, f = cfg["operating.fluctuation_percent"] / 100, cfg["operating.fluctuation_hz"]
    if profile == "constant" or (profile == "sine" and (a == 0 or f == 0)):
        return w0 * t, np.full_like(t, w0)
    if profile == "sine":
        return (w0 * t + w0 * a * (1 - np.cos(2 * math.pi * f * t)) / (2 * math.pi * f),
                w0 * (1 + a * np.sin(2 * math.pi * f * t)))
    w1 = 2 * math.pi * cfg["operating.speed_end_rpm"] / 60
    t0, span = cfg["model.settle_s"], cfg["signal.duration_s"]
    tau = np.clip(t - t0, 0.0, span)
    angle = w0 * np.minimum(t, t0) + w0 * tau + 0.5 * (w1 - w0) * tau**2 / span
    return angle + w1 * np.maximum(t - t0 - span, 0.0), w0 + (w1 - w0) * tau / span


def _raise_unstable(model: Model, status: int, done: int) -> None:
    cfg = model.cfg
    what = "non-finite state" if status == STATUS_NONFINITE else (
        f"inner-ring orbit beyond {model.runaway_m * 1e6:.0f} um")
    raise SimulationError(
        f"unstable integration ({what} at t = {done * model.dt:.4g} s) with "
        f"operating.speed_rpm={cfg['operating.speed_rpm']:g}, model.damping_ns_per_m={model.damping:g}, "
        f"model.mass_kg={model.mass:g}, model.friction_coefficient={model.mu:g}, "
        f"model.dt_s={model.dt:g}: raise the damping, lower the friction or the step")


def run_paper_kernel(model: Model, n_steps: int) -> np.ndarray:
    """The fast 2-DOF kernel; (n_steps, 4): x, y, ax, ay (SI).  Only for ``model.paper_compatible``."""
    out = np.empty((n_steps, 4))
    status, done = integrate(model.state0, n_steps, model.dt, model.mass, model.damping, model.k_hertz,
                             model.exponent, model.clearance, model.mu, model.fx, model.fy,
                             model.bearing.n_balls, 0.0, model.cage_rad_s, model.has_defect,
                             model.defect_centre, model.half_angle, model.ball_radius, model.race_radius,
                             model.delta_o, model.f_impact, model.eta, model.runaway_m, out)
    if status != STATUS_OK:
        _raise_unstable(model, status, done)
    return out


def slip_walk(model: Model, last_shaft_angle: float) -> np.ndarray:
    """The slip offsets (rad) by top-passage index: a seeded random walk with steps of ``slip_sigma``
    (zeros without slip), long enough for every ball passage up to ``last_shaft_angle``."""
    n = model.bearing.n_balls
    n_revs = int(math.ceil(model.p[general.P_CAGE_RATIO] * last_shaft_angle / (2 * math.pi))) + 3
    n_walk = n * (n_revs + 1)
    if model.slip_sigma == 0:
        return np.zeros(n_walk)
    rng = np.random.default_rng(np.random.SeedSequence(model.cfg["seed"], spawn_key=(SLIP_STREAM,)))
    return np.cumsum(rng.normal(0.0, model.slip_sigma, n_walk))


def ball_track(model: Model, last_shaft_angle: float) -> np.ndarray:
    """The chord scale of a ball defect at each of its contact passages (``fault.ball_wander``).

    Passage m (m = 2 (r + 1) + c: revolution r of the ball's spin past the pit's leading edge, c = 0 at
    the outer race, 1 at the inner race) finds the contact track u_m = A sin(theta_m) pit radii beside
    the pit's centre, theta_m a seeded random walk (theta_0 uniform, steps N(0, WANDER_STEP_RAD^2)), so
    the chord along the track is s_m = sqrt(1 - u_m^2) of the diameter (0 where |u_m| >= 1: no contact).
    Returns (n_passages, 2): the shortened pit's half-angle asin(s_m sin(half)) and s_m; no rows without
    a ball defect or with ``fault.ball_wander = 0`` (the kernel then skips the lookup)."""
    amplitude = model.cfg["fault.ball_wander"]
    balls = [row for row in model.defects if row["kind"] == general.BALL]
    if amplitude == 0 or not balls:
        return np.zeros((0, 2))
    spin_end = model.p[general.P_SPIN_RATIO] * model.p[general.P_CAGE_RATIO] * last_shaft_angle
    n = 2 * (int(math.ceil(spin_end / (2 * math.pi))) + 4)
    rng = np.random.default_rng(np.random.SeedSequence(model.cfg["seed"], spawn_key=(WANDER_STREAM,)))
    theta = rng.uniform(0.0, 2 * math.pi) + np.cumsum(rng.normal(0.0, WANDER_STEP_RAD, n))
    u = amplitude * np.sin(theta)
    scale = np.sqrt(np.clip(1.0 - u * u, 0.0, None))
    return np.column_stack([np.arcsin(scale * math.sin(balls[0]["half"])), scale])


def run_general_kernel(model: Model, n_steps: int, sensor_only: bool = False) -> np.ndarray:
    """The general kernel; (n_steps, 6): x, y, ax, ay of the inner ring, sx, sy of the sensor, or only
    (sx, sy) with ``sensor_only`` (a third of the memory at the integration rate)."""
    angles, speeds = shaft_motion(model.cfg, 2 * n_steps, model.dt)
    out = np.empty((n_steps, 2 if sensor_only else 6))
    status, done = general.integrate_general(model.state0_general, n_steps, model.dt, model.p, model.dfx,
                                             angles, speeds, model.bearing.n_balls,
                                             slip_walk(model, angles[-1]), ball_track(model, angles[-1]),
                                             model.housing, out)
    if status != STATUS_OK:
        _raise_unstable(model, status, done)
    return out


def run_kernel(model: Model, n_steps: int, sensor_only: bool = False) -> np.ndarray:
    """Integrate ``n_steps`` from the static state: columns x, y, ax, ay (inner ring) and, with the
    general kernel, sx, sy (sensor); the last two columns are always the sensor's accelerations (the
    paper's model has no housing: its sensor is the inner ring).  ``sensor_only``: just those two.
    Uses the fast paper kernel when it computes exactly this model, else the general one."""
    if model.paper_compatible:
        raw = run_paper_kernel(model, n_steps)
        return raw[:, 2:] if sensor_only else raw
    return run_general_kernel(model, n_steps, sensor_only)


def record_params(model: Model, seed: int) -> dict[str, Any]:
    """The per-record ``params/`` columns: every registry key plus the derived truth."""
    cfg = model.cfg
    out: dict[str, Any] = {p.column: cfg[p.key] for p in PARAMS}
    out["seed"] = seed
    out.update(model.frequencies)
    out["delta_o_um"] = model.delta_o * 1e6
    out["impact_force_n"] = max((row["fimp"] for row in model.defects), default=0.0)
    return out


def simulate(cfg: dict[str, Any]) -> Record:
    """Simulate one record from a resolved config (see :func:`generator.config.load`)."""
    model = prepare(cfg)
    dt = model.dt
    n_settle = int(round(cfg["model.settle_s"] / dt))
    n_record = int(round(cfg["signal.duration_s"] / dt))
    n_tail = int(round(TAIL_S / dt))
    acc = run_kernel(model, n_settle + n_record + n_tail, sensor_only=True).T  # the sensor's accelerations
    fs = cfg["signal.fs_hz"]
    # resample from a little before the record start so the filter's start-up lies in the settle time
    lead = min(n_settle, int(round(TAIL_S / dt)))
    sig = resample(acc[:, n_settle - lead:], 1.0 / dt, fs)
    skip = int(round(lead * dt * fs))
    n_out = int(round(cfg["signal.duration_s"] * fs))
    sig = sig[:, skip:skip + n_out]
    if sig.shape[1] != n_out:
        raise AssertionError(f"resampled {sig.shape[1]} samples, expected {n_out}")
    if cfg["signal.background_file"]:
        rng = np.random.default_rng(np.random.SeedSequence(cfg["seed"], spawn_key=(BACKGROUND_STREAM,)))
        sig = sig + background_segment(cfg["signal.background_file"], cfg["signal.background_scale"], fs,
                                       sig.shape, rng)
    rng = np.random.default_rng(np.random.SeedSequence(cfg["seed"], spawn_key=(NOISE_STREAM,)))
    sig = add_noise(sig, cfg["signal.snr_db"], rng, cfg["signal.noise_rms"])
    label = CLASSES.index(class_of(cfg["fault.type"]))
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
