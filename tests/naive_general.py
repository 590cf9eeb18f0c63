"""Slow, readable reference of the general model (every fault class, housing, slip, speed profiles).

Independent of :mod:`generator.physics.general`: plain Python, one ball and one defect at a time, every
angle evaluated directly from its definition at every call, the speed profile in closed form.

    shaft angle   theta_s(t)            (constant / ramp / sine profile, closed form)
    cage angle    theta_c = k_c theta_s (k_c = cage ratio of the kinematics)
    ball angle    phi_j = theta_c + 2 pi j / N + eps_j
    eps_j         slip walk value of ball j's latest passage over the top: r_j = floor((theta_c + 2 pi j/N
                  + pi) / 2 pi), eps_j = walk[N r_j - j + N]
    ball spin     psi_j = k_s (theta_c + eps_j)   (k_s = BSF / FTF ratio, relative to the cage)

    outer pit:  angle past the leading edge = phi_j - (position - half)
    inner pit:  angle past the leading edge = phi_j - theta_s - (position - half)
    ball pit:   angle past the leading edge = psi_j - (phase - half), phase 0 (outer race) or pi (inner)

    H = defect_profile(...) (generator.physics.excitation), summed over defects
    F_s = F_imp (omega(t)/omega_0)^2 while the ball climbs out, along phi_j + eta (inner: phi_j - eta)

    spin-axis wander (track, one scale s per contact passage m = 2 (floor(angle_total / 2 pi) + 1) + c,
    c = 0 outer race, 1 inner race): the ball pit's half-angle asin(s sin(half)) about the same centre,
    F_imp times s

    inner ring:  m a = F - C_b v_rel - sum_j [N_j (s + mu c), N_j (c - mu s)] - F_s
    housing:     m_h a_h = sum_j [...] + C_b v_rel - k_h x_h - c_h v_h - k_r (x_h - r) - c_r (v_h - v_r)
    resonator:   m_r a_r = k_r (x_h - r) + c_r (v_h - v_r)
"""

from __future__ import annotations

import math

import numpy as np

from generator.physics import general as G
from generator.physics.excitation import defect_profile

TWO_PI = 2.0 * math.pi


def shaft_angle(t, cfg):
    w0 = TWO_PI * cfg["operating.speed_rpm"] / 60
    profile = cfg["operating.speed_profile"]
    if profile == "constant":
        return w0 * t, w0
    if profile == "sine":
        a, f = cfg["operating.fluctuation_percent"] / 100, cfg["operating.fluctuation_hz"]
        return (w0 * t + w0 * a * (1 - math.cos(TWO_PI * f * t)) / (TWO_PI * f),
                w0 * (1 + a * math.sin(TWO_PI * f * t)))
    w1 = TWO_PI * cfg["operating.speed_end_rpm"] / 60
    t0, span = cfg["model.settle_s"], cfg["signal.duration_s"]
    if t <= t0:
        return w0 * t, w0
    if t <= t0 + span:
        tau = t - t0
        return w0 * t0 + w0 * tau + 0.5 * (w1 - w0) * tau * tau / span, w0 + (w1 - w0) * tau / span
    return w0 * t0 + 0.5 * (w0 + w1) * span + w1 * (t - t0 - span), w1


def ball_state(t, model, walk):
    """[(phi_j, psi_j)] for every ball, the shaft angle and the shaft speed at t."""
    n = model.bearing.n_balls
    k_c = model.p[G.P_CAGE_RATIO]
    theta_s, w = shaft_angle(t, model.cfg)
    cage = k_c * theta_s
    balls = []
    for j in range(n):
        r = math.floor((cage + TWO_PI * j / n + math.pi) / TWO_PI)
        eps = walk[min(max(n * r - j + n, 0), len(walk) - 1)]
        balls.append((cage + TWO_PI * j / n + eps, model.p[G.P_SPIN_RATIO] * (cage + eps)))
    return balls, theta_s, w


