"""The paper's defect excitation: displacement H (Eqs. 1-8), radial velocity (9), impact force (10-18).

All lengths in metres, angles in radians, forces in newtons.  These scalar functions build the kernels'
constants.  The pit profile :func:`defect_profile` is the one implementation of H: compiled with numba and
inlined into both kernels (:mod:`generator.physics.paper` for the paper's outer-race pit,
:mod:`generator.physics.general` for every pit), and callable from Python like the others.

Interpretations where the paper is ambiguous (each tested in ``tests/test_excitation.py``):

* theta_i (Eqs. 2-3) is the angle the ball has travelled past the defect's leading edge ("fault origin
  position").  Eq. (8) covers the descent, 0 <= theta_i <= phi, where phi is the half-angle of Eq. (11);
  the climb-out against the trailing edge, phi <= theta_i <= 2 phi, is its mirror image, so the ball
  leaves the pit where it entered it: H(theta) = H_8(min(theta, 2 phi - theta)) for 0 <= theta <= 2 phi.
* R_o in Eqs. (2)-(18) is, as the paper defines it, the distance from the bearing centre to the outer
  raceway, (d_m + D_r)/2.  (Eq. 20's R_o is D_o/2, see :meth:`generator.bearing.Bearing.cage_ratio`.)
* F_y in Eq. (4) is the bearing's radial load, as the paper says (not the heaviest ball load).
* The impact force F_s (Eq. 18, a constant for a given speed and defect) acts while the ball climbs out
  against the trailing edge ("the defect's ending position", Section 4), along the line from that edge
  to the ball's centre, i.e. at the angle eta of Eq. (12) to the ball's radial line.
"""

from __future__ import annotations

import math

from ._jit import njit


def defect_half_angle(size_m: float, race_radius_m: float) -> float:
    """Eq. (11): phi = arcsin(L / 2 R_o), the half-angle the defect subtends at the bearing centre."""
    return math.asin(min(size_m / (2 * race_radius_m), 1.0))


def h1_outer(theta: float, ball_radius_m: float, race_radius_m: float) -> float:
    """Eq. (3): the drop of the ball centre theta past the leading edge (rigid bodies).

    The square root's argument is clipped at 0 so that a defect wider than the ball stays finite (the
    config rejects those; the clip only guards the mirror branch numerically).
    """
    chord = race_radius_m * math.sin(theta)
    return (ball_radius_m - math.sqrt(max(ball_radius_m**2 - chord**2, 0.0))
            - race_radius_m * (1 - math.cos(theta)))


def displacement_excitation(theta: float, half_angle: float, ball_radius_m: float, race_radius_m: float,
                            delta_o_m: float) -> float:
    """Eqs. (7)-(8) with the mirrored climb-out: H as a function of the angle past the leading edge.

    ``delta_o_m`` = 0 gives the rigid "existing model" (h_2 = 0).  Outside 0 <= theta <= 2 phi, H = 0.
    The outer-race case of :func:`defect_profile` (the pit in the race, concave, no depth limit).
    """
    return defect_profile(theta, half_angle, race_radius_m, ball_radius_m, race_radius_m, 1.0, delta_o_m, math.inf)


def radial_velocity(theta: float, ball_radius_m: float, race_radius_m: float, delta_o_m: float,
                    cage_rad_s: float) -> float:
    """Eq. (9): v_r = dH/dt during the descent (0 <= theta <= phi), with dtheta/dt = omega_c."""
    ro, rr = race_radius_m, ball_radius_m
    return cage_rad_s * (ro**2 * math.sin(2 * theta) / (2 * math.sqrt(rr**2 - ro**2 * math.sin(theta) ** 2))
                         - ro * math.sin(theta) + delta_o_m * math.sin(theta) / math.cos(theta) ** 2)


def impact_angle(size_m: float, ball_radius_m: float, race_radius_m: float, delta_o_m: float) -> float:
    """Eq. (12): eta, the angle between the impact force and the ball's radial line."""
    phi = defect_half_angle(size_m, race_radius_m)
    return math.asin(min((size_m / 2 + delta_o_m * math.sin(phi)) / ball_radius_m, 1.0))


def impact_force(ball_mass_kg: float, cage_rad_s: float, size_m: float, ball_radius_m: float,
                 race_radius_m: float, delta_o_m: float) -> float:
    """Eq. (18): F_s = m_b w_c^2 R_r R_o / sqrt(R_r^2 - ((d_o + R_o) L / 2 R_o)^2) * [...].

    Eq. (18) is Eq. (15) evaluated at the impact (Eqs. 16-17: sin theta_i = L / 2 R_o) with
    Delta t = 2 phi / omega_c (Eq. 14) and phi ~ L / 2 R_o (Eq. 11).
    """
    ro, rr, half = race_radius_m, ball_radius_m, size_m / 2
    denom = math.sqrt(max(rr**2 - ((delta_o_m + ro) * half / ro) ** 2, 1e-30))
    bracket = 0.5 * (math.sqrt((ro**2 - half**2) / (rr**2 - half**2)) - 1) + ro * delta_o_m / (ro**2 - half**2)
    return ball_mass_kg * cage_rad_s**2 * rr * ro / denom * bracket


