"""One record: check a typed config against the physics, build the kernel's arrays, integrate, make the signal.

``simulate(cfg)`` makes the record of a :class:`generator.config.Config`; ``prepare(cfg)`` does everything
up to the integration and is where every physics-dependent input check lives (so a bad config fails before
any work is done).  The package's face, ``generator.simulate(...)``, builds the config from a path, a dict
or keywords and calls :func:`simulate`.

The integration runs in blocks of ``BLOCK_STEPS`` (:class:`KernelRun`, :func:`kernel_blocks`: the kernels
carry their state from block to block), and :func:`sensor_signal` passes each block of the sensor's
accelerations through the integration-rate stages (:func:`integration_stages`; the push/flush contract
is in :mod:`generator.chain.sensor`), the last of which resamples to ``signal.fs_hz``: a record's memory is its
output plus one block, whatever its number of integration steps (:func:`check_size` refuses the rest).
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .bearing import Bearing, resolve_bearing
from .config import Config
from .errors import ConfigError, SimulationError
from .params import BY_KEY, CLASSES, OMITTED_WHEN_UNSET, PARAMS, class_of
from .chain import machine
from .chain.sensor import Chain, add_noise, background_segment, holds_whole_stream, load_background, resampler
from .physics import excitation, general, static, structure
from .physics import paper
from .physics.rotor import RotorForces
from .physics.paper import STATUS_NONFINITE, STATUS_OK

GRAVITY = 9.80665
RK4_STEP_LIMIT = 2.0  # omega_n dt must stay below this (RK4's stability limit is 2.83)
CHANNELS = ("x", "y")
TAIL_S = 0.01  # simulated beyond the record so the resampling filter has no end effect
RESONATOR_MASS_KG = 1.0  # Sawalhi & Randall's unit-mass sensor resonator
SLIP_STREAM, NOISE_STREAM, BACKGROUND_STREAM, WANDER_STREAM, MACHINE_STREAM = 1, 2, 3, 4, 5  # spawn keys of a
# record's random streams (MACHINE_STREAM: the [background] sources, generator.chain.background)
WANDER_STEP_RAD = 0.25  # the spin-axis wander's random-walk step per contact passage (fault.ball_wander)
BLOCK_STEPS = 1 << 15  # integration steps per kernel block (a multiple of general.BLOCK_QUANTUM)
MAX_STEPS = 10**9  # integration steps one record may take (settle, record and tail; see check)
# memory a record needs beyond the imports and the blocks (see record_memory_bytes): bytes per output
# sample and channel (the machine's output-rate steps, generator.chain.machine, work in blocks and add none) and,
# for a resampler that holds the whole stream (the spline path), per integration step and channel.  Measured
# peak resident memory (benchmarks/bench_simulate.py, configs/cwru_ball.toml, 60 s against 1 s): 16 (16.7
# with every machine effect on) and 169 bytes; the figures here leave headroom for other allocators and
# numpy temporaries.
OUTPUT_BYTES_PER_SAMPLE = 32
WHOLE_STREAM_BYTES_PER_STEP = 200

DERIVED_UNITS = {
    "shaft_hz": "Hz", "ftf_hz": "Hz", "bpfo_hz": "Hz", "bpfi_hz": "Hz", "bsf_hz": "Hz",
    "delta_o_um": "um", "impact_force_n": "N", "support_damping_ns_per_m": "N s/m",
}


@dataclass
class KernelSetup:
    """What :func:`prepare` makes of a config: everything the kernels need, in SI units, plus what the record
    reports (named apart from :mod:`generator.ml.model`'s classifier; the field ``rotor`` holds the external
    forces of :mod:`generator.physics.rotor`).

    The scalar fields up to ``eta`` describe the paper's 2-DOF model with at most one outer-race defect
    (the fast kernel of :mod:`generator.physics.paper`); ``p``, ``dfx``, ``housing``, ``slip_sigma``
    describe the general model of :mod:`generator.physics.general`.  ``paper_compatible`` says whether
    the fast kernel computes exactly this model.  ``seed``, ``speed``, ``ball_wander`` feed the general kernel's
    shaft motion and random walks; ``fs_hz``, ``steps``, ``modes`` and ``direct_gain`` the integration-rate
    stages and the record's length.  No config is kept: what the kernels and the stages read is here.
    """

    seed: int
    speed: "SpeedProfile"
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
    rotor: RotorForces = field(default_factory=RotorForces)  # external forces on the inner ring (general kernel)
    ball_wander: float = 0.0  # fault.ball_wander
    damping_per_stiffness_s: float | None = None  # model.damping_per_stiffness_s (how the damping was set)
    fs_hz: float = 0.0  # the record's sample rate
    steps: tuple[int, int, int] = (0, 0, 0)  # integration steps: settle time, record, tail (record_steps)
    n_out: int = 0  # output samples of the record
    modes: tuple[structure.Mode, ...] = ()  # the structural modes that are on
    direct_gain: float = 1.0  # structure.direct_gain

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
    config: Config


def check(cfg: Config) -> Bearing:
    """The physics checks of a resolved config that need no static solution (cheap: a sweep runs them
    on every grid point up front); returns the bearing.  :func:`prepare` runs them too."""
    bearing = resolve_bearing(cfg)
    kinds = cfg.fault.kinds
    if cfg.fault.size_mm >= bearing.ball_diameter_mm:
        raise ConfigError(f"fault.size_mm = {cfg.fault.size_mm:g} mm is not smaller than the ball "
                          f"(ball diameter {bearing.ball_diameter_mm:g} mm)")
    limits = {"outer_race": ("the outer ring's section under the raceway", bearing.outer_section_mm),
              "inner_race": ("the inner ring's section under the raceway", bearing.inner_section_mm),
              "ball": ("the ball's radius", bearing.ball_diameter_mm / 2)}
    for kind in kinds:
        what, limit = limits[kind]
        if cfg.fault.depth_mm >= limit:
            raise ConfigError(f"fault.depth_mm = {cfg.fault.depth_mm:g} mm is deeper than physical for a "
                              f"{kind} defect ({what} is {limit:.3g} mm)")
    if "ball" in kinds and cfg.fault.ball_index >= bearing.n_balls:
        raise ConfigError(f"fault.ball_index = {cfg.fault.ball_index} is not a ball of a "
                          f"{bearing.n_balls}-ball bearing (0-{bearing.n_balls - 1})")
    if cfg.operating.speed_profile == "ramp" and cfg.operating.speed_end_rpm is None:
        raise ConfigError("operating.speed_end_rpm: required when operating.speed_profile = 'ramp'")
    dt = cfg.model.dt_s
    if cfg.transfer.housing and cfg.transfer.resonance_hz >= 0.5 / dt:
        raise ConfigError(f"transfer.resonance_hz = {cfg.transfer.resonance_hz:g} Hz is above the Nyquist "
                          f"frequency of the integration step (1/(2 model.dt_s) = {0.5 / dt:g} Hz)")
    for k, mode in enumerate(cfg.structure.modes, start=1):
        if mode.is_on and mode.hz >= 0.5 / dt:
            raise ConfigError(f"structure.mode{k}_hz = {mode.hz:g} Hz is above the Nyquist frequency of "
                              f"the integration step (1/(2 model.dt_s) = {0.5 / dt:g} Hz)")
    machine.check(cfg, peak_shaft_hz(SpeedProfile.of(cfg)))
    if cfg.signal.background_file:
        load_background(cfg.signal.background_file, cfg.signal.fs_hz, len(CHANNELS),
                        int(round(cfg.signal.duration_s * cfg.signal.fs_hz)))
    check_size(cfg)
    return bearing


def record_steps(cfg: Config) -> tuple[int, int, int]:
    """Integration steps of a record: the settle time, the record, the tail after it (``TAIL_S``)."""
    dt = cfg.model.dt_s
    return (int(round(cfg.model.settle_s / dt)), int(round(cfg.signal.duration_s / dt)),
            int(round(TAIL_S / dt)))


def record_memory_bytes(cfg: Config) -> int:
    """Estimated memory one record needs on top of the imports: its output (float64 while it is made,
    float32 when written: ``OUTPUT_BYTES_PER_SAMPLE`` per sample and channel; the machine's output-rate
    steps work in blocks, in place) and, when the resampler holds the whole stream (a rate ratio that is not
    a small fraction), the integration-rate signal with the temporaries of its zero-phase filter and
    spline.  The kernel's blocks are a fixed few MB (``BLOCK_STEPS``).  The per-sample figures are measured
    (benchmarks/bench_simulate.py, the peak resident memory of long against short records) with headroom."""
    n_out = int(round(cfg.signal.duration_s * cfg.signal.fs_hz))
    need = n_out * len(CHANNELS) * OUTPUT_BYTES_PER_SAMPLE
    if holds_whole_stream(1.0 / cfg.model.dt_s, cfg.signal.fs_hz):
        need += sum(record_steps(cfg)) * len(CHANNELS) * WHOLE_STREAM_BYTES_PER_STEP
    return need


def available_memory_bytes() -> int | None:
    """Memory available to a new allocation: MemAvailable of /proc/meminfo, else the free physical
    pages (os.sysconf); None where neither is known."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def check_size(cfg: Config) -> None:
    """Refuse a record without an output sample, one whose integration steps exceed ``MAX_STEPS``, or one
    whose estimated memory (:func:`record_memory_bytes`) exceeds the memory available now: one line naming
    the keys."""
    dt, duration = cfg.model.dt_s, cfg.signal.duration_s
    if int(round(duration * cfg.signal.fs_hz)) < 1:
        raise ConfigError(f"signal.duration_s = {duration:g} s: no sample at signal.fs_hz = {cfg.signal.fs_hz:g} Hz "
                          f"(a record needs at least 1 / fs = {1 / cfg.signal.fs_hz:g} s)")
    keys = f"model.dt_s = {dt:g} s, signal.duration_s = {duration:g} s"
    steps = sum(record_steps(cfg))
    if steps > MAX_STEPS:
        raise ConfigError(f"{keys}: {steps:.3g} integration steps (settle time, record and tail), more than "
                          f"the {MAX_STEPS:.0e} one record may take; raise model.dt_s or shorten signal.duration_s")
    need = record_memory_bytes(cfg)
    avail = available_memory_bytes()
    if avail is not None and need > avail:
        why = ("; signal.fs_hz x model.dt_s is not a small fraction, so the resampler holds the whole record "
               "at the integration rate: choose model.dt_s so that it is, or shorten signal.duration_s"
               if holds_whole_stream(1.0 / dt, cfg.signal.fs_hz) else
               "; shorten signal.duration_s or lower signal.fs_hz")
        raise ConfigError(f"{keys}: the record needs about {need / 2**30:.3g} GiB of memory, more than the "
                          f"{avail / 2**30:.3g} GiB available{why}")


