"""Degradation physics of a rolling bearing's life: when a defect starts, how the spall grows, how the
surfaces roughen and the clearance opens, and when the bearing has failed.

Time is counted in shaft revolutions N (ISO 281 rates lives in revolutions).

* **Initiation** (ISO 281:2007): the basic rating life ``L10 = (C / P)^p x 10^6`` revolutions (p = 3 for
  ball bearings), the life that 90 % of a population reaches; the life at reliability R is
  ``a1(R) L10`` with ``a1 = 0.95 (ln(1/R) / ln(1/0.9))^(2/3) + 0.05`` (the standard's life-modification
  factor for reliability: a Weibull slope of 1.5 above a minimum of 0.05 L10).  A life draws R uniform
  in (0, 1) and its spall appears at ``N_i = initiation_life_factor x a1(R) x L10``.  With
  ``initiation_log_sigma`` s > 0 the initiation is log-normal instead, of the same median:
  ``N_i = initiation_life_factor x a1(0.5) x exp(s z) x L10``, z standard normal (the log-normal is the
  other law fatigue lives are described by; ISO 281's Weibull tail, a1 down to 0.05 at R -> 1, puts one
  life in ten below 0.1 of the median, shorter than any of the six PRONOSTIA learning lives).
* **Spall growth**, a Paris-type law in the spall length a (Paris & Erdogan 1963, with the stress-
  intensity range ``dK = Y dsigma sqrt(pi a)``): ``da/dN = B a^(m/2)``, B scaled with the load through
  the Hertz contact pressure (``dsigma ~ p_max ~ P^(1/3)`` for a ball contact): ``B = B_ref (P / C)^(m/3)``.
  Integrated in closed form over any interval of constant rate (:func:`spall_after`):
  ``m = 2``: ``a = a0 exp(B N)``; otherwise ``a = [a0^(1-m/2) + (1 - m/2) B N]^(1/(1-m/2))``, which for
  m > 2 reaches any size in a finite number of revolutions (:func:`revolutions_to_size`), the late,
  accelerating rise run-to-failure records show.  Spall propagation rates grow with spall size and
  contact stress in the endurance tests of Kotzalas & Harris ("Fatigue failure progression in ball
  bearings", ASME J. Tribology 123, 2001), the behaviour this law has; the defaults below are not their
  numbers: they are set by hand toward the shape and length of the six PRONOSTIA learning lives (not fitted
  by a search; each field's source says which).
  Stochastic rate: each life multiplies B by a log-normal factor (``growth_rate_sigma``), each interval
  by another (``growth_step_sigma``), both of median 1.
* **Spall depth**: ``depth_ratio x a``, at most ``max_depth_mm``.
* **Surface roughening and debris** (the broadband rise every run-to-failure record shows): the
  broadband floor's RMS grows as ``floor_rms_g + roughness_g_per_mm x a`` (a share ``floor_band_fraction``
  of its mean square band-limited around ``floor_band_hz``, the structure's band, the rest white) and
  debris knocks arrive at
  ``debris_rate_hz_per_mm x a`` per second, each of peak ``debris_peak_g`` (fed to the simulator's
  signal.noise_rms and background.impact_* keys).
* **Clearance growth** by wear: ``clearance_um + clearance_growth_um_per_mm x a`` (model.clearance_um).
* **Failure**: the first snapshot whose peak |acceleration| exceeds ``failure_peak_g`` on any channel
  (the PHM 2012 challenge's 20 g), or the spall reaching ``failure_spall_mm`` (below the ball diameter:
  the ball then drops into the spall), whichever comes first.

The parameters are one frozen dataclass, :class:`Degradation`; each field's unit, range and source
are in its metadata (:func:`describe` prints them) and :meth:`Degradation.replace` checks them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..errors import ConfigError
from ..validation import Option, Table, refuse


def _p(default, unit: str, lo: float, hi: float, source: str, help: str):
    """A field of :class:`Degradation`: a number in [lo, hi] (its declaration: :data:`TABLE`)."""
    return field(default=default, metadata={"unit": unit, "range": (lo, hi), "source": source, "help": help})


@dataclass(frozen=True)
class Degradation:
    """Degradation parameters (units, ranges and sources: field metadata; :func:`describe`)."""

    dynamic_load_rating_n: float = _p(4000.0, "N", 1.0, 1e8, "PRONOSTIA bearing (challenge documentation)",
                                      "basic dynamic load rating C")
    life_exponent: float = _p(3.0, "", 1.0, 10.0, "ISO 281 (3 for ball bearings, 10/3 for roller bearings)",
                              "exponent p of L10 = (C/P)^p 10^6 revolutions")
    initiation_life_factor: float = _p(0.075, "", 1e-4, 100.0, "the six PRONOSTIA lives: median(life / L10) "
                                       "/ a1(0.5) = 0.08 (benchmarks/life_real.py), rounded down for the propagation",
                                       "spall initiation at this x a1(R) x L10")
    initial_spall_mm: float = _p(0.1, "mm", 1e-3, 3.0, "assumed (a first pit of the order of the Hertz "
                                 "contact half-width)", "spall length a0 when it appears")
    paris_exponent: float = _p(4.0, "", 1.0, 8.0, "Paris-law exponents of steels are about 2-4; 4 "
                               "set by hand (a late, accelerating rise)", "m in da/dN = B a^(m/2)")
    growth_coefficient: float = _p(4.0e-4, "mm^(1-m/2)/rev", 1e-12, 1.0, "set by hand: a propagation of a few "
                                   "percent of a PRONOSTIA life", "B_ref, the rate at P = C")
    growth_rate_sigma: float = _p(0.5, "", 0.0, 3.0, "assumed", "log-normal sigma of each life's rate factor")
    growth_step_sigma: float = _p(0.2, "", 0.0, 3.0, "assumed", "log-normal sigma of each interval's rate factor")
    depth_ratio: float = _p(0.1, "", 0.0, 2.0, "assumed (shallow spalls, depth of the order of the "
                            "subsurface shear maximum)", "spall depth / length")
    max_depth_mm: float = _p(0.3, "mm", 1e-3, 10.0, "assumed", "largest spall depth")
    floor_rms_g: float = _p(0.3, "g", 0.0, 100.0, "PRONOSTIA: median RMS 0.29-0.52 g per channel in the "
                            "first tenth of the six lives (benchmarks/life_real.py)",
                            "broadband floor RMS of the healthy bearing")
    roughness_g_per_mm: float = _p(0.6, "g/mm", 0.0, 100.0, "set by hand toward the final RMS 1.2-5.4 g "
                                   "of the six lives",
                                   "broadband floor rise per mm of spall")
    debris_rate_hz_per_mm: float = _p(10.0, "1/(s mm)", 0.0, 1e5, "assumed", "debris knocks per second per "
                                      "mm of spall")
    debris_peak_g: float = _p(8.0, "g", 0.0, 1000.0, "set by hand toward the last-snapshot peaks "
                              "6-48 g of the six lives",
                              "peak of one debris knock")
    debris_mode_hz: float = _p(3000.0, "Hz", 1.0, 1e6, "assumed", "structural mode the knocks ring")
    clearance_um: float = _p(0.0, "um", -50.0, 1000.0, "fitted configs of this project (an interference fit "
                             "takes up the clearance)", "operating clearance of the new bearing")
    clearance_growth_um_per_mm: float = _p(2.0, "um/mm", 0.0, 1000.0, "assumed", "clearance opened per mm "
                                           "of spall")
    failure_peak_g: float = _p(20.0, "g", 0.0, 1e4, "PHM 2012 challenge: a run ends when the vibration "
                               "exceeds 20 g", "failure: snapshot peak above this")
    failure_spall_mm: float = _p(3.3, "mm", 1e-3, 100.0, "below the PRONOSTIA ball diameter (3.5 mm)",
                                 "failure: spall length reaching this")
    initiation_log_sigma: float = _p(0.0, "", 0.0, 3.0, "0: ISO 281's a1; configs/pronostia.toml: fitted to the six PRONOSTIA learning lives", "log-normal sigma of the initiation (0: ISO 281's Weibull a1)")
    floor_band_fraction: float = _p(0.0, "", 0.0, 1.0, "0: a white floor; configs/pronostia.toml: fitted to the band energies of the six PRONOSTIA lives' first tenth", "share of the floor's mean square in a band (the rest white)")
    floor_band_hz: float = _p(4000.0, "Hz", 1.0, 1e6, "PRONOSTIA: the six lives' floor peaks in 3-6 kHz (benchmarks/life_real.py)", "centre of the floor's band")
    floor_band_width_hz: float = _p(4000.0, "Hz", 1.0, 1e6, "PRONOSTIA: the six lives' floor peaks in 3-6 kHz", "width of the floor's band")

    def __post_init__(self):
        for option in TABLE:
            option.check(getattr(self, option.name))
        if self.initial_spall_mm >= self.failure_spall_mm:
            raise refuse("degradation.initial_spall_mm", self.initial_spall_mm,
                         f"below degradation.failure_spall_mm = {self.failure_spall_mm:g} mm")

    def replace(self, **changes: Any) -> "Degradation":
        """This with ``changes`` (field names) checked against their declarations (an int read as a float)."""
        return dataclasses.replace(self, **{k: TABLE.check(f"degradation.{k}", v) for k, v in changes.items()})

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | None) -> "Degradation":
        """From ``{"paris_exponent": 3, ...}`` or ``{"degradation.paris_exponent": 3}``."""
        return cls().replace(**{k.removeprefix("degradation."): v for k, v in (values or {}).items()})

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


TABLE = Table("degradation", "degradation key", tuple(
    Option(f"degradation.{f.name}", "float", f.default, f.metadata["unit"], f.metadata["help"],
           low=f.metadata["range"][0], high=f.metadata["range"][1], source=f.metadata["source"])
    for f in dataclasses.fields(Degradation)), title="Degradation: [degradation] keys", intro=(
    "The `[degradation]` table of a lives config (`configs/pronostia.toml`; `faultgen life simulate --set "
    "degradation.KEY=VALUE`): the laws of `generator/life/degradation.py`, each with its source."))
"""The degradation parameters as a table of the one option registry (:mod:`generator.validation`)."""


def describe() -> str:
    """One line per parameter: name [unit] = default (range): help. Source."""
    return "\n".join(f"{o.key}{f' [{o.unit}]' if o.unit else ''} = {o.default:g}  ({o.low:g} to {o.high:g}): "
                     f"{o.help}. Source: {o.source}" for o in TABLE)


# --- initiation --------------------------------------------------------------------------------------

def l10_revolutions(c_n: float, p_n: float, exponent: float = 3.0) -> float:
    """ISO 281 basic rating life, ``(C / P)^p x 10^6`` revolutions."""
    if c_n <= 0 or p_n <= 0:
        raise ConfigError(f"L10 needs C > 0 and P > 0 (C = {c_n:g} N, P = {p_n:g} N)")
    return (c_n / p_n) ** exponent * 1e6


def l10_seconds(c_n: float, p_n: float, speed_rpm: float, exponent: float = 3.0) -> float:
    """L10 in seconds at a constant shaft speed."""
    return l10_revolutions(c_n, p_n, exponent) / (speed_rpm / 60.0)


def reliability_factor(reliability) -> np.ndarray:
    """ISO 281:2007's a1 for reliability R (0 < R < 1): ``0.95 (ln(1/R)/ln(1/0.9))^(2/3) + 0.05``."""
    r = np.asarray(reliability, dtype=np.float64)
    if np.any((r <= 0) | (r >= 1)):
        raise ConfigError("reliability must be in (0, 1)")
    return 0.95 * (np.log(1.0 / r) / math.log(1.0 / 0.9)) ** (2.0 / 3.0) + 0.05


