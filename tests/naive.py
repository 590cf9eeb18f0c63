"""Slow, obviously-correct reference implementation of the equations of motion (the naive oracle).

Written independently of :mod:`generator.physics.kernel`, in plain Python, one ball at a time, with
every ball angle evaluated directly with sin/cos at every call (no rotation tricks, no shared stages),
so that a reader can check it line by line against the paper (Zhang et al. 2024, Eqs. 21-26):

    m x'' + C_b x' + sum_j [N_j sin(phi_j) + F_j cos(phi_j) + Fs_j sin(phi_j + eta)] = F_x
    m y'' + C_b y' + sum_j [N_j cos(phi_j) - F_j sin(phi_j) + Fs_j cos(phi_j + eta)] = F_y (+ m g)

    phi_j   = 2 pi j / N + omega_c t                              (Eq. 23, theta_0 = 0, j = 0..N-1)
    delta_j = x sin(phi_j) + y cos(phi_j) - C_r - H_j            (Eq. 24)
    N_j     = K_p max(delta_j, 0)^n                               (Eq. 25)
    F_j     = mu N_j, along (cos phi_j, -sin phi_j)               (Eq. 26)

H_j is the displacement excitation (Eqs. 1-8) of a ball theta_j past the defect's leading edge
(``defect_centre - half_angle``), evaluated with :func:`generator.physics.excitation.displacement_excitation`;
the impact force F_s (Eq. 18, a constant) acts while the ball climbs out against the trailing edge,
half_angle < theta_j <= 2 half_angle, along phi_j + eta and with the sign of a contact reaction.

``model`` is a :class:`generator.simulate.Model` (``generator.simulate.prepare(cfg)``); only its SI
fields are read.  ``model.fy`` already includes the weight when gravity is on.
"""

from __future__ import annotations

import math

import numpy as np

from generator.physics.excitation import displacement_excitation

TWO_PI = 2.0 * math.pi


def ball_angles(t, model):
    """phi_j (rad) of every ball at time t (Eq. 23 with theta_0 = 0)."""
    n = model.bearing.n_balls
    return [TWO_PI * j / n + model.cage_rad_s * t for j in range(n)]


def angle_past_leading_edge(phi, model):
    """theta: the angle a ball at phi has travelled past the defect's leading edge, in [0, 2 pi)."""
    leading_edge = model.defect_centre - model.half_angle
    return (phi - leading_edge) % TWO_PI


def ball_excitation(phi, model):
    """(H, F_s) for one ball at angle phi: displacement excitation (m) and impact force (N)."""
    if not model.has_defect:
        return 0.0, 0.0
    theta = angle_past_leading_edge(phi, model)
    h = displacement_excitation(theta, model.half_angle, model.ball_radius, model.race_radius,
                                model.delta_o)
    climbing_out = model.half_angle < theta <= 2.0 * model.half_angle
    f_s = model.f_impact if climbing_out else 0.0
    return h, f_s


def excitations(t, model):
    """[(H_j, Fs_j)] for every ball at time t (for tests that need to know a ball crossed the defect)."""
    return [ball_excitation(phi, model) for phi in ball_angles(t, model)]


def contact_forces(t, x, y, model):
    """Sum over the balls of the reaction on the inner ring (Eqs. 22-26): returns (sum_x, sum_y) in N."""
    sum_x = 0.0
    sum_y = 0.0
    for phi in ball_angles(t, model):
        h, f_s = ball_excitation(phi, model)
        delta = x * math.sin(phi) + y * math.cos(phi) - model.clearance - h
        normal = model.k_hertz * delta**model.exponent if delta > 0.0 else 0.0
        friction = model.mu * normal
        sum_x += normal * math.sin(phi) + friction * math.cos(phi) + f_s * math.sin(phi + model.eta)
        sum_y += normal * math.cos(phi) - friction * math.sin(phi) + f_s * math.cos(phi + model.eta)
    return sum_x, sum_y


def derivative(t, state, model):
    """d[x, y, vx, vy]/dt at time t (s) for state [x, y, vx, vy] (m, m/s): Eq. (21) solved for x'', y''."""
    x, y, vx, vy = state
    sum_x, sum_y = contact_forces(t, x, y, model)
    ax = (model.fx - model.damping * vx - sum_x) / model.mass
    ay = (model.fy - model.damping * vy - sum_y) / model.mass
    return np.array([vx, vy, ax, ay])


def rk4(model, n_steps, state0=None):
    """Classic fixed-step RK4 from ``model.state0`` (or ``state0``) with step ``model.dt``.

    Returns an (n_steps, 4) array laid out like ``generator.simulate.run_kernel``: row i holds x, y at
    t_i = i dt and ax, ay = the derivative at the start of step i.
    """
    dt = model.dt
    state = np.array(model.state0 if state0 is None else state0, dtype=float)
    out = np.empty((n_steps, 4))
    for i in range(n_steps):
        t = i * dt
        k1 = derivative(t, state, model)
        k2 = derivative(t + dt / 2, state + dt / 2 * k1, model)
        k3 = derivative(t + dt / 2, state + dt / 2 * k2, model)
        k4 = derivative(t + dt, state + dt * k3, model)
        out[i] = state[0], state[1], k1[2], k1[3]
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out
