"""Fixed-step RK4 integration of the 2-DOF bearing model, Eqs. (21)-(26), compiled with numba.

The kernel knows nothing of configs or files: arrays and scalars in, arrays out.  SI units throughout.

Equations of motion (Eq. 21, written with the contact forces on the left as reactions on the mass m)::

    m x'' + C_b x' + sum_j [N_j sin(phi_j) + F_j cos(phi_j) + Fs_j sin(phi_j + eta)] = F_x
    m y'' + C_b y' + sum_j [N_j cos(phi_j) - F_j sin(phi_j) + Fs_j cos(phi_j + eta)] = F_y + m g

with N_j = K_p max(delta_j, 0)^n (Eq. 25), F_j = mu N_j (Eq. 26), delta_j = x sin(phi_j) + y cos(phi_j)
- C_r - H_j (Eq. 24) and phi_j = 2 pi (j-1)/N + omega_c t + theta_0 (Eq. 23), measured from +y, the
direction of the radial load.  Interpretations: Eq. (21) as printed puts the contact sums on the force
side with a + sign, which would make the Hertz contacts push the ring outwards (unstable); they are
reactions, so they oppose the displacement.  The impact force's angle phi_j + theta_ij - 2 phi and its
sign flip between the x and y rows are replaced by the physical direction: from the trailing edge
through the ball centre, at eta (Eq. 12) to the ball's radial line, acting like a contact reaction.

Speed
-----
The result is bitwise that of the plain RK4 that evaluates every ball with its H_j and impact force at
every stage (the "full" step below is exactly that).  What makes it fast:

* One compiled loop.  Every helper is inlined (``inline="always"``; a separately compiled numba
  function called per ball costs a call with its array arguments), and the RK4 stage sequence is
  one function, given the fast or the full acceleration as a compile-time function argument (the
  rare full step is compiled as a function of its own).  No
  ``fmod``, ``sin`` or ``cos`` call is left in the per-step code (calls make the compiler spill
  registers around them), and ``error_model="numpy"`` drops the division-by-zero checks.
* Time tables.  The ball angles only depend on time.  For a block of ``_BLOCK`` steps the cage's
  sin/cos at every half-step is found by rotating it by a fixed increment (resynchronised with exact
  sin/cos every ``_RESYNC`` half-steps), then every ball's sin/cos and force directions by its fixed
  pitch offset, in loops that do not depend on the state and that the compiler vectorises; RK4's
  stages at t, t + dt/2 (twice) and t + dt read them.  Done per step inside the state loop, this work
  took as long as the contact forces themselves.
* Defect window.  H_j and the impact force are zero unless a ball lies in the defect (0 <= theta <= 2
  phi past its leading edge), under 2% of the time for the paper's defect.  A floor-based estimate of
  the cage angle modulo the ball pitch (vectorised, no ``%``) tells, with a margin far above its
  rounding error, at which half-steps some ball may be in the window; only there are the exact
  ``%``-based angles, H_j and F_s computed, and only a step touching such a half-step (or a contact
  exponent other than 1.5, which needs ``pow``) takes the full step.  The fast step leaves out the
  exact zeros: ``- H_j`` with H_j = 0 and a sum that starts from F_s = 0 give the same bits.

IEEE semantics are kept: no ``fastmath``, so no reassociation and no fused multiply-adds, the same
operations in the same order as the plain loop, and results that do not depend on the machine.
(Skipping the balls that cannot touch was tried as well: with the default zero clearance about half
of the nine balls are loaded, and screening them cost as much as it saved.)
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_RUNAWAY = 2

_RESYNC = 1024  # exact sin/cos of the cage angle every this many half-steps
_BLOCK = 32  # steps per block of time tables (each table is n_balls x (2 _BLOCK + 1) floats)
_WINDOW_MARGIN = 1e-6  # rad added around the defect window (the angle estimate errs by < 1e-9 rad)


@njit(inline="always")
def outer_excitation(theta, half_angle, ball_radius, race_radius, delta_o, f_impact):
    """H (Eqs. 7-8, mirrored climb-out) and the impact force magnitude for one ball ``theta`` past an
    outer-race defect's leading edge (0 <= theta < 2 pi).  Returns (H, Fs).  See
    :mod:`generator.physics.excitation` for the scalar originals."""
    width = 2.0 * half_angle
    if theta > width:
        return 0.0, 0.0
    t = theta if theta <= half_angle else width - theta
    chord = race_radius * math.sin(t)
    arg = ball_radius * ball_radius - chord * chord
    if arg < 0.0:
        arg = 0.0
    h = ball_radius - math.sqrt(arg) - race_radius * (1.0 - math.cos(t)) + delta_o / math.cos(t)
    fs = f_impact if theta > half_angle else 0.0
    return h, fs


# --- time tables --------------------------------------------------------------------------------

@njit(inline="always")
def _cage_levels(sin0, cos0, hs0, n_levels, cage_angle0, half, step_sin, step_cos, cage_s, cage_c,
                 angle):
    """Cage sin/cos and angle at half-steps hs0 .. hs0 + n_levels - 1 (level 0 given as sin0, cos0)."""
    s = sin0
    c = cos0
    cage_s[0] = s
    cage_c[0] = c
    angle[0] = cage_angle0 if hs0 == 0 else cage_angle0 + hs0 * half
    for k in range(1, n_levels):
        hs = hs0 + k
        angle[k] = cage_angle0 + hs * half
        if hs % _RESYNC == 0:
            s = math.sin(angle[k])
            c = math.cos(angle[k])
        else:
            s, c = s * step_cos + c * step_sin, c * step_cos - s * step_sin
        cage_s[k] = s
        cage_c[k] = c


@njit(inline="always")
def _ball_levels(n, n_levels, rot_sin, rot_cos, mu, cage_s, cage_c, tab):
    """Ball j at level k: sin phi_j, cos phi_j and the friction-weighted directions of N_j + F_j
    (Eq. 21), sin + mu cos and cos - mu sin, into ``tab = (S, C, GX, GY)``, each indexed [j, k]."""
    tab_s, tab_c, tab_gx, tab_gy = tab
    for j in range(n):
        rs = rot_sin[j]
        rc = rot_cos[j]
        row_s = tab_s[j]
        row_c = tab_c[j]
        row_gx = tab_gx[j]
        row_gy = tab_gy[j]
        for k in range(n_levels):
            s = cage_s[k] * rc + cage_c[k] * rs
            c = cage_c[k] * rc - cage_s[k] * rs
            row_s[k] = s
            row_c[k] = c
            row_gx[k] = s + mu * c
            row_gy[k] = c - mu * s


@njit(inline="always")
def _defect_levels(n, n_levels, angle, lead, pitch, window_lo, window_hi, half_angle, ball_radius,
                   race_radius, delta_o, f_impact, cos_eta, sin_eta, tab, active, h, fs_xy, dirty):
    """``active[k]``: some ball may be in the defect window at level k.  There H_j (``h[j, k]``) and the
    summed impact force (``fs_xy[:, k]``) are computed exactly; elsewhere they are zero (``dirty[k]``
    remembers which columns hold values from an earlier block)."""
    inv_pitch = 1.0 / pitch
    for k in range(n_levels):
        # (angle - lead) mod pitch, estimated: some ball is in the window iff it lies in [0, 2 phi]
        q = (angle[k] - lead) * inv_pitch
        u = (q - math.floor(q)) * pitch
        active[k] = not (window_lo < u < window_hi)
    tab_s, tab_c = tab[0], tab[1]
    two_pi = 2.0 * math.pi
    for k in range(n_levels):
        if active[k]:
            fsx = 0.0
            fsy = 0.0
            base = (angle[k] - lead) % two_pi
            for j in range(n):
                theta = base + j * pitch
                if theta >= two_pi:
                    theta -= two_pi
                hj, fs = outer_excitation(theta, half_angle, ball_radius, race_radius, delta_o, f_impact)
                h[j, k] = hj
                if fs != 0.0:
                    # direction phi_j + eta: sin(a+e) = s cos e + c sin e, cos(a+e) = c cos e - s sin e
                    s = tab_s[j, k]
                    c = tab_c[j, k]
                    fsx += fs * (s * cos_eta + c * sin_eta)
                    fsy += fs * (c * cos_eta - s * sin_eta)
            fs_xy[0, k] = fsx
            fs_xy[1, k] = fsy
            dirty[k] = True
        elif dirty[k]:
            for j in range(n):
                h[j, k] = 0.0
            fs_xy[0, k] = 0.0
            fs_xy[1, k] = 0.0
            dirty[k] = False


# --- accelerations ------------------------------------------------------------------------------

@njit(inline="always")
def _accel_fast(x, y, vx, vy, level, p):
    """Acceleration at table level ``k`` with H = 0, no impact force and the n = 1.5 Hertz law."""
    tab, k = level
    tab_s, tab_c, tab_gx, tab_gy = tab
    k_hertz, exponent, clearance, inv_m, damping, fx, fy = p
    sum_x = 0.0
    sum_y = 0.0
    for j in range(tab_s.shape[0]):
        d = x * tab_s[j, k] + y * tab_c[j, k] - clearance
        if d > 0.0:
            q = k_hertz * d * math.sqrt(d)
            sum_x += q * tab_gx[j, k]
            sum_y += q * tab_gy[j, k]
    return (fx - damping * vx - sum_x) * inv_m, (fy - damping * vy - sum_y) * inv_m


@njit(inline="always")
def _accel_full(x, y, vx, vy, level, p):
    """Acceleration at table level ``k``, H and impact force included, any Hertz exponent."""
    tab, h, fs_xy, k = level
    tab_s, tab_c, tab_gx, tab_gy = tab
    k_hertz, exponent, clearance, inv_m, damping, fx, fy = p
    sum_x = fs_xy[0, k]
    sum_y = fs_xy[1, k]
    for j in range(tab_s.shape[0]):
        d = x * tab_s[j, k] + y * tab_c[j, k] - clearance - h[j, k]
        if d > 0.0:
            if exponent == 1.5:
                q = k_hertz * d * math.sqrt(d)
            else:
                q = k_hertz * d**exponent
            sum_x += q * tab_gx[j, k]
            sum_y += q * tab_gy[j, k]
    return (fx - damping * vx - sum_x) * inv_m, (fy - damping * vy - sum_y) * inv_m


@njit(inline="always")
def _rk4(accel, level_a, level_b, level_c, x, y, vx, vy, dt, p):
    """One classical RK4 step with ``accel(x, y, vx, vy, level, p)`` on the levels t, t + dt/2, t + dt.

    Returns (x, y, vx, vy) at t + dt and the acceleration at t.
    """
    hd = 0.5 * dt
    d6 = dt / 6.0
    a1x, a1y = accel(x, y, vx, vy, level_a, p)
    x2 = x + hd * vx
    y2 = y + hd * vy
    vx2 = vx + hd * a1x
    vy2 = vy + hd * a1y
    a2x, a2y = accel(x2, y2, vx2, vy2, level_b, p)
    x3 = x + hd * vx2
    y3 = y + hd * vy2
    vx3 = vx + hd * a2x
    vy3 = vy + hd * a2y
    a3x, a3y = accel(x3, y3, vx3, vy3, level_b, p)
    x4 = x + dt * vx3
    y4 = y + dt * vy3
    vx4 = vx + dt * a3x
    vy4 = vy + dt * a3y
    a4x, a4y = accel(x4, y4, vx4, vy4, level_c, p)
    xn = x + d6 * (vx + 2.0 * vx2 + 2.0 * vx3 + vx4)
    yn = y + d6 * (vy + 2.0 * vy2 + 2.0 * vy3 + vy4)
    vxn = vx + d6 * (a1x + 2.0 * a2x + 2.0 * a3x + a4x)
    vyn = vy + d6 * (a1y + 2.0 * a2y + 2.0 * a3y + a4y)
    return xn, yn, vxn, vyn, a1x, a1y


@njit(cache=True)
def _full_step(tab, h, fs_xy, k, x, y, vx, vy, dt, p):
    """The full step (all balls, H, impact, any exponent), compiled apart: inlining a second RK4 into
    the loop made the compiler's code for the fast step markedly slower."""
    return _rk4(_accel_full, (tab, h, fs_xy, k), (tab, h, fs_xy, k + 1), (tab, h, fs_xy, k + 2),
                x, y, vx, vy, dt, p)


