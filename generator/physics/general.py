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
P_CAGE_RATIO, P_SPIN_RATIO, P_RUNAWAY, P_BALL_R, P_SHAFT0 = 14, 15, 16, 17, 18
N_PARAMS = 19

# columns of the defect table ``dfx`` (one row per defect)
D_KIND, D_LEAD, D_HALF, D_BODY_R, D_RACE_R, D_SIGMA, D_DELTA, D_DEPTH, D_FIMP, D_ETA, D_BALL = range(11)
N_DEFECT_COLS = 11

_RESYNC = 1024


@njit(inline="always")
def _rotate(s, c, delta):
    """(sin, cos) of a + delta from (sin a, cos a), delta small (|delta| < 0.01 rad: Taylor to delta^6)."""
    d2 = delta * delta
    sd = delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0))
    cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0))
    return s * cd + c * sd, c * cd - s * sd


@njit(inline="always")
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


@njit(inline="always")
def _wrap(a):
    two_pi = 2.0 * math.pi
    a = a % two_pi
    return a


@njit
def _level(sin_c, cos_c, cage, shaft, speed_factor, rot_sin, rot_cos, eps, p, dfx, s, c, gx, gy, h):
    """Ball geometry at one time level; returns the summed impact force (fsx, fsy)."""
    n = s.shape[0]
    mu = p[P_MU]
    pitch = 2.0 * math.pi / n
    for j in range(n):
        sj = sin_c * rot_cos[j] + cos_c * rot_sin[j]
        cj = cos_c * rot_cos[j] - sin_c * rot_sin[j]
        s[j] = sj
        c[j] = cj
        gx[j] = sj + mu * cj
        gy[j] = cj - mu * sj
        h[j] = 0.0
    fsx = 0.0
    fsy = 0.0
    ball_r = p[P_BALL_R]
    for d in range(dfx.shape[0]):
        kind = int(dfx[d, D_KIND])
        half = dfx[d, D_HALF]
        width = 2.0 * half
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
                theta = base + j * pitch + eps[j]
                theta = _wrap(theta)
            if theta > width:
                continue
            hj = profile(theta, half, dfx[d, D_BODY_R], ball_r, dfx[d, D_RACE_R], dfx[d, D_SIGMA],
                         dfx[d, D_DELTA], dfx[d, D_DEPTH])
            h[j] += hj
            # the ball climbs out against the far edge in its direction of travel relative to the pit:
            # increasing theta for outer-race and ball pits, decreasing for an inner-race pit
            climbing = theta > half if kind != INNER else theta < half
            if climbing and dfx[d, D_FIMP] != 0.0:
                fs = dfx[d, D_FIMP] * speed_factor
                eta = dfx[d, D_ETA] if kind != INNER else -dfx[d, D_ETA]
                ce = math.cos(eta)
                se = math.sin(eta)
                fsx += fs * (s[j] * ce + c[j] * se)
                fsy += fs * (c[j] * ce - s[j] * se)
    return fsx, fsy


@njit(inline="always")
def _deriv(st, k, s, c, gx, gy, h, fsx, fsy, p, housing):
    """Accelerations of state ``st`` into ``k[6:12]`` (velocities into ``k[0:6]``)."""
    x, y = st[0], st[1]
    vx, vy = st[6], st[7]
    rel_x, rel_y, rel_vx, rel_vy = x, y, vx, vy
    if housing:
        rel_x -= st[2]
        rel_y -= st[3]
        rel_vx -= st[8]
        rel_vy -= st[9]
    k_hertz = p[P_K]
    exponent = p[P_EXP]
    clearance = p[P_CLEAR]
    sum_x = fsx
    sum_y = fsy
    for j in range(s.shape[0]):
        d = rel_x * s[j] + rel_y * c[j] - clearance - h[j]
        if d > 0.0:
            if exponent == 1.5:
                q = k_hertz * d * math.sqrt(d)
            else:
                q = k_hertz * d**exponent
            sum_x += q * gx[j]
            sum_y += q * gy[j]
    damp_x = p[P_DAMPING] * rel_vx
    damp_y = p[P_DAMPING] * rel_vy
    inv_m = 1.0 / p[P_MASS]
    for i in range(6):
        k[i] = st[6 + i]
    k[6] = (p[P_FX] - damp_x - sum_x) * inv_m
    k[7] = (p[P_FY] - damp_y - sum_y) * inv_m
    if housing:
        xh, yh, rx, ry = st[2], st[3], st[4], st[5]
        vxh, vyh, vrx, vry = st[8], st[9], st[10], st[11]
        fr_x = p[P_KR] * (xh - rx) + p[P_CR] * (vxh - vrx)
        fr_y = p[P_KR] * (yh - ry) + p[P_CR] * (vyh - vry)
        k[8] = (sum_x + damp_x - p[P_KH] * xh - p[P_CH] * vxh - fr_x) / p[P_MH]
        k[9] = (sum_y + damp_y - p[P_KH] * yh - p[P_CH] * vyh - fr_y) / p[P_MH]
        k[10] = fr_x / p[P_MR]
        k[11] = fr_y / p[P_MR]
    else:
        for i in range(8, 12):
            k[i] = 0.0


