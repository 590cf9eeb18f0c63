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

Speed: the ball angles only depend on time, so sin/cos of every ball angle and the excitation H_j are
computed once per distinct time (t, t + dt/2, t + dt), shared by RK4's four stages, by rotating the
previous values (resynchronised with exact sin/cos every 1024 half-steps); the stages only evaluate
the Hertz contacts.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_RUNAWAY = 2

_RESYNC = 1024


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


@njit(inline="always")
def _ball_geometry(sin0, cos0, rot_sin, rot_cos, mu, cage_angle, defect_lead, half_angle,
                   ball_radius, race_radius, delta_o, f_impact, cos_eta, sin_eta, has_defect,
                   s, c, gx, gy, h):
    """Per-ball sin/cos, friction-weighted force directions and H at one time; returns impact (fx, fy)."""
    n = s.shape[0]
    two_pi = 2.0 * math.pi
    pitch = two_pi / n
    fsx = 0.0
    fsy = 0.0
    base = (cage_angle - defect_lead) % two_pi
    for j in range(n):
        sj = sin0 * rot_cos[j] + cos0 * rot_sin[j]
        cj = cos0 * rot_cos[j] - sin0 * rot_sin[j]
        s[j] = sj
        c[j] = cj
        gx[j] = sj + mu * cj
        gy[j] = cj - mu * sj
        h[j] = 0.0
        if has_defect:
            theta = base + j * pitch
            if theta >= two_pi:
                theta -= two_pi
            hj, fs = outer_excitation(theta, half_angle, ball_radius, race_radius, delta_o, f_impact)
            h[j] = hj
            if fs != 0.0:
                # direction phi_j + eta: sin(a+e) = s cos e + c sin e, cos(a+e) = c cos e - s sin e
                fsx += fs * (sj * cos_eta + cj * sin_eta)
                fsy += fs * (cj * cos_eta - sj * sin_eta)
    return fsx, fsy


@njit(inline="always")
def _accel(x, y, vx, vy, s, c, gx, gy, h, n, k_hertz, exponent, clearance, inv_m, damping, fx, fy,
           fsx, fsy):
    sum_x = fsx
    sum_y = fsy
    off = clearance
    for j in range(n):
        d = x * s[j] + y * c[j] - off - h[j]
        if d > 0.0:
            if exponent == 1.5:
                q = k_hertz * d * math.sqrt(d)
            else:
                q = k_hertz * d**exponent
            sum_x += q * gx[j]
            sum_y += q * gy[j]
    ax = (fx - damping * vx - sum_x) * inv_m
    ay = (fy - damping * vy - sum_y) * inv_m
    return ax, ay


