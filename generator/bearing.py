"""Bearing geometry, presets, Hertz constants and kinematic fault frequencies.

Lengths are in mm (as in the paper and the bearing catalogues), masses in kg, angles in degrees;
the simulation converts to SI where it builds its arrays.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

from .errors import ConfigError

STEEL_DENSITY_KG_M3 = 7850.0


@dataclass(frozen=True)
class Bearing:
    """A deep-groove ball bearing.

    ``outer_diameter_mm`` is the ring's outside diameter D_o: the paper's Eq. (20) uses R_o = D_o/2
    (Table 2's "this research model" frequencies are reproduced only with that value).  The outer
    *raceway* radius, which the defect geometry of Eqs. (2)-(18) needs, is ``(d_m + D_r)/2``.
    """

    name: str
    n_balls: int
    ball_diameter_mm: float
    pitch_diameter_mm: float
    outer_diameter_mm: float
    inner_diameter_mm: float
    contact_angle_deg: float = 0.0
    ball_mass_kg: float | None = None  # None: solid steel sphere of the ball diameter
    groove_ratio_outer: float = 0.53  # f_o = outer groove radius / D_r
    groove_ratio_inner: float = 0.52  # f_i = inner groove radius / D_r

    def __post_init__(self):
        if self.ball_mass_kg is None:
            r = self.ball_diameter_mm * 1e-3 / 2
            object.__setattr__(self, "ball_mass_kg", STEEL_DENSITY_KG_M3 * 4 / 3 * math.pi * r**3)

    # --- geometry -------------------------------------------------------------------------------
    @property
    def gamma(self) -> float:
        """gamma = D_r cos(alpha) / d_m."""
        return self.ball_diameter_mm * math.cos(math.radians(self.contact_angle_deg)) / self.pitch_diameter_mm

    @property
    def outer_raceway_radius_mm(self) -> float:
        """Radius of the outer raceway bottom, (d_m + D_r)/2."""
        return (self.pitch_diameter_mm + self.ball_diameter_mm) / 2

    @property
    def inner_raceway_radius_mm(self) -> float:
        """Radius of the inner raceway bottom, (d_m - D_r)/2."""
        return (self.pitch_diameter_mm - self.ball_diameter_mm) / 2

    @property
    def outer_section_mm(self) -> float:
        """Outer ring thickness under the raceway, (D_o - d_m - D_r)/2."""
        return (self.outer_diameter_mm - self.pitch_diameter_mm - self.ball_diameter_mm) / 2

    @property
    def inner_section_mm(self) -> float:
        """Inner ring thickness under the raceway, (d_m - D_r - D_i)/2."""
        return (self.pitch_diameter_mm - self.ball_diameter_mm - self.inner_diameter_mm) / 2

    def curvature_sum_inner(self) -> float:
        """Curvature sum of the ball/inner-race contact in 1/mm (Harris): (1/D_r)(4 - 1/f_i + 2 gamma/(1 - gamma))."""
        g = self.gamma
        return (4 - 1 / self.groove_ratio_inner + 2 * g / (1 - g)) / self.ball_diameter_mm

    def curvature_sum_outer(self) -> float:
        """Curvature sum of the ball/outer-race contact in 1/mm.

        Eq. (5) is garbled as printed; this is the standard form (Harris, Rolling Bearing Analysis,
        Eq. 2.27 with the outer race's curvatures): (1/D_r)(4 - 1/f_o - 2 gamma/(1 + gamma)).
        For the paper's 6205 with f_o = 0.53 it gives the paper's 0.224.
        """
        g = self.gamma
        return (4 - 1 / self.groove_ratio_outer - 2 * g / (1 + g)) / self.ball_diameter_mm

    def hertz_constant(self, delta_star: float) -> float:
        """K_p = 2.15e5 sum_rho^-1/2 delta*^-3/2 in N/mm^1.5 (Section 4)."""
        return 2.15e5 * self.curvature_sum_outer() ** -0.5 * delta_star**-1.5

    def hertz_deformation_mm(self, load_n: float, delta_star: float, race: str = "outer") -> float:
        """Eq. (4): delta_o = 2.79e-4 delta* F^(2/3) sum_rho^(1/3), mm for F in N.

        The paper prints 2.79x10^5; Harris's constant for mm and N is 2.79x10^-4.  ``race = "inner"``
        uses the inner contact's curvature sum (beyond the paper, for inner-race and ball defects).
        """
        rho = self.curvature_sum_outer() if race == "outer" else self.curvature_sum_inner()
        return 2.79e-4 * delta_star * max(load_n, 0.0) ** (2 / 3) * rho ** (1 / 3)

    # --- kinematics -----------------------------------------------------------------------------
    def cage_ratio(self, kinematics: str = "standard") -> float:
        """omega_c / omega.

        ``standard``: (1 - gamma)/2.  ``paper``: Eq. (20), (1 - R_r/R_o)/2 with R_o = D_o/2.
        """
        if kinematics == "standard":
            return (1 - self.gamma) / 2
        if kinematics == "paper":
            return (1 - self.ball_diameter_mm / self.outer_diameter_mm) / 2
        raise ValueError(f"unknown kinematics {kinematics!r}")

    def spin_ratio(self) -> float:
        """Ball spin speed relative to the cage over shaft speed: BSF / f_r = d_m/(2 D_r) (1 - gamma^2)."""
        g = self.gamma
        return self.pitch_diameter_mm / (2 * self.ball_diameter_mm) * (1 - g * g)

    def fault_frequencies(self, shaft_hz: float, kinematics: str = "standard") -> dict[str, float]:
        """FTF, BPFO, BPFI and BSF in Hz for a shaft (inner ring) frequency in Hz, outer ring fixed.

        With ``paper`` kinematics the cage frequency comes from Eq. (20) and BPFO/BPFI follow from it
        (N f_c and N (f_r - f_c)); the ball spin frequency has no paper counterpart and is standard.
        """
        ftf = self.cage_ratio(kinematics) * shaft_hz
        bsf = self.spin_ratio() * shaft_hz
        return {
            "ftf_hz": ftf,
            "bpfo_hz": self.n_balls * ftf,
            "bpfi_hz": self.n_balls * (shaft_hz - ftf),
            "bsf_hz": bsf,
        }

    def to_dict(self) -> dict:
        return asdict(self)


PRESETS: dict[str, Bearing] = {
    # Zhang et al. 2024, Table 1 and Section 4 (ball mass 2 g as printed).
    "paper-6205": Bearing("paper-6205", n_balls=9, ball_diameter_mm=7.9, pitch_diameter_mm=38.5,
                          outer_diameter_mm=52.0, inner_diameter_mm=25.0, ball_mass_kg=0.002),
    # CWRU drive-end bearing, SKF 6205-2RS JEM (CWRU bearing data center).
    "cwru-6205-2rs": Bearing("cwru-6205-2rs", n_balls=9, ball_diameter_mm=7.94, pitch_diameter_mm=39.04,
                             outer_diameter_mm=52.0, inner_diameter_mm=25.0),
    # CWRU fan-end bearing, SKF 6203-2RS JEM.
    "cwru-6203-2rs": Bearing("cwru-6203-2rs", n_balls=8, ball_diameter_mm=6.746, pitch_diameter_mm=28.5,
                             outer_diameter_mm=40.0, inner_diameter_mm=17.0),
}


KINEMATIC_GEOMETRY = ("n_balls", "ball_diameter_mm", "pitch_diameter_mm", "contact_angle_deg")
"""The dimensions the kinematic fault frequencies depend on."""


def describe(preset: str | None, geometry: dict | Bearing | None = None) -> str:
    """How a message names a bearing: the preset's name where ``geometry`` (a Bearing, or a dict of
    :data:`KINEMATIC_GEOMETRY`) is the preset's own or not given, else its dimensions (a bearing defined by
    its dimensions keeps the name of the preset its keys modify, which would be a wrong name)."""
    def value(name):
        return getattr(geometry, name) if isinstance(geometry, Bearing) else geometry.get(name)

    base = PRESETS.get(str(preset))
    if geometry is None or (base is not None and all(
            value(g) is not None and math.isclose(float(value(g)), float(getattr(base, g)), rel_tol=1e-9, abs_tol=1e-12)
            for g in KINEMATIC_GEOMETRY)):
        return str(preset)
    return (f"{int(value('n_balls'))} balls of {float(value('ball_diameter_mm')):g} mm on a "
            f"{float(value('pitch_diameter_mm')):g} mm pitch circle, contact angle {float(value('contact_angle_deg')):g} deg")


OWN_GEOMETRY = ("n_balls", "ball_diameter_mm", "pitch_diameter_mm", "bore_diameter_mm", "outer_diameter_mm",
                "contact_angle_deg")
"""The ``[bearing]`` keys that give a bearing by its dimensions (a table that sets one and names no preset
is a bearing of its own: :func:`own_bearing`)."""

DEFAULT_PRESET = "paper-6205"
"""The preset of a config that names none (the registry's default of ``bearing.preset``)."""


def own_bearing(keys, where: str = "") -> str | None:
    """Check a ``[bearing]`` table as written (``{name: value}``, without the ``bearing.`` prefix; None is
    unset) and say what is derived.

    A table that names ``preset`` modifies that preset, and one that gives no dimension is the default
    preset: both are taken as they are (None).  A table that gives dimensions and no preset is a bearing of
    its own: it must give what the kinematics need (``n_balls``, ``ball_diameter_mm``, ``pitch_diameter_mm``
    or the bore and outside diameters it is derived from, and the outside diameter or the bore beside the
    pitch diameter), else a ConfigError names the missing key; nothing is taken from a preset.  Returns one
    line saying what was derived (the pitch diameter (D_i + D_o)/2 or the outside diameter 2 d_m - D_i), or
    None where nothing was (a bore left out is 2 d_m - D_o unsaid: only the inner ring's depth check reads it)."""
    given = {k: v for k, v in dict(keys).items() if v is not None}
    if given.get("preset") is not None or not any(k in given for k in OWN_GEOMETRY):
        return None

    def missing(key: str, what: str) -> ConfigError:
        return ConfigError(f"{where + ': ' if where else ''}bearing.{key} missing: a bearing given by its dimensions (no bearing.preset) "
                           f"needs {what}; nothing is taken from a preset (or name the preset these dimensions "
                           "modify with bearing.preset)")

    for key in ("n_balls", "ball_diameter_mm"):
        if key not in given:
            raise missing(key, f"its {'number of balls' if key == 'n_balls' else 'ball diameter'}")
    pitch, bore, outer = (given.get(k) for k in ("pitch_diameter_mm", "bore_diameter_mm", "outer_diameter_mm"))
    if pitch is None:
        if bore is None or outer is None:
            raise missing("pitch_diameter_mm", "its pitch (ball-centre) diameter, or bearing.bore_diameter_mm and "
                          "bearing.outer_diameter_mm to derive it as (bore + outside diameter) / 2")
        return (f"{where + ': ' if where else ''}pitch diameter {(bore + outer) / 2:g} mm, derived as (bore {bore:g} + outside diameter "
                f"{outer:g}) / 2 (give bearing.pitch_diameter_mm where the data sheet has it)")
    if outer is None:
        if bore is None:
            raise missing("outer_diameter_mm", "its outside diameter (or its bore, bearing.bore_diameter_mm, "
                          "to derive it as 2 x pitch diameter - bore)")
        return f"{where + ': ' if where else ''}outside diameter {2 * pitch - bore:g} mm, derived as 2 x pitch diameter {pitch:g} - bore {bore:g}"
    return None  # a bore left out is 2 d_m - D_o (resolve_bearing): only the inner ring's depth check reads it


def resolve_bearing(cfg) -> Bearing:
    """The Bearing of a typed config (:class:`generator.config.Config`): the preset of its ``[bearing]``
    section with any dimension it sets applied.

    Ring dimensions it leaves out are derived from those it gives, not taken from the preset (the pitch
    diameter (D_i + D_o)/2 of a bore and an outside diameter; the outside diameter 2 d_m - D_i of a pitch
    diameter and a bore).  The bore, which only the inner ring's depth check reads, is derived as 2 d_m - D_o
    only for the default preset (a bearing of its own, :func:`own_bearing`): a named preset modified keeps
    the preset's bore, as before the bore had a key."""
    keys = cfg.bearing
    base = PRESETS[keys.preset]
    overrides = {}
    for field in ("n_balls", "ball_diameter_mm", "pitch_diameter_mm", "outer_diameter_mm",
                  "contact_angle_deg", "ball_mass_kg"):
        value = getattr(keys, field)
        if value is not None:
            overrides[field] = value
    bore = keys.bore_diameter_mm
    if bore is not None:
        overrides["inner_diameter_mm"] = bore
        if keys.pitch_diameter_mm is None and keys.outer_diameter_mm is not None:
            overrides["pitch_diameter_mm"] = (bore + keys.outer_diameter_mm) / 2
        elif keys.pitch_diameter_mm is not None and keys.outer_diameter_mm is None:
            overrides["outer_diameter_mm"] = 2 * keys.pitch_diameter_mm - bore
    elif (keys.preset == DEFAULT_PRESET and keys.pitch_diameter_mm is not None
          and keys.outer_diameter_mm is not None):
        overrides["inner_diameter_mm"] = 2 * keys.pitch_diameter_mm - keys.outer_diameter_mm
    if "ball_diameter_mm" in overrides and "ball_mass_kg" not in overrides:
        overrides["ball_mass_kg"] = None  # recompute from the new diameter
    bearing = replace(base, **overrides) if overrides else base
    if bearing.ball_diameter_mm >= bearing.pitch_diameter_mm:
        raise ConfigError(
            f"bearing.ball_diameter_mm: {bearing.ball_diameter_mm:g} mm balls do not fit a "
            f"{bearing.pitch_diameter_mm:g} mm pitch diameter"
        )
    if bearing.outer_diameter_mm <= bearing.pitch_diameter_mm + bearing.ball_diameter_mm:
        raise ConfigError(
            f"bearing.outer_diameter_mm: {bearing.outer_diameter_mm:g} mm is inside the outer raceway "
            f"({bearing.pitch_diameter_mm + bearing.ball_diameter_mm:g} mm)"
        )
    # balls must not overlap on the pitch circle
    if bearing.n_balls * bearing.ball_diameter_mm >= math.pi * bearing.pitch_diameter_mm:
        raise ConfigError(f"bearing.n_balls: {bearing.n_balls} balls of {bearing.ball_diameter_mm:g} mm "
                          f"do not fit on a {bearing.pitch_diameter_mm:g} mm pitch circle")
    if bearing.inner_diameter_mm <= 0 or bearing.inner_section_mm <= 0:
        if bore is None:
            raise ConfigError(
                f"bearing.pitch_diameter_mm: a {bearing.pitch_diameter_mm:g} mm pitch diameter and a "
                f"{bearing.outer_diameter_mm:g} mm outside diameter leave a {bearing.inner_diameter_mm:g} mm bore "
                "(2 x pitch diameter - outside diameter): check both, or give bearing.bore_diameter_mm")
        raise ConfigError(
            f"bearing.bore_diameter_mm: a {bearing.inner_diameter_mm:g} mm bore does not fit inside the inner raceway "
            f"({bearing.pitch_diameter_mm - bearing.ball_diameter_mm:g} mm)")
    return bearing