def _defect_rows(cfg, bearing: Bearing, shaft: float, cage: float) -> list[dict[str, float]]:
    """The defect table of the general kernel (one row per pit contact; a ball pit has two)."""
    size = cfg.fault.size_mm * 1e-3
    rr = bearing.ball_diameter_mm * 1e-3 / 2
    ro = bearing.outer_raceway_radius_mm * 1e-3
    ri = bearing.inner_raceway_radius_mm * 1e-3
    depth = cfg.fault.depth_mm * 1e-3
    load = cfg.operating.radial_load_n
    deform = cfg.model.deformation
    d_out = bearing.hertz_deformation_mm(load, cfg.model.delta_star, "outer") * 1e-3 if deform else 0.0
    d_in = bearing.hertz_deformation_mm(load, cfg.model.delta_star, "inner") * 1e-3 if deform else 0.0
    impact = cfg.model.impact_force
    mb = bearing.ball_mass_kg
    position = math.radians(cfg.fault.position_deg)
    rows = []
    for kind in cfg.fault.kinds:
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
                                 sigma=sigma, delta=delta, depth=depth, ball=cfg.fault.ball_index,
                                 eta=excitation.impact_angle(size, rr, rr, delta) if size < rr else 0.0,
                                 fimp=excitation.impact_force_impulse(mb, spin, half, rr, rr, race_r, sigma,
                                                                      delta, size) if impact else 0.0))
    return rows