@njit(cache=True)
def integrate(state0, n_steps, dt, mass, damping, k_hertz, exponent, clearance, mu, fx, fy,
              n_balls, cage_angle0, cage_rate, has_defect, defect_centre, half_angle, ball_radius,
              race_radius, delta_o, f_impact, eta, runaway_m, out):
    """RK4 from ``state0`` = [x, y, vx, vy] for ``n_steps`` steps of ``dt``.

    ``fy`` includes the weight.  Writes ``out[i] = (x, y, ax, ay)`` at t_i = i dt for i < n_steps.
    Returns (status, steps_done): status 0 ok, 1 non-finite state, 2 displacement beyond ``runaway_m``.
    """
    inv_m = 1.0 / mass
    n = n_balls
    rot_sin = np.empty(n)
    rot_cos = np.empty(n)
    for j in range(n):
        a = 2.0 * math.pi * j / n
        rot_sin[j] = math.sin(a)
        rot_cos[j] = math.cos(a)
    # three time levels: t (a), t + dt/2 (b), t + dt (c); (c) becomes (a) of the next step
    sa, ca, gxa, gya, ha = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    sb, cb, gxb, gyb, hb = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    sc, cc, gxc, gyc, hc = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    cos_eta = math.cos(eta)
    sin_eta = math.sin(eta)
    lead = defect_centre - half_angle
    half = 0.5 * dt * cage_rate
    step_cos = math.cos(half)
    step_sin = math.sin(half)

    sin0 = math.sin(cage_angle0)
    cos0 = math.cos(cage_angle0)
    fsxa, fsya = _ball_geometry(sin0, cos0, rot_sin, rot_cos, mu, cage_angle0, lead, half_angle,
                                ball_radius, race_radius, delta_o, f_impact, cos_eta, sin_eta,
                                has_defect, sa, ca, gxa, gya, ha)
    x, y, vx, vy = state0[0], state0[1], state0[2], state0[3]
    hd = 0.5 * dt
    d6 = dt / 6.0
    half_steps = 0
    for i in range(n_steps):
        # geometry at t + dt/2 and t + dt by rotation (exact resync every _RESYNC half-steps)
        half_steps += 1
        sin0, cos0 = sin0 * step_cos + cos0 * step_sin, cos0 * step_cos - sin0 * step_sin
        fsxb, fsyb = _ball_geometry(sin0, cos0, rot_sin, rot_cos, mu, cage_angle0 + half_steps * half,
                                    lead, half_angle, ball_radius, race_radius, delta_o, f_impact,
                                    cos_eta, sin_eta, has_defect, sb, cb, gxb, gyb, hb)
        half_steps += 1
        angle = cage_angle0 + half_steps * half
        if half_steps % _RESYNC == 0:
            sin0 = math.sin(angle)
            cos0 = math.cos(angle)
        else:
            sin0, cos0 = sin0 * step_cos + cos0 * step_sin, cos0 * step_cos - sin0 * step_sin
        fsxc, fsyc = _ball_geometry(sin0, cos0, rot_sin, rot_cos, mu, angle, lead, half_angle,
                                    ball_radius, race_radius, delta_o, f_impact, cos_eta, sin_eta,
                                    has_defect, sc, cc, gxc, gyc, hc)

        a1x, a1y = _accel(x, y, vx, vy, sa, ca, gxa, gya, ha, n, k_hertz, exponent, clearance,
                          inv_m, damping, fx, fy, fsxa, fsya)
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = a1x
        out[i, 3] = a1y
        x2 = x + hd * vx
        y2 = y + hd * vy
        vx2 = vx + hd * a1x
        vy2 = vy + hd * a1y
        a2x, a2y = _accel(x2, y2, vx2, vy2, sb, cb, gxb, gyb, hb, n, k_hertz, exponent, clearance,
                          inv_m, damping, fx, fy, fsxb, fsyb)
        x3 = x + hd * vx2
        y3 = y + hd * vy2
        vx3 = vx + hd * a2x
        vy3 = vy + hd * a2y
        a3x, a3y = _accel(x3, y3, vx3, vy3, sb, cb, gxb, gyb, hb, n, k_hertz, exponent, clearance,
                          inv_m, damping, fx, fy, fsxb, fsyb)
        x4 = x + dt * vx3
        y4 = y + dt * vy3
        vx4 = vx + dt * a3x
        vy4 = vy + dt * a3y
        a4x, a4y = _accel(x4, y4, vx4, vy4, sc, cc, gxc, gyc, hc, n, k_hertz, exponent, clearance,
                          inv_m, damping, fx, fy, fsxc, fsyc)
        x += d6 * (vx + 2.0 * vx2 + 2.0 * vx3 + vx4)
        y += d6 * (vy + 2.0 * vy2 + 2.0 * vy3 + vy4)
        vx += d6 * (a1x + 2.0 * a2x + 2.0 * a3x + a4x)
        vy += d6 * (a1y + 2.0 * a2y + 2.0 * a3y + a4y)
        # level c becomes level a of the next step (swap buffers, no copy)
        sa, sc = sc, sa
        ca, cc = cc, ca
        gxa, gxc = gxc, gxa
        gya, gyc = gyc, gya
        ha, hc = hc, ha
        fsxa = fsxc
        fsya = fsyc
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(vx) and math.isfinite(vy)):
            return STATUS_NONFINITE, i + 1
        if x * x + y * y > runaway_m * runaway_m:
            return STATUS_RUNAWAY, i + 1
    return STATUS_OK, n_steps