def initiation_factor(deg: Degradation, reliability: float) -> float:
    """The initiation life of reliability R in units of L10: ``initiation_life_factor x a1(R)`` (ISO 281's
    Weibull law), or, where ``initiation_log_sigma`` s > 0, the log-normal law of the same median
    ``initiation_life_factor x a1(0.5) x exp(s z)``, z the standard normal quantile of 1 - R."""
    if deg.initiation_log_sigma > 0:
        from scipy.special import ndtri

        return deg.initiation_life_factor * float(reliability_factor(0.5)) * math.exp(
            deg.initiation_log_sigma * float(ndtri(1.0 - reliability)))
    return deg.initiation_life_factor * float(reliability_factor(reliability))


def initiation_revolutions(deg: Degradation, load_n: float, rng: np.random.Generator) -> float:
    """Draw when a life's spall appears: :func:`initiation_factor` of R x L10, R uniform in (0, 1)."""
    r = 1.0 - rng.random()  # (0, 1]
    r = min(max(r, 1e-12), 1 - 1e-12)
    return initiation_factor(deg, r) * l10_revolutions(deg.dynamic_load_rating_n, load_n, deg.life_exponent)


# --- spall growth ------------------------------------------------------------------------------------

def growth_rate(deg: Degradation, load_n: float) -> float:
    """B at load P: ``B_ref (P / C)^(m/3)`` (Hertz: the contact pressure grows as P^(1/3))."""
    return deg.growth_coefficient * (load_n / deg.dynamic_load_rating_n) ** (deg.paris_exponent / 3.0)