@njit(cache=True)
def integrate_general(state0, n_steps, dt, p, dfx, shaft_angle, shaft_speed, n, walk, housing, out):
    """RK4 from ``state0`` (12,) for ``n_steps`` steps of a bearing with ``n`` balls.

    ``shaft_angle``, ``shaft_speed``: (2 n_steps + 1,) shaft angle and speed at every half-step.  ``walk``: slip offsets (rad) by
    top-passage index (zeros for no slip; ball j in revolution r uses ``walk[n r - j + n]``, clamped).
    ``dfx``: (n_defects, N_DEFECT_COLS).  Writes ``out[i] = (x, y, ax, ay, sx, sy)`` at t_i = i dt.
    Returns (status, steps_done).
    """
    n_walk = walk.shape[0]
    two_pi = 2.0 * math.pi
    pitch = two_pi / n
    cage_ratio = p[P_CAGE_RATIO]
    omega0 = shaft_speed[0]
    # per-ball offsets: revolution r_j counts passes of the top (phi_j = pi)
    eps = np.empty(n)
    rev = np.empty(n, dtype=np.int64)
    next_switch = np.empty(n)
    rot_sin = np.empty(n)
    rot_cos = np.empty(n)
    cage0 = cage_ratio * shaft_angle[0]
    for j in range(n):
        r = int(math.floor((cage0 + j * pitch + math.pi) / two_pi))
        rev[j] = r
        eps[j] = walk[min(max(n * r - j + n, 0), n_walk - 1)]
        next_switch[j] = (2 * r + 1) * math.pi - j * pitch
        rot_sin[j] = math.sin(j * pitch + eps[j])
        rot_cos[j] = math.cos(j * pitch + eps[j])
    lv_s = np.empty((3, n))
    lv_c = np.empty((3, n))
    lv_gx = np.empty((3, n))
    lv_gy = np.empty((3, n))
    lv_h = np.empty((3, n))
    lv_fs = np.zeros((3, 2))
    st = state0.copy()
    tmp = np.empty(12)
    k1 = np.empty(12)
    k2 = np.empty(12)
    k3 = np.empty(12)
    k4 = np.empty(12)
    sin_c = math.sin(cage0)
    cos_c = math.cos(cage0)
    fsx, fsy = _level(sin_c, cos_c, cage0, shaft_angle[0], 1.0, rot_sin, rot_cos, eps, p, dfx,
                      lv_s[0], lv_c[0], lv_gx[0], lv_gy[0], lv_h[0])
    lv_fs[0, 0] = fsx
    lv_fs[0, 1] = fsy
    a = 0  # the level holding time t
    runaway2 = p[P_RUNAWAY] * p[P_RUNAWAY]
    for i in range(n_steps):
        b = (a + 1) % 3
        cl = (a + 2) % 3
        for lv, hs in ((b, 2 * i + 1), (cl, 2 * i + 2)):
            cage = cage_ratio * shaft_angle[hs]
            if hs % _RESYNC == 0:
                sin_c = math.sin(cage)
                cos_c = math.cos(cage)
            else:
                sin_c, cos_c = _rotate(sin_c, cos_c, cage - cage_ratio * shaft_angle[hs - 1])
            for j in range(n):
                if cage >= next_switch[j]:
                    while cage >= next_switch[j]:
                        rev[j] += 1
                        next_switch[j] += two_pi
                    eps[j] = walk[min(max(n * rev[j] - j + n, 0), n_walk - 1)]
                    rot_sin[j] = math.sin(j * pitch + eps[j])
                    rot_cos[j] = math.cos(j * pitch + eps[j])
            factor = (shaft_speed[hs] / omega0) ** 2
            fsx, fsy = _level(sin_c, cos_c, cage, shaft_angle[hs], factor, rot_sin, rot_cos, eps, p, dfx,
                              lv_s[lv], lv_c[lv], lv_gx[lv], lv_gy[lv], lv_h[lv])
            lv_fs[lv, 0] = fsx
            lv_fs[lv, 1] = fsy
        _deriv(st, k1, lv_s[a], lv_c[a], lv_gx[a], lv_gy[a], lv_h[a], lv_fs[a, 0], lv_fs[a, 1], p, housing)
        out[i, 0] = st[0]
        out[i, 1] = st[1]
        out[i, 2] = k1[6]
        out[i, 3] = k1[7]
        if housing:
            out[i, 4] = k1[10]
            out[i, 5] = k1[11]
        else:
            out[i, 4] = k1[6]
            out[i, 5] = k1[7]
        hd = 0.5 * dt
        for q in range(12):
            tmp[q] = st[q] + hd * k1[q]
        _deriv(tmp, k2, lv_s[b], lv_c[b], lv_gx[b], lv_gy[b], lv_h[b], lv_fs[b, 0], lv_fs[b, 1], p, housing)
        for q in range(12):
            tmp[q] = st[q] + hd * k2[q]
        _deriv(tmp, k3, lv_s[b], lv_c[b], lv_gx[b], lv_gy[b], lv_h[b], lv_fs[b, 0], lv_fs[b, 1], p, housing)
        for q in range(12):
            tmp[q] = st[q] + dt * k3[q]
        _deriv(tmp, k4, lv_s[cl], lv_c[cl], lv_gx[cl], lv_gy[cl], lv_h[cl], lv_fs[cl, 0], lv_fs[cl, 1], p,
               housing)
        d6 = dt / 6.0
        for q in range(12):
            st[q] += d6 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q])
        a = cl
        for q in range(12):
            if not math.isfinite(st[q]):
                return STATUS_NONFINITE, i + 1
        rel_x = st[0] - st[2]
        rel_y = st[1] - st[3]
        if rel_x * rel_x + rel_y * rel_y > runaway2:
            return STATUS_RUNAWAY, i + 1
    return STATUS_OK, n_steps