def support_damping(cfg: Config, k_static: float) -> float:
    """The bearing support damping C_b (N s/m): ``model.damping_per_stiffness_s`` times the contact stiffness
    ``k_static`` (N/m) at the static point when that key is set (Kraemer's rule for rolling bearings,
    C_b = (0.25 ... 2.5) 1e-5 s x k), else ``model.damping_ns_per_m``."""
    factor = cfg.model.damping_per_stiffness_s
    return cfg.model.damping_ns_per_m if factor is None else factor * k_static


def prepare(cfg: Config) -> KernelSetup:
    """Check a resolved config against the physics and build the kernels' constants."""
    bearing = check(cfg)
    shaft = 2 * math.pi * cfg.operating.speed_rpm / 60  # Eq. (19)
    cage_ratio = bearing.cage_ratio(cfg.model.kinematics)
    cage = cage_ratio * shaft  # Eq. (20) or standard
    mass = cfg.model.mass_kg
    kp = cfg.model.contact_stiffness or bearing.hertz_constant(cfg.model.delta_star)
    exponent = cfg.model.contact_exponent
    k_hertz = kp * 1000.0**exponent  # N/mm^n -> N/m^n
    clearance = cfg.model.clearance_um * 1e-6
    mu = cfg.model.friction_coefficient
    fx = cfg.operating.lateral_load_n
    fy = cfg.operating.radial_load_n + (mass * GRAVITY if cfg.model.gravity else 0.0)
    ball_radius = bearing.ball_diameter_mm * 1e-3 / 2
    race_radius = bearing.outer_raceway_radius_mm * 1e-3
    defects = _defect_rows(cfg, bearing, shaft, cage)
    kinds = cfg.fault.kinds
    has_defect = kinds == ("outer_race",)
    delta_o = 0.0
    if cfg.model.deformation:
        delta_o = bearing.hertz_deformation_mm(cfg.operating.radial_load_n, cfg.model.delta_star) * 1e-3
    half_angle = f_impact = eta = 0.0
    if has_defect:
        half_angle, f_impact, eta = defects[0]["half"], defects[0]["fimp"], defects[0]["eta"]
    if math.hypot(fx, fy) == 0.0:
        raise ConfigError("operating.radial_load_n: the bearing carries no load at all (no radial or "
                          "lateral load, gravity off); the ring's position is undefined")
    xy = static.solve(k_hertz, exponent, clearance, mu, fx, fy, bearing.n_balls)
    k_static = static.stiffness(xy, k_hertz, exponent, clearance, mu, bearing.n_balls)
    omega_n = math.sqrt(k_static / mass)
    damping = support_damping(cfg, k_static)
    dt = cfg.model.dt_s
    if omega_n * dt > RK4_STEP_LIMIT:
        raise ConfigError(f"model.dt_s = {dt:g} s is too large to be stable: the contact natural frequency "
                          f"is {omega_n / (2 * math.pi):.0f} Hz, so RK4 needs dt_s <= {RK4_STEP_LIMIT / omega_n:.3g} s")
    zeta = damping / (2.0 * math.sqrt(k_static * mass))
    # an overdamped contact mode's fast root, omega_n (zeta + sqrt(zeta^2 - 1)), bounds the step instead
    fast_root = omega_n * (zeta + math.sqrt(zeta * zeta - 1.0)) if zeta > 1.0 else omega_n
    if fast_root * dt > RK4_STEP_LIMIT:
        key = ("model.damping_per_stiffness_s" if cfg.model.damping_per_stiffness_s is not None
               else "model.damping_ns_per_m")
        raise ConfigError(f"{key}: C_b = {damping:g} N s/m overdamps the contact mode (damping ratio {zeta:.3g}) so "
                          f"much that RK4 needs model.dt_s <= {RK4_STEP_LIMIT / fast_root:.3g} s; lower the damping")
    if cfg.signal.fs_hz > (1.0 / dt) * (1 + 1e-9):
        raise ConfigError(f"signal.fs_hz = {cfg.signal.fs_hz:g} Hz is above the integration rate "
                          f"1/model.dt_s = {1.0 / dt:g} Hz")
    freqs = bearing.fault_frequencies(shaft / (2 * math.pi), cfg.model.kinematics)
    freqs["shaft_hz"] = shaft / (2 * math.pi)

    housing = cfg.transfer.housing
    p = np.zeros(general.N_PARAMS)
    p[general.P_MASS], p[general.P_DAMPING], p[general.P_K], p[general.P_EXP] = (
        mass, damping, k_hertz, exponent)
    p[general.P_CLEAR], p[general.P_MU], p[general.P_FX], p[general.P_FY] = clearance, mu, fx, fy
    omega_r = 2 * math.pi * cfg.transfer.resonance_hz
    p[general.P_MH], p[general.P_KH], p[general.P_CH] = (
        cfg.transfer.housing_mass_kg, cfg.transfer.housing_stiffness_n_per_m,
        cfg.transfer.housing_damping_ns_per_m)
    p[general.P_MR] = RESONATOR_MASS_KG
    p[general.P_KR] = RESONATOR_MASS_KG * omega_r**2
    p[general.P_CR] = 2 * cfg.transfer.resonance_damping_ratio * RESONATOR_MASS_KG * omega_r
    p[general.P_CAGE_RATIO] = cage_ratio
    p[general.P_SPIN_RATIO] = bearing.spin_ratio() / cage_ratio
    p[general.P_RUNAWAY] = clearance + 0.02 * ball_radius
    p[general.P_BALL_R] = ball_radius
    if housing and omega_r * dt > RK4_STEP_LIMIT:
        raise ConfigError(f"transfer.resonance_hz = {cfg.transfer.resonance_hz:g} Hz is too high for "
                          f"model.dt_s = {dt:g} s (RK4 needs 2 pi f dt <= {RK4_STEP_LIMIT})")
    cols = ("kind", "lead", "half", "body_r", "race_r", "sigma", "delta", "depth", "fimp", "eta", "ball")
    dfx = np.array([[row[c] for c in cols] for row in defects], dtype=float).reshape(len(defects), len(cols))
    state0_general = np.zeros(12)
    hx, hy = (fx / p[general.P_KH], fy / p[general.P_KH]) if housing else (0.0, 0.0)
    state0_general[:6] = xy[0] + hx, xy[1] + hy, hx, hy, hx, hy
    max_drop = max((excitation.defect_profile(r["half"], r["half"], r["body_r"], ball_radius, r["race_r"],
                                              r["sigma"], r["delta"], math.inf) for r in defects), default=0.0)
    rotor = RotorForces.from_config(cfg.rotor, cfg.motor)
    paper_compatible = (not housing and not rotor.is_on and kinds in ((), ("outer_race",)) and cfg.model.slip_percent == 0
                        and cfg.operating.speed_profile == "constant" and max_drop < cfg.fault.depth_mm * 1e-3)
    steps = record_steps(cfg)
    return KernelSetup(seed=cfg.seed, speed=SpeedProfile.of(cfg), bearing=bearing, dt=dt, mass=mass, damping=damping,
                 k_hertz=k_hertz, exponent=exponent, clearance=clearance, mu=mu, fx=fx, fy=fy,
                 shaft_rad_s=shaft, cage_rad_s=cage, has_defect=has_defect,
                 defect_centre=math.radians(cfg.fault.position_deg), half_angle=half_angle,
                 ball_radius=ball_radius, race_radius=race_radius, delta_o=delta_o, f_impact=f_impact,
                 eta=eta, state0=np.array([xy[0], xy[1], 0.0, 0.0]), omega_n=omega_n, frequencies=freqs,
                 defects=defects, housing=housing, p=p, dfx=dfx, state0_general=state0_general,
                 slip_sigma=cfg.model.slip_percent / 100 * 2 * math.pi / bearing.n_balls,
                 paper_compatible=paper_compatible, rotor=rotor, ball_wander=cfg.fault.ball_wander,
                 damping_per_stiffness_s=cfg.model.damping_per_stiffness_s, fs_hz=cfg.signal.fs_hz, steps=steps,
                 n_out=int(round(cfg.signal.duration_s * cfg.signal.fs_hz)),
                 modes=tuple(structure.modes_from_config(cfg.structure)), direct_gain=cfg.structure.direct_gain)