def spall_after(a0_mm: float, revolutions: float, rate: float, m: float) -> float:
    """The closed-form solution of ``da/dN = rate a^(m/2)`` from ``a0_mm`` after ``revolutions``; ``inf``
    once an m > 2 law has blown up."""
    if revolutions < 0 or rate < 0 or a0_mm <= 0:
        raise ConfigError("spall_after needs a0 > 0, revolutions >= 0 and rate >= 0")
    if m == 2.0:
        return a0_mm * math.exp(rate * revolutions)
    e = 1.0 - m / 2.0
    base = a0_mm ** e + e * rate * revolutions
    if base <= 0:  # m > 2: past the blow-up
        return math.inf
    return base ** (1.0 / e)


def revolutions_to_size(a0_mm: float, a1_mm: float, rate: float, m: float) -> float:
    """Revolutions for the law of :func:`spall_after` to grow from ``a0_mm`` to ``a1_mm``."""
    if not 0 < a0_mm <= a1_mm or rate <= 0:
        raise ConfigError("revolutions_to_size needs 0 < a0 <= a1 and rate > 0")
    if m == 2.0:
        return math.log(a1_mm / a0_mm) / rate
    e = 1.0 - m / 2.0
    return (a1_mm ** e - a0_mm ** e) / (e * rate)