# --- the integrator -----------------------------------------------------------------------------

@njit(cache=True, error_model="numpy")
def integrate(state0, n_steps, dt, mass, damping, k_hertz, exponent, clearance, mu, fx, fy,
              n_balls, cage_angle0, cage_rate, has_defect, defect_centre, half_angle, ball_radius,
              race_radius, delta_o, f_impact, eta, runaway_m, out):
    """RK4 from ``state0`` = [x, y, vx, vy] for ``n_steps`` steps of ``dt``.

    ``fy`` includes the weight.  Writes ``out[i] = (x, y, ax, ay)`` at t_i = i dt for i < n_steps.
    Returns (status, steps_done): status 0 ok, 1 non-finite state, 2 displacement beyond ``runaway_m``.
    The result equals a plain all-balls RK4; see the module docstring for how the work is organised.
    """
    n = n_balls
    p = (k_hertz, exponent, clearance, 1.0 / mass, damping, fx, fy)
    sqrt_law = exponent == 1.5
    pitch = 2.0 * math.pi / n
    rot_sin = np.empty(n)
    rot_cos = np.empty(n)
    for j in range(n):
        a = 2.0 * math.pi * j / n
        rot_sin[j] = math.sin(a)
        rot_cos[j] = math.cos(a)
    half = 0.5 * dt * cage_rate
    step_cos = math.cos(half)
    step_sin = math.sin(half)
    lead = defect_centre - half_angle
    cos_eta = math.cos(eta)
    sin_eta = math.sin(eta)
    window_lo = 2.0 * half_angle + _WINDOW_MARGIN
    window_hi = pitch - _WINDOW_MARGIN
    r2_max = runaway_m * runaway_m

    n_levels = 2 * _BLOCK + 1
    cage_s = np.empty(n_levels)
    cage_c = np.empty(n_levels)
    angle = np.empty(n_levels)
    tab = (np.empty((n, n_levels)), np.empty((n, n_levels)), np.empty((n, n_levels)),
           np.empty((n, n_levels)))
    active = np.zeros(n_levels, dtype=np.bool_)
    h = np.zeros((n, n_levels))
    fs_xy = np.zeros((2, n_levels))
    dirty = np.zeros(n_levels, dtype=np.bool_)

    x, y, vx, vy = state0[0], state0[1], state0[2], state0[3]
    sin0 = math.sin(cage_angle0)
    cos0 = math.cos(cage_angle0)
    for start in range(0, n_steps, _BLOCK):
        nb = min(_BLOCK, n_steps - start)
        nl = 2 * nb + 1
        _cage_levels(sin0, cos0, 2 * start, nl, cage_angle0, half, step_sin, step_cos, cage_s, cage_c,
                     angle)
        _ball_levels(n, nl, rot_sin, rot_cos, mu, cage_s, cage_c, tab)
        if has_defect:
            _defect_levels(n, nl, angle, lead, pitch, window_lo, window_hi, half_angle, ball_radius,
                           race_radius, delta_o, f_impact, cos_eta, sin_eta, tab, active, h, fs_xy, dirty)
        sin0 = cage_s[nl - 1]
        cos0 = cage_c[nl - 1]
        for kk in range(nb):
            i = start + kk
            k = 2 * kk
            if sqrt_law and not (active[k] or active[k + 1] or active[k + 2]):
                xn, yn, vxn, vyn, ax, ay = _rk4(_accel_fast, (tab, k), (tab, k + 1), (tab, k + 2),
                                                x, y, vx, vy, dt, p)
            else:
                xn, yn, vxn, vyn, ax, ay = _full_step(tab, h, fs_xy, k, x, y, vx, vy, dt, p)
            out[i, 0] = x
            out[i, 1] = y
            out[i, 2] = ax
            out[i, 3] = ay
            x, y, vx, vy = xn, yn, vxn, vyn
            # one branch in the common case: vx - vx is NaN unless vx is finite; NaN/inf x, y fail r2
            if not ((vx - vx) + (vy - vy) == 0.0 and x * x + y * y <= r2_max):
                if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(vx) and math.isfinite(vy)):
                    return STATUS_NONFINITE, i + 1
                if x * x + y * y > r2_max:
                    return STATUS_RUNAWAY, i + 1
    return STATUS_OK, n_steps