@dataclass(frozen=True)
class SpeedProfile:
    """The shaft's speed over a record (``operating.speed_*``, ``operating.fluctuation_*``), with the settle
    time and the record's length that a ramp spans."""

    speed_rpm: float
    profile: str  # "constant", "ramp" or "sine"
    speed_end_rpm: float | None
    fluctuation_percent: float
    fluctuation_hz: float
    settle_s: float
    duration_s: float

    @classmethod
    def of(cls, cfg: Config) -> "SpeedProfile":
        op = cfg.operating
        return cls(op.speed_rpm, op.speed_profile, op.speed_end_rpm, op.fluctuation_percent, op.fluctuation_hz,
                   cfg.model.settle_s, cfg.signal.duration_s)

    @property
    def is_constant(self) -> bool:
        """Whether the shaft turns at ``speed_rpm`` throughout (see :func:`shaft_motion`)."""
        return self.profile == "constant" or (self.profile == "sine" and (self.fluctuation_percent == 0
                                                                          or self.fluctuation_hz == 0))


def shaft_motion(speed: SpeedProfile, n_half_steps: int, dt: float, first: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Shaft angle (rad) and speed (rad/s) at every half-step t_k = k dt/2, k = first..n_half_steps
    (each value depends only on its k, so a block of half-steps gives the same numbers as the whole run).

    constant: omega0.  ramp: omega0 during the settle time, then linear to the end speed over the
    record, then constant.  sine: omega0 (1 + a sin(2 pi f t)).  Angles are the exact integrals.
    """
    return shaft_motion_at(speed, np.arange(first, n_half_steps + 1) * (0.5 * dt))


def shaft_motion_at(speed: SpeedProfile, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shaft angle (rad) and speed (rad/s) at the times ``t`` (s) (see :func:`shaft_motion`)."""
    w0 = 2 * math.pi * speed.speed_rpm / 60
    a, f = speed.fluctuation_percent / 100, speed.fluctuation_hz
    if speed.is_constant:
        return w0 * t, np.full_like(t, w0)
    if speed.profile == "sine":
        return (w0 * t + w0 * a * (1 - np.cos(2 * math.pi * f * t)) / (2 * math.pi * f),
                w0 * (1 + a * np.sin(2 * math.pi * f * t)))
    w1 = 2 * math.pi * speed.speed_end_rpm / 60
    t0, span = speed.settle_s, speed.duration_s
    tau = np.clip(t - t0, 0.0, span)
    angle = w0 * np.minimum(t, t0) + w0 * tau + 0.5 * (w1 - w0) * tau**2 / span
    return angle + w1 * np.maximum(t - t0 - span, 0.0), w0 + (w1 - w0) * tau / span


def peak_shaft_hz(speed: SpeedProfile) -> float:
    """The highest shaft frequency (Hz) of :func:`shaft_motion_at`'s profile: the speed itself when constant,
    the larger of the two speeds of a ramp, omega0 (1 + a) for a sine."""
    rpm = speed.speed_rpm
    if speed.is_constant:
        return rpm / 60
    if speed.profile == "sine":
        return rpm * (1 + speed.fluctuation_percent / 100) / 60
    return max(rpm, speed.speed_end_rpm) / 60


def _raise_unstable(model: KernelSetup, status: int, done: int) -> None:
    what = "non-finite state" if status == STATUS_NONFINITE else (
        f"inner-ring orbit beyond {model.runaway_m * 1e6:.0f} um")
    factor = model.damping_per_stiffness_s
    damping = (f"model.damping_ns_per_m={model.damping:g}" if factor is None else
               f"model.damping_per_stiffness_s={factor:g} (C_b = {model.damping:g} N s/m)")
    raise SimulationError(
        f"unstable integration ({what} at t = {done * model.dt:.4g} s) with "
        f"operating.speed_rpm={model.speed.speed_rpm:g}, {damping}, "
        f"model.mass_kg={model.mass:g}, model.friction_coefficient={model.mu:g}, "
        f"model.dt_s={model.dt:g}: raise the damping, lower the friction or the step")


def slip_walk(model: KernelSetup, last_shaft_angle: float) -> np.ndarray:
    """The slip offsets (rad) by top-passage index: a seeded random walk with steps of ``slip_sigma``
    (zeros without slip), long enough for every ball passage up to ``last_shaft_angle``."""
    n = model.bearing.n_balls
    n_revs = int(math.ceil(model.p[general.P_CAGE_RATIO] * last_shaft_angle / (2 * math.pi))) + 3
    n_walk = n * (n_revs + 1)
    if model.slip_sigma == 0:
        return np.zeros(n_walk)
    rng = np.random.default_rng(np.random.SeedSequence(model.seed, spawn_key=(SLIP_STREAM,)))
    return np.cumsum(rng.normal(0.0, model.slip_sigma, n_walk))


def ball_track(model: KernelSetup, last_shaft_angle: float) -> np.ndarray:
    """The chord scale of a ball defect at each of its contact passages (``fault.ball_wander``).

    Passage m (m = 2 (r + 1) + c: revolution r of the ball's spin past the pit's leading edge, c = 0 at
    the outer race, 1 at the inner race) finds the contact track u_m = A sin(theta_m) pit radii beside
    the pit's centre, theta_m a seeded random walk (theta_0 uniform, steps N(0, WANDER_STEP_RAD^2)), so
    the chord along the track is s_m = sqrt(1 - u_m^2) of the diameter (0 where |u_m| >= 1: no contact).
    Returns (n_passages, 2): the shortened pit's half-angle asin(s_m sin(half)) and s_m; no rows without
    a ball defect or with ``fault.ball_wander = 0`` (the kernel then skips the lookup)."""
    amplitude = model.ball_wander
    balls = [row for row in model.defects if row["kind"] == general.BALL]
    if amplitude == 0 or not balls:
        return np.zeros((0, 2))
    spin_end = model.p[general.P_SPIN_RATIO] * model.p[general.P_CAGE_RATIO] * last_shaft_angle
    n = 2 * (int(math.ceil(spin_end / (2 * math.pi))) + 4)
    rng = np.random.default_rng(np.random.SeedSequence(model.seed, spawn_key=(WANDER_STREAM,)))
    theta = rng.uniform(0.0, 2 * math.pi) + np.cumsum(rng.normal(0.0, WANDER_STEP_RAD, n))
    u = amplitude * np.sin(theta)
    scale = np.sqrt(np.clip(1.0 - u * u, 0.0, None))
    return np.column_stack([np.arcsin(scale * math.sin(balls[0]["half"])), scale])


class KernelRun:
    """One integration of ``model`` from its static state at t = 0, advanced block by block.

    The kernel is the fast paper kernel when it computes exactly this model (``model.paper_compatible``),
    else the general one; either carries its state from one block to the next (the paper kernel's carry,
    the general kernel's workspace), so the blocks together are bit for bit the one-call run.  The
    general kernel's shaft angles and speeds are computed per block (:func:`shaft_motion`); the slip walk
    and the ball track are drawn once for the whole run (``n_steps``)."""

    def __init__(self, model: KernelSetup, n_steps: int):
        self.model, self.n_steps, self.done = model, n_steps, 0
        self.paper = model.paper_compatible
        self.columns = 4 if self.paper else 6  # x, y, ax, ay (+ sx, sy); the last two are the sensor's
        if self.paper:
            self._carry = paper.initial_carry(model.state0)
        else:
            last = shaft_motion(model.speed, 2 * n_steps, model.dt, first=2 * n_steps)[0][-1]
            angle0, speed0 = shaft_motion(model.speed, 0, model.dt)
            self._ws = general.init_general(model.state0_general, model.p, model.dfx, angle0[0], speed0[0],
                                            model.bearing.n_balls, slip_walk(model, last), ball_track(model, last))
            self._rotor = model.rotor.kernel_params()  # the rotor's forces, computed in the kernel
            self._constant = model.speed.is_constant
            self._speeds = None  # at a constant speed: the speed at every half-step of a block, made once

    def _shaft_motion(self, first: int, last: int) -> tuple[np.ndarray, np.ndarray]:
        """:func:`shaft_motion` of half-steps ``first .. last``, the same numbers; at a constant speed the
        angles are computed in place (one array, not three) and the speeds array is reused."""
        m = self.model
        if not self._constant:
            return shaft_motion(m.speed, last, m.dt, first=first)
        w0 = 2 * math.pi * m.speed.speed_rpm / 60
        angle = np.arange(first, last + 1, dtype=float)  # the integers, exactly
        angle *= 0.5 * m.dt
        angle *= w0
        if self._speeds is None or self._speeds.shape[0] < angle.shape[0]:
            self._speeds = np.full(angle.shape[0], w0)
        return angle, self._speeds[:angle.shape[0]]

    def advance(self, out: np.ndarray) -> None:
        """Integrate the next ``len(out)`` steps into ``out`` (rows; C-contiguous): all ``columns``, or,
        with the general kernel, two columns for the sensor's accelerations only.  A new block must
        start on a multiple of ``general.BLOCK_QUANTUM`` steps (every block but the last a multiple)."""
        m, first, nb = self.model, self.done, out.shape[0]
        if first + nb > self.n_steps:
            raise ValueError(f"KernelRun: {first + nb} steps asked of a run of {self.n_steps}")
        if first % general.BLOCK_QUANTUM:
            raise ValueError(f"KernelRun: a block starts at step {first}, not a multiple of {general.BLOCK_QUANTUM}")
        if self.paper:
            status, done = paper.integrate(
                self._carry, first, nb, m.dt, m.mass, m.damping, m.k_hertz, m.exponent, m.clearance, m.mu, m.fx,
                m.fy, m.bearing.n_balls, 0.0, m.cage_rad_s, m.has_defect, m.defect_centre, m.half_angle,
                m.ball_radius, m.race_radius, m.delta_o, m.f_impact, m.eta, m.runaway_m, out)
        else:
            angles, speeds = self._shaft_motion(2 * first, 2 * (first + nb))
            status, done = general.integrate_general(self._ws, first, nb, m.dt, angles, speeds, self._rotor,
                                                     m.bearing.n_balls, m.housing, out)
        if status != STATUS_OK:
            _raise_unstable(m, status, done)
        self.done = first + nb


def kernel_blocks(model: KernelSetup, n_steps: int, sensor_only: bool = False, first: int = 0,
                  block_steps: int = BLOCK_STEPS):
    """Integrate ``n_steps`` from the static state in blocks of ``block_steps`` and yield, block by block,
    the rows of steps ``first`` .. ``n_steps - 1`` (the earlier ones are integrated and dropped): arrays
    (rows, columns) as :func:`run_kernel` lays them out.  Each array is a view of one buffer that the
    next block overwrites: use or copy it before asking for the next.  Memory: one block."""
    if block_steps <= 0 or block_steps % general.BLOCK_QUANTUM:
        raise ValueError(f"block_steps = {block_steps} is not a positive multiple of {general.BLOCK_QUANTUM}")
    run = KernelRun(model, n_steps)
    narrow = sensor_only and not run.paper  # the general kernel writes only the sensor columns
    buf = np.empty((min(block_steps, max(n_steps, 0)), 2 if narrow else run.columns))
    for start in range(0, n_steps, block_steps):
        nb = min(block_steps, n_steps - start)
        run.advance(buf[:nb])
        if start + nb > first:
            rows = buf[max(first - start, 0):nb]
            yield rows[:, 2:] if sensor_only and run.paper else rows


def run_kernel(model: KernelSetup, n_steps: int, sensor_only: bool = False, block_steps: int = BLOCK_STEPS) -> np.ndarray:
    """Integrate ``n_steps`` from the static state: columns x, y, ax, ay (inner ring) and, with the
    general kernel, sx, sy (sensor); the last two columns are always the sensor's accelerations (the
    paper's model has no housing: its sensor is the inner ring).  ``sensor_only``: just those two.
    Uses the fast paper kernel when it computes exactly this model, else the general one.  The whole
    run in memory, for tests, plots and benchmarks; :func:`simulate` streams :func:`kernel_blocks`."""
    run = KernelRun(model, n_steps)
    narrow = sensor_only and not run.paper
    out = np.empty((n_steps, 2 if narrow else run.columns))
    for start in range(0, n_steps, block_steps):
        run.advance(out[start:start + block_steps])
    return out[:, 2:] if sensor_only and run.paper else out


def run_paper_kernel(model: KernelSetup, n_steps: int) -> np.ndarray:
    """The fast 2-DOF kernel; (n_steps, 4): x, y, ax, ay (SI).  Only for ``model.paper_compatible``."""
    if not model.paper_compatible:
        raise ValueError("run_paper_kernel: the paper kernel does not compute this model")
    return run_kernel(model, n_steps)


def run_general_kernel(model: KernelSetup, n_steps: int, sensor_only: bool = False) -> np.ndarray:
    """The general kernel (for any model); (n_steps, 6): x, y, ax, ay of the inner ring, sx, sy of the
    sensor, or only (sx, sy) with ``sensor_only`` (a third of the memory at the integration rate)."""
    if model.paper_compatible:
        model = dataclasses.replace(model, paper_compatible=False)
    return run_kernel(model, n_steps, sensor_only)


def integration_stages(model: KernelSetup) -> list:
    """The integration-rate stages the sensor's accelerations go through, in order (the stage contract:
    :mod:`generator.chain.sensor`, "integration-rate stages"); the resampler to ``signal.fs_hz`` stays last.
    The structural modes between the housing and the sensor (:mod:`generator.physics.structure`) come first
    when any is on."""
    stages = [resampler(1.0 / model.dt, model.fs_hz, len(CHANNELS))]
    if not model.modes:  # then the kernel's output is used as it is, bit for bit
        return stages
    return [structure.StructuralModes(list(model.modes), model.direct_gain, 1.0 / model.dt)] + stages


def sensor_signal(model: KernelSetup, block_steps: int = BLOCK_STEPS) -> np.ndarray:
    """The sensor's accelerations at ``signal.fs_hz`` over the record, (channels, samples), float64.

    Integrated block by block (:func:`kernel_blocks`) through the settle time, the record and a tail of
    ``TAIL_S``; the blocks from a little (``TAIL_S``) before the record's start on go through
    :func:`integration_stages` (so the filters' start-up lies in the settle time and their end beyond
    the record), and only the record's output samples are kept.  Memory: the output and one block."""
    dt = model.dt
    n_settle, n_record, n_tail = model.steps
    lead = min(n_settle, n_tail)
    fs = model.fs_hz
    skip = int(round(lead * dt * fs))  # output samples before the record's start
    n_out = model.n_out
    chain = Chain(integration_stages(model), len(CHANNELS))
    sig = np.empty((len(CHANNELS), n_out))
    pos = -skip  # index in the record of the next sample the chain returns

    def keep(y: np.ndarray) -> None:  # y: (samples, channels) from the chain
        nonlocal pos
        a, b = max(pos, 0), min(pos + y.shape[0], n_out)
        if b > a:
            sig[:, a:b] = y[a - pos:b - pos].T
        pos += y.shape[0]

    for block in kernel_blocks(model, n_settle + n_record + n_tail, sensor_only=True, first=n_settle - lead,
                               block_steps=block_steps):
        keep(chain.push(block))
    keep(chain.flush())
    if pos < n_out:
        raise AssertionError(f"resampled {pos} samples of the record, expected {n_out}")
    return sig


def record_params(cfg: Config, model: KernelSetup) -> dict[str, Any]:
    """The per-record ``params/`` columns: every registry key (the flat form, :meth:`Config.to_flat`) plus
    the derived truth."""
    out: dict[str, Any] = {BY_KEY[key].column: value for key, value in cfg.to_flat().items()
                           if value is not None or key not in OMITTED_WHEN_UNSET}
    out["seed"] = cfg.seed
    out.update(model.frequencies)
    out["delta_o_um"] = model.delta_o * 1e6
    out["impact_force_n"] = max((row["fimp"] for row in model.defects), default=0.0)
    out["support_damping_ns_per_m"] = model.damping
    return out


def simulate(cfg: Config) -> Record:
    """Simulate one record of a typed config (:func:`generator.config.build` or :func:`generator.config.load`
    makes one; :meth:`generator.config.Config.from_flat` makes one of the flat form)."""
    model = prepare(cfg)
    fs = cfg.signal.fs_hz
    sig = sensor_signal(model)
    if cfg.signal.background_file:
        rng = np.random.default_rng(np.random.SeedSequence(cfg.seed, spawn_key=(BACKGROUND_STREAM,)))
        sig = sig + background_segment(cfg.signal.background_file, cfg.signal.background_scale, fs,
                                       sig.shape, rng)
    rng = np.random.default_rng(np.random.SeedSequence(cfg.seed, spawn_key=(NOISE_STREAM,)))
    sig = add_noise(sig, cfg.signal.snr_db, rng, cfg.signal.noise_rms)
    if machine.is_on(cfg):  # sensor direction, background sources, DAQ filters, ADC (generator.chain.machine)
        sig = machine.finish(cfg, sig, fs, model.steps[0] * model.dt, lambda t: shaft_motion_at(model.speed, t)[0],
                             np.random.SeedSequence(cfg.seed, spawn_key=(MACHINE_STREAM,)))
    label = CLASSES.index(class_of(cfg.fault.type))
    return Record(signal=sig.astype(np.float32), fs_hz=fs, channels=machine.channels(cfg), label=label,
                  params=record_params(cfg, model), config=cfg)


def simulate_raw(cfg: Config, duration_s: float | None = None) -> tuple[KernelSetup, np.ndarray]:
    """The kernel's output at the integration rate, settle time included (for tests and plots)."""
    model = prepare(cfg)
    dur = cfg.signal.duration_s if duration_s is None else duration_s
    return model, run_kernel(model, int(round(dur / model.dt)))




def column_units() -> dict[str, str]:
    """Unit of every ``params/`` column a record carries."""
    units = {p.column: p.unit for p in PARAMS}
    units.update(DERIVED_UNITS)
    return units


__all__ = ["simulate", "check", "prepare", "simulate_raw", "column_units", "Record", "KernelSetup", "SimulationError"]