def impact_force_eq15(ball_mass_kg: float, cage_rad_s: float, size_m: float, ball_radius_m: float,
                      race_radius_m: float, delta_o_m: float) -> float:
    """Eq. (15) evaluated at the impact angle of Eq. (16): F_s = m_b v_r / (Delta t cos eta).

    Used to check Eq. (18) (they agree to the small-angle approximation of Eq. 11).
    """
    ro, rr = race_radius_m, ball_radius_m
    theta = math.asin(size_m / (2 * ro))
    v_r = radial_velocity(theta, rr, ro, delta_o_m, cage_rad_s)
    dt = 2 * (size_m / (2 * ro)) / cage_rad_s
    cos_eta = math.sqrt(rr**2 - ((delta_o_m + ro) * size_m / (2 * ro)) ** 2) / rr
    return ball_mass_kg * v_r / (dt * cos_eta)


# --- beyond the paper: inner-race and ball defects -------------------------------------------------
#
# The paper's Eq. (3) is the ball's drop onto the leading edge of a pit in a concave race:
# h = [R_r - sqrt(R_r^2 - c^2)] - [R_o - sqrt(R_o^2 - c^2)] with c = R_o sin(theta) half the chord the
# ball spans.  The same contact geometry gives the other defects (cf. Sawalhi & Randall, MSSP 22 (2008)
# 1924-1951, and Niu et al., MSSP 138 (2020) 106553, who model the pit as a loss of contact of this depth):
#
# * inner race: the race is convex, so its sag adds to the ball's: h = sag(R_r) + sag(R_i), with
#   c = R_i sin(theta), theta the angle past the pit's leading edge seen from the bearing centre, and the
#   pit turning with the shaft;
# * ball: the pit is on the ball and turns with its spin; it meets the outer race (concave, sign -) and
#   the inner race (convex, sign +) once each per spin revolution, c = R_r sin(psi) with psi the spin
#   angle past the pit's leading edge.
#
# sigma = +1 for a concave race (outer), -1 for a convex one (inner).  Every drop is limited by the pit's
# depth (the ball cannot fall deeper than the pit's floor).


def sag(radius: float, c: float) -> float:
    """Sagitta of a circle of ``radius`` over a half-chord ``c``."""
    return radius - math.sqrt(max(radius * radius - c * c, 0.0))


def pit_drop(c: float, ball_radius_m: float, race_radius_m: float, sigma: float) -> float:
    """Drop of the ball centre over a half-chord ``c`` of a pit: sag(R_r) - sigma sag(R_race)."""
    return sag(ball_radius_m, c) - sigma * sag(race_radius_m, c)


@njit(inline="always", cache=True, error_model="numpy")
def defect_profile(angle, half_angle, body_radius_m, ball_radius_m, race_radius_m, sigma, delta_m, depth_m):
    """H for a ball ``angle`` past a pit's leading edge (mirrored climb-out, depth-limited): pit_drop over the
    half-chord body_radius sin(t), t = min(angle, 2 phi - angle), plus delta / cos(t); 0 outside the pit.

    ``body_radius_m`` is the radius of the body carrying the pit (the race for race defects, the ball
    for a ball defect).  For an outer-race pit (body = race, sigma = +1) this is Eq. (8) with the mirrored
    climb-out.  The one implementation of the profile: both kernels inline it (numba), Python calls it.
    """
    if angle < 0.0 or angle > 2.0 * half_angle:
        return 0.0
    t = angle if angle <= half_angle else 2.0 * half_angle - angle
    cc = body_radius_m * math.sin(t)
    a = ball_radius_m * ball_radius_m - cc * cc
    b = race_radius_m * race_radius_m - cc * cc
    h = (ball_radius_m - math.sqrt(a if a > 0.0 else 0.0)) - sigma * (race_radius_m - math.sqrt(b if b > 0.0 else 0.0))
    h += delta_m / math.cos(t)
    return h if h < depth_m else depth_m


def impact_force_impulse(ball_mass_kg: float, rate_rad_s: float, half_angle: float, body_radius_m: float,
                         ball_radius_m: float, race_radius_m: float, sigma: float, delta_m: float,
                         size_m: float) -> float:
    """The impulse theorem of Eqs. (10)-(15) for any pit: F_s = m_b v_r / (Delta t cos eta).

    v_r is the rate of change of the (rigid plus deformation) drop as the ball reaches the far edge
    (angle -> phi), Delta t = 2 phi / rate the time over the pit, and eta (Eq. 12) the angle of the
    edge's normal to the radial line.  For an outer-race pit this is Eq. (15).
    """
    t = half_angle
    c = body_radius_m * math.sin(t)
    dc = body_radius_m * math.cos(t)
    dh = (c / math.sqrt(ball_radius_m**2 - c * c) - sigma * c / math.sqrt(race_radius_m**2 - c * c)) * dc
    dh += delta_m * math.sin(t) / math.cos(t) ** 2
    v_r = abs(rate_rad_s) * dh
    dt = 2 * half_angle / abs(rate_rad_s)
    cos_eta = math.sqrt(max(ball_radius_m**2 - (size_m / 2 + delta_m * math.sin(half_angle)) ** 2, 1e-30)) / ball_radius_m
    return ball_mass_kg * v_r / (dt * cos_eta)