def excitation(t, model, walk, track=()):
    """[(H_j, Fs_x_j, Fs_y_j)] at t."""
    balls, theta_s, w = ball_state(t, model, walk)
    w0 = TWO_PI * model.cfg["operating.speed_rpm"] / 60
    out = []
    for j, (phi, psi) in enumerate(balls):
        h, fsx, fsy = 0.0, 0.0, 0.0
        for d in model.defects:
            if d["kind"] == G.BALL and j != d["ball"]:
                continue
            if d["kind"] == G.OUTER:
                angle = (phi - d["lead"]) % TWO_PI
            elif d["kind"] == G.INNER:
                angle = (phi - theta_s - d["lead"]) % TWO_PI
            else:
                angle = (psi - d["lead"]) % TWO_PI
            half, scale = d["half"], 1.0
            if d["kind"] == G.BALL and len(track):
                m = 2 * (math.floor((psi - d["lead"]) / TWO_PI) + 1) + (0 if d["sigma"] > 0 else 1)
                scale = track[min(max(m, 0), len(track) - 1)][1]
                if scale < 1.0:
                    half = math.asin(scale * math.sin(d["half"]))
                    angle -= d["half"] - half
            h_d = defect_profile(angle, half, d["body_r"], model.ball_radius, d["race_r"], d["sigma"],
                                 d["delta"], d["depth"])
            h += h_d
            inside = 0.0 <= angle <= 2 * half
            climbing = inside and (angle > half if d["kind"] != G.INNER else angle < half)
            if climbing and d["fimp"] and scale > 0:
                eta = d["eta"] if d["kind"] != G.INNER else -d["eta"]
                f = d["fimp"] * scale * (w / w0) ** 2
                fsx += f * math.sin(phi + eta)
                fsy += f * math.cos(phi + eta)
        out.append((phi, h, fsx, fsy))
    return out


def derivative(t, st, model, walk, track=()):
    p = model.p
    x, y, xh, yh, rx, ry, vx, vy, vxh, vyh, vrx, vry = st
    if not model.housing:
        xh = yh = rx = ry = vxh = vyh = vrx = vry = 0.0
    fx_c = fy_c = 0.0
    for phi, h, fsx, fsy in excitation(t, model, walk, track):
        s, c = math.sin(phi), math.cos(phi)
        delta = (x - xh) * s + (y - yh) * c - model.clearance - h
        q = model.k_hertz * delta**model.exponent if delta > 0 else 0.0
        fx_c += q * (s + model.mu * c) + fsx
        fy_c += q * (c - model.mu * s) + fsy
    dx, dy = model.damping * (vx - vxh), model.damping * (vy - vyh)
    ax = (model.fx - dx - fx_c) / model.mass
    ay = (model.fy - dy - fy_c) / model.mass
    if not model.housing:
        return np.array([vx, vy, 0, 0, 0, 0, ax, ay, 0, 0, 0, 0], dtype=float)
    frx = p[G.P_KR] * (xh - rx) + p[G.P_CR] * (vxh - vrx)
    fry = p[G.P_KR] * (yh - ry) + p[G.P_CR] * (vyh - vry)
    axh = (fx_c + dx - p[G.P_KH] * xh - p[G.P_CH] * vxh - frx) / p[G.P_MH]
    ayh = (fy_c + dy - p[G.P_KH] * yh - p[G.P_CH] * vyh - fry) / p[G.P_MH]
    return np.array([vx, vy, vxh, vyh, vrx, vry, ax, ay, axh, ayh, frx / p[G.P_MR], fry / p[G.P_MR]])


def rk4(model, n_steps, walk, track=()):
    """(n_steps, 6): x, y, ax, ay, sx, sy at the start of every step, as run_general_kernel."""
    dt = model.dt
    st = np.array(model.state0_general, dtype=float)
    out = np.empty((n_steps, 6))
    for i in range(n_steps):
        t = i * dt
        k1 = derivative(t, st, model, walk, track)
        out[i] = (st[0], st[1], k1[6], k1[7], *(k1[10:12] if model.housing else k1[6:8]))
        k2 = derivative(t + dt / 2, st + dt / 2 * k1, model, walk, track)
        k3 = derivative(t + dt / 2, st + dt / 2 * k2, model, walk, track)
        k4 = derivative(t + dt, st + dt * k3, model, walk, track)
        st = st + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out
