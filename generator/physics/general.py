"""The general RK4 kernel: every fault class, a housing and sensor resonance, slip and speed profiles.

Beyond the paper's 2-DOF outer-race model (:mod:`generator.physics.kernel`, which this kernel reproduces
when every extension is off; ``tests/test_general.py`` checks that) it adds:

* defects of three kinds, any number at once (``kind``: 0 outer race, 1 inner race, 2 ball), each with
  the depth-limited pit profile of :func:`generator.physics.excitation.defect_profile` and an impact force
  scaled with the square of the instantaneous relative speed (Eq. 18 is proportional to omega_c^2);
* a housing with mass, support stiffness and damping (x, y) and, on it, a 1-DOF resonator per direction
  whose absolute acceleration is the sensor signal (Sawalhi & Randall, MSSP 22 (2008), Section 2): the
  bearing contacts act between the inner ring and the housing, C_b damps their relative motion;
* slip: the balls' angles carry offsets from a random walk ``walk`` (the cage slipping), indexed by the
  order in which the balls pass the top of the bearing: the k-th passage takes ``walk[k]``, so
  successive balls differ by one step (sigma = slip % of the ball pitch) and the intervals between
  successive ball passes, hence between impacts, vary by slip % as in Antoni & Randall's model
  (J. Vib. Acoust. 124 (2002) 165-171); the offset of a ball changes only as it passes the top
  (phi_j = pi, opposite the load zone, where no ball carries load), so a jump never lands on a loaded
  contact;
* a speed profile: the shaft angle at every half-step is an input array, the cage angle is
  ``cage_ratio`` times it, and the kinematics (ball passage, inner-race defect, ball spin) follow it.

State: x, y (inner ring), xh, yh (housing), rx, ry (resonators), then the six velocities; SI units.
Output per step: the inner ring's absolute displacement and acceleration x, y, ax, ay, then the sensor
accelerations sx, sy (the resonators' with a housing, else the inner ring's).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_RUNAWAY = 2

OUTER, INNER, BALL = 0, 1, 2

# indices into the scalar parameter vector ``p``
P_MASS, P_DAMPING, P_K, P_EXP, P_CLEAR, P_MU, P_FX, P_FY = 0, 1, 2, 3, 4, 5, 6, 7
P_MH, P_KH, P_CH, P_MR, P_KR, P_CR = 8, 9, 10, 11, 12, 13
P_CAGE_RATIO, P_SPIN_RATIO, P_RUNAWAY, P_BALL_R = 14, 15, 16, 17
P_INV_M, P_INV_MH, P_INV_MR = 18, 19, 20  # 1/m, 1/m_h, 1/m_r (filled in by integrate_general)
N_PARAMS = 21

# columns of the defect table ``dfx`` (one row per defect)
D_KIND, D_LEAD, D_HALF, D_BODY_R, D_RACE_R, D_SIGMA, D_DELTA, D_DEPTH, D_FIMP, D_ETA, D_BALL = range(11)
N_DEFECT_COLS = 11

_RESYNC = 1024
_WINDOW_MARGIN = 1e-9  # relative and absolute (rad) safety margin of the defect-window skip


@njit(inline="always", error_model="numpy")
def _rotate(s, c, delta):
    """(sin, cos) of a + delta from (sin a, cos a), delta small (|delta| < 0.01 rad: Taylor to delta^6)."""
    d2 = delta * delta
    sd = delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0))
    cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0))
    return s * cd + c * sd, c * cd - s * sd


@njit(inline="always", error_model="numpy")
def profile(angle, half, body_r, ball_r, race_r, sigma, delta, depth):
    """Pit profile H for a ball ``angle`` past the leading edge (see excitation.defect_profile)."""
    if angle < 0.0 or angle > 2.0 * half:
        return 0.0
    t = angle if angle <= half else 2.0 * half - angle
    cc = body_r * math.sin(t)
    a = ball_r * ball_r - cc * cc
    b = race_r * race_r - cc * cc
    h = (ball_r - math.sqrt(a if a > 0.0 else 0.0)) - sigma * (race_r - math.sqrt(b if b > 0.0 else 0.0))
    h += delta / math.cos(t)
    return h if h < depth else depth


@njit(inline="always", error_model="numpy")
def _wrap(a):
    two_pi = 2.0 * math.pi
    a = a % two_pi
    return a


@njit(inline="always", error_model="numpy")
def _level(sin_c, cos_c, cage, shaft, speed_factor, rot_sin, rot_cos, lv, eps, p, dfx, h, skip_until):
    """Excitation at one time level ``lv``: H of every ball into ``h[lv]``; returns the impact force.

    Defect window: each pit's progress variable (the cage angle for an outer-race pit, shaft minus cage
    for an inner-race pit, the spin angle for a ball pit) only grows, and every ball's angle past the
    pit's leading edge moves with it one for one.  When no ball is inside a pit, the next one cannot
    enter before the progress has grown by the smallest remaining gap, so ``skip_until[d]`` records
    that point (less a margin) and the balls are not visited until then.  Slip offsets change the
    gaps, so :func:`_advance` resets ``skip_until`` whenever an offset changes.
    """
    n = h.shape[1]
    pitch = 2.0 * math.pi / n
    two_pi = 2.0 * math.pi
    for j in range(n):
        h[lv, j] = 0.0
    fsx = 0.0
    fsy = 0.0
    ball_r = p[P_BALL_R]
    for d in range(dfx.shape[0]):
        kind = int(dfx[d, D_KIND])
        if kind == OUTER:
            progress = cage
        elif kind == INNER:
            progress = shaft - cage
        else:
            progress = p[P_SPIN_RATIO] * (cage + eps[int(dfx[d, D_BALL])])
        if progress < skip_until[d]:
            continue
        half = dfx[d, D_HALF]
        width = 2.0 * half
        gap = two_pi
        base = 0.0
        if kind == BALL:
            j = int(dfx[d, D_BALL])
            first, last = j, j + 1
        else:
            first, last = 0, n
            if kind == OUTER:
                base = _wrap(cage - dfx[d, D_LEAD])
            else:
                base = _wrap(cage - shaft - dfx[d, D_LEAD])
        for j in range(first, last):
            if kind == BALL:
                theta = _wrap(p[P_SPIN_RATIO] * (cage + eps[j]) - dfx[d, D_LEAD])
            else:
                # base in [0, 2 pi) and j pitch + eps[j] in (-pi, 2 pi + pi): two conditional steps
                # wrap it (no fmod in the per-ball loop)
                theta = base + j * pitch + eps[j]
                if theta >= 2.0 * math.pi:
                    theta -= 2.0 * math.pi
                if theta >= 2.0 * math.pi:
                    theta -= 2.0 * math.pi
                elif theta < 0.0:
                    theta += 2.0 * math.pi
            if theta > width:
                # progress still to go before this ball enters the pit (its angle past the leading
                # edge grows with the progress for outer and ball pits, shrinks for an inner pit)
                remaining = two_pi - theta if kind != INNER else theta - width
                if remaining < gap:
                    gap = remaining
                continue
            gap = 0.0
            hj = profile(theta, half, dfx[d, D_BODY_R], ball_r, dfx[d, D_RACE_R], dfx[d, D_SIGMA],
                         dfx[d, D_DELTA], dfx[d, D_DEPTH])
            h[lv, j] += hj
            # the ball climbs out against the far edge in its direction of travel relative to the pit:
            # increasing theta for outer-race and ball pits, decreasing for an inner-race pit
            climbing = theta > half if kind != INNER else theta < half
            if climbing and dfx[d, D_FIMP] != 0.0:
                fs = dfx[d, D_FIMP] * speed_factor
                eta = dfx[d, D_ETA] if kind != INNER else -dfx[d, D_ETA]
                sj = sin_c * rot_cos[lv, j] + cos_c * rot_sin[lv, j]
                cj = cos_c * rot_cos[lv, j] - sin_c * rot_sin[lv, j]
                ce = math.cos(eta)
                se = math.sin(eta)
                fsx += fs * (sj * ce + cj * se)
                fsy += fs * (cj * ce - sj * se)
        skip_until[d] = progress + gap * (1.0 - _WINDOW_MARGIN) - _WINDOW_MARGIN if gap > 0.0 else progress
    return fsx, fsy


@njit(inline="always", error_model="numpy")
def _deriv(x, y, xh, yh, rx, ry, vx, vy, vxh, vyh, vrx, vry, sin_c, cos_c, rot_sin, rot_cos, h, lv, fsx, fsy,
           p, housing):
    """Accelerations (ax, ay, axh, ayh, arx, ary) of one state (velocities are the state's own).

    Ball j sits at the cage angle plus its fixed offset, so with u, w the relative displacement turned
    into the cage's frame, delta_j = u cos(o_j) + w sin(o_j) - C_r - H_j, and the force sums are
    accumulated in the cage frame and turned back once: no per-ball sin/cos at any stage.
    """
    rel_x, rel_y, rel_vx, rel_vy = x - xh, y - yh, vx - vxh, vy - vyh
    k_hertz = p[P_K]
    exponent = p[P_EXP]
    clearance = p[P_CLEAR]
    mu = p[P_MU]
    u = rel_x * sin_c + rel_y * cos_c
    w = rel_x * cos_c - rel_y * sin_c
    acc_c = 0.0  # sum q_j cos(o_j)
    acc_s = 0.0  # sum q_j sin(o_j)
    for j in range(h.shape[1]):
        rc = rot_cos[lv, j]
        rs = rot_sin[lv, j]
        d = u * rc + w * rs - clearance - h[lv, j]
        if d > 0.0:
            if exponent == 1.5:
                q = k_hertz * d * math.sqrt(d)
            else:
                q = k_hertz * d**exponent
            acc_c += q * rc
            acc_s += q * rs
    # sum q sin(phi) = sin_c A + cos_c B, sum q cos(phi) = cos_c A - sin_c B
    qs = sin_c * acc_c + cos_c * acc_s
    qc = cos_c * acc_c - sin_c * acc_s
    sum_x = fsx + qs + mu * qc
    sum_y = fsy + qc - mu * qs
    damp_x = p[P_DAMPING] * rel_vx
    damp_y = p[P_DAMPING] * rel_vy
    inv_m = p[P_INV_M]
    ax = (p[P_FX] - damp_x - sum_x) * inv_m
    ay = (p[P_FY] - damp_y - sum_y) * inv_m
    if not housing:
        return ax, ay, 0.0, 0.0, 0.0, 0.0
    fr_x = p[P_KR] * (xh - rx) + p[P_CR] * (vxh - vrx)
    fr_y = p[P_KR] * (yh - ry) + p[P_CR] * (vyh - vry)
    axh = (sum_x + damp_x - p[P_KH] * xh - p[P_CH] * vxh - fr_x) * p[P_INV_MH]
    ayh = (sum_y + damp_y - p[P_KH] * yh - p[P_CH] * vyh - fr_y) * p[P_INV_MH]
    return ax, ay, axh, ayh, fr_x * p[P_INV_MR], fr_y * p[P_INV_MR]


@njit(inline="always", error_model="numpy")
def _advance(sin_c, cos_c, cage, hs, cage_ratio, shaft_angle, shaft_speed, omega0, n, pitch, rev, next_switch,
             eps, walk, prev, lv, rot_sin, rot_cos, p, dfx, h, skip_until, dirty, earliest):
    """Ball geometry at half-step ``hs``: the cage's sin/cos rotated from the previous half-step
    (resynchronised every ``_RESYNC``), the balls' offsets ``rot_*`` copied from the previous level's
    level ``prev`` and updated for balls that passed the top, and the excitation; returns
    (sin, cos, fsx, fsy).  Each level keeps its own offsets, so every RK4 stage uses those of its time.

    """
    if dirty > 0:
        for j in range(n):
            rot_sin[lv, j] = rot_sin[prev, j]
            rot_cos[lv, j] = rot_cos[prev, j]
        dirty -= 1
    if hs % _RESYNC == 0:
        sin_c = math.sin(cage)
        cos_c = math.cos(cage)
    else:
        sin_c, cos_c = _rotate(sin_c, cos_c, cage - cage_ratio * shaft_angle[hs - 1])
    n_walk = walk.shape[0]
    two_pi = 2.0 * math.pi
    if cage >= earliest:
        earliest = math.inf
        for j in range(n):
            if cage >= next_switch[j]:
                while cage >= next_switch[j]:
                    rev[j] += 1
                    next_switch[j] += two_pi
                old = eps[j]
                eps[j] = walk[min(max(n * rev[j] - j + n, 0), n_walk - 1)]
                if eps[j] != old:
                    rot_sin[lv, j] = math.sin(j * pitch + eps[j])
                    rot_cos[lv, j] = math.cos(j * pitch + eps[j])
                    for d in range(skip_until.shape[0]):
                        skip_until[d] = -math.inf
                    dirty = 4
            if next_switch[j] < earliest:
                earliest = next_switch[j]
    ratio = shaft_speed[hs] / omega0
    fsx, fsy = _level(sin_c, cos_c, cage, shaft_angle[hs], ratio * ratio, rot_sin, rot_cos, lv, eps, p, dfx, h,
                      skip_until)
    return sin_c, cos_c, fsx, fsy, dirty, earliest


@njit(cache=True, error_model="numpy")
def integrate_general(state0, n_steps, dt, p, dfx, shaft_angle, shaft_speed, n, walk, housing, out):
    """RK4 from ``state0`` (12,) for ``n_steps`` steps of a bearing with ``n`` balls.

    ``shaft_angle``, ``shaft_speed``: (2 n_steps + 1,) shaft angle and speed at every half-step.  ``walk``:
    slip offsets (rad) by top-passage index (zeros for no slip; ball j in revolution r uses
    ``walk[n r - j + n]``, clamped).  ``dfx``: (n_defects, N_DEFECT_COLS).  Writes
    ``out[i] = (x, y, ax, ay, sx, sy)`` at t_i = i dt.  Returns (status, steps_done).

    The state is held in scalars and the three time levels (t, t + dt/2, t + dt) in separate arrays
    swapped after each step, so the loop allocates nothing.
    """
    n_walk = walk.shape[0]
    two_pi = 2.0 * math.pi
    pitch = two_pi / n
    cage_ratio = p[P_CAGE_RATIO]
    omega0 = shaft_speed[0]
    p = p.copy()
    p[P_INV_M] = 1.0 / p[P_MASS]
    p[P_INV_MH] = 1.0 / p[P_MH]
    p[P_INV_MR] = 1.0 / p[P_MR]
    # per-ball offsets: revolution r_j counts passes of the top (phi_j = pi)
    eps = np.empty(n)
    rev = np.empty(n, dtype=np.int64)
    next_switch = np.empty(n)
    rot_sin = np.empty((3, n))  # per time level: sin/cos of each ball's offset from the cage angle
    rot_cos = np.empty((3, n))
    h = np.empty((3, n))  # per time level: H of each ball
    cage0 = cage_ratio * shaft_angle[0]
    for j in range(n):
        r = int(math.floor((cage0 + j * pitch + math.pi) / two_pi))
        rev[j] = r
        eps[j] = walk[min(max(n * r - j + n, 0), n_walk - 1)]
        next_switch[j] = (2 * r + 1) * math.pi - j * pitch
        rot_sin[0, j] = math.sin(j * pitch + eps[j])
        rot_cos[0, j] = math.cos(j * pitch + eps[j])
    la, lb, lc = 0, 1, 2  # the levels holding t, t + dt/2, t + dt
    skip_until = np.full(dfx.shape[0], -math.inf)
    dirty = 4  # levels that must still copy their offset rows from the previous level
    earliest = -math.inf  # the smallest cage angle at which a ball passes the top
    sina = math.sin(cage0)
    cosa = math.cos(cage0)
    fsxa, fsya = _level(sina, cosa, cage0, shaft_angle[0], 1.0, rot_sin, rot_cos, la, eps, p, dfx, h,
                        skip_until)
    x, y, xh, yh, rx, ry = state0[0], state0[1], state0[2], state0[3], state0[4], state0[5]
    vx, vy, vxh, vyh, vrx, vry = state0[6], state0[7], state0[8], state0[9], state0[10], state0[11]
    runaway2 = p[P_RUNAWAY] * p[P_RUNAWAY]
    hd = 0.5 * dt
    d6 = dt / 6.0
    for i in range(n_steps):
        hs = 2 * i + 1
        sinb, cosb, fsxb, fsyb, dirty, earliest = _advance(sina, cosa, cage_ratio * shaft_angle[hs], hs, cage_ratio,
                                          shaft_angle, shaft_speed, omega0, n, pitch, rev, next_switch, eps,
                                          walk, la, lb, rot_sin, rot_cos, p, dfx, h, skip_until, dirty,
                                          earliest)
        sinc, cosc, fsxc, fsyc, dirty, earliest = _advance(sinb, cosb, cage_ratio * shaft_angle[hs + 1], hs + 1, cage_ratio,
                                          shaft_angle, shaft_speed, omega0, n, pitch, rev, next_switch, eps,
                                          walk, lb, lc, rot_sin, rot_cos, p, dfx, h, skip_until, dirty,
                                          earliest)
        a1 = _deriv(x, y, xh, yh, rx, ry, vx, vy, vxh, vyh, vrx, vry, sina, cosa, rot_sin, rot_cos, h, la, fsxa,
                    fsya, p, housing)
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = a1[0]
        out[i, 3] = a1[1]
        if housing:
            out[i, 4] = a1[4]
            out[i, 5] = a1[5]
        else:
            out[i, 4] = a1[0]
            out[i, 5] = a1[1]
        # stage 2 at t + dt/2
        x2, y2, xh2, yh2, rx2, ry2 = x + hd * vx, y + hd * vy, xh + hd * vxh, yh + hd * vyh, rx + hd * vrx, ry + hd * vry
        vx2, vy2, vxh2, vyh2 = vx + hd * a1[0], vy + hd * a1[1], vxh + hd * a1[2], vyh + hd * a1[3]
        vrx2, vry2 = vrx + hd * a1[4], vry + hd * a1[5]
        a2 = _deriv(x2, y2, xh2, yh2, rx2, ry2, vx2, vy2, vxh2, vyh2, vrx2, vry2, sinb, cosb, rot_sin, rot_cos,
                    h, lb, fsxb, fsyb, p, housing)
        # stage 3 at t + dt/2
        x3, y3, xh3, yh3, rx3, ry3 = x + hd * vx2, y + hd * vy2, xh + hd * vxh2, yh + hd * vyh2, rx + hd * vrx2, ry + hd * vry2
        vx3, vy3, vxh3, vyh3 = vx + hd * a2[0], vy + hd * a2[1], vxh + hd * a2[2], vyh + hd * a2[3]
        vrx3, vry3 = vrx + hd * a2[4], vry + hd * a2[5]
        a3 = _deriv(x3, y3, xh3, yh3, rx3, ry3, vx3, vy3, vxh3, vyh3, vrx3, vry3, sinb, cosb, rot_sin, rot_cos,
                    h, lb, fsxb, fsyb, p, housing)
        # stage 4 at t + dt
        x4, y4, xh4, yh4, rx4, ry4 = x + dt * vx3, y + dt * vy3, xh + dt * vxh3, yh + dt * vyh3, rx + dt * vrx3, ry + dt * vry3
        vx4, vy4, vxh4, vyh4 = vx + dt * a3[0], vy + dt * a3[1], vxh + dt * a3[2], vyh + dt * a3[3]
        vrx4, vry4 = vrx + dt * a3[4], vry + dt * a3[5]
        a4 = _deriv(x4, y4, xh4, yh4, rx4, ry4, vx4, vy4, vxh4, vyh4, vrx4, vry4, sinc, cosc, rot_sin, rot_cos,
                    h, lc, fsxc, fsyc, p, housing)
        x += d6 * (vx + 2.0 * vx2 + 2.0 * vx3 + vx4)
        y += d6 * (vy + 2.0 * vy2 + 2.0 * vy3 + vy4)
        xh += d6 * (vxh + 2.0 * vxh2 + 2.0 * vxh3 + vxh4)
        yh += d6 * (vyh + 2.0 * vyh2 + 2.0 * vyh3 + vyh4)
        rx += d6 * (vrx + 2.0 * vrx2 + 2.0 * vrx3 + vrx4)
        ry += d6 * (vry + 2.0 * vry2 + 2.0 * vry3 + vry4)
        vx += d6 * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0])
        vy += d6 * (a1[1] + 2.0 * a2[1] + 2.0 * a3[1] + a4[1])
        vxh += d6 * (a1[2] + 2.0 * a2[2] + 2.0 * a3[2] + a4[2])
        vyh += d6 * (a1[3] + 2.0 * a2[3] + 2.0 * a3[3] + a4[3])
        vrx += d6 * (a1[4] + 2.0 * a2[4] + 2.0 * a3[4] + a4[4])
        vry += d6 * (a1[5] + 2.0 * a2[5] + 2.0 * a3[5] + a4[5])
        # level c becomes level a of the next step (swap buffers, no copy)
        la, lc = lc, la
        sina, cosa = sinc, cosc
        fsxa = fsxc
        fsya = fsyc
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(vx) and math.isfinite(vy)
                and math.isfinite(xh) and math.isfinite(yh) and math.isfinite(rx) and math.isfinite(ry)):
            return STATUS_NONFINITE, i + 1
        rel_x = x - xh
        rel_y = y - yh
        if rel_x * rel_x + rel_y * rel_y > runaway2:
            return STATUS_RUNAWAY, i + 1
    return STATUS_OK, n_steps