@dataclass(frozen=True)
class DefectState:
    """The bearing's state at one snapshot."""

    spall_mm: float        # 0 before initiation
    depth_mm: float
    floor_rms_g: float
    debris_rate_hz: float
    clearance_um: float

    @property
    def initiated(self) -> bool:
        return self.spall_mm > 0


def state_of(deg: Degradation, spall_mm: float) -> DefectState:
    """The defect state that goes with a spall length (0: the healthy bearing)."""
    a = float(spall_mm)
    return DefectState(a, min(deg.depth_ratio * a, deg.max_depth_mm), deg.floor_rms_g + deg.roughness_g_per_mm * a,
                       deg.debris_rate_hz_per_mm * a, deg.clearance_um + deg.clearance_growth_um_per_mm * a)


class SpallGrowth:
    """One life's spall, advanced interval by interval: exact over each interval (the rate is constant
    within it), with a drawn per-life and per-interval rate factor."""

    def __init__(self, deg: Degradation, load_n: float, rng: np.random.Generator):
        self.deg = deg
        self.n_init = initiation_revolutions(deg, load_n, rng)
        self.rate = growth_rate(deg, load_n) * math.exp(deg.growth_rate_sigma * rng.standard_normal())
        self.rng = rng
        self.revolutions = 0.0
        self.spall_mm = 0.0

    def advance(self, revolutions: float) -> float:
        """Advance by ``revolutions``; returns the spall length (mm, 0 before initiation, capped at the
        failure size)."""
        start, end = self.revolutions, self.revolutions + revolutions
        step_factor = math.exp(self.deg.growth_step_sigma * self.rng.standard_normal())
        if end > self.n_init:
            grow_from = max(start, self.n_init)
            a0 = self.spall_mm if self.spall_mm > 0 else self.deg.initial_spall_mm
            a = spall_after(a0, end - grow_from, self.rate * step_factor, self.deg.paris_exponent)
            self.spall_mm = min(a, self.deg.failure_spall_mm)
        self.revolutions = end
        return self.spall_mm
