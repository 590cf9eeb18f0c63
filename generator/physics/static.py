"""Quasi-static equilibrium of the inner ring: the force balance over the loaded balls.

Solves sum_j K_p delta_j^n (sin phi_j + mu cos phi_j, cos phi_j - mu sin phi_j) = (F_x, F_y + m g)
(Eqs. 21-26 with the accelerations, velocities and defect removed) for (x, y), with
delta_j = x sin phi_j + y cos phi_j - C_r.  Used for the initial state, the step-size check and the
static-equilibrium test.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ._jit import njit


def _ball_angles(n_balls: int, cage_angle: float) -> np.ndarray:
    return cage_angle + 2 * np.pi * np.arange(n_balls) / n_balls


def contact_force(xy, k_hertz, exponent, clearance, mu, n_balls, cage_angle):
    """Total contact reaction (Fx, Fy) at displacement ``xy`` (no defect)."""
    phi = _ball_angles(n_balls, cage_angle)
    s, c = np.sin(phi), np.cos(phi)
    d = np.maximum(xy[0] * s + xy[1] * c - clearance, 0.0)
    q = k_hertz * d**exponent
    return np.array([np.sum(q * (s + mu * c)), np.sum(q * (c - mu * s))])


def _jacobian(xy, k_hertz, exponent, clearance, mu, n_balls, cage_angle) -> np.ndarray:
    """d(contact force)/d(x, y)."""
    phi = _ball_angles(n_balls, cage_angle)
    s, c = np.sin(phi), np.cos(phi)
    d = np.maximum(xy[0] * s + xy[1] * c - clearance, 0.0)
    kq = exponent * k_hertz * d ** (exponent - 1)
    gx, gy = s + mu * c, c - mu * s
    return np.array([[np.sum(kq * gx * s), np.sum(kq * gx * c)], [np.sum(kq * gy * s), np.sum(kq * gy * c)]])


def solve(k_hertz: float, exponent: float, clearance: float, mu: float, fx: float, fy: float,
          n_balls: int, cage_angle: float = 0.0) -> np.ndarray:
    """The static displacement (x, y) in m that balances the external force (fx, fy) in N, as a new array.
    Each set of arguments is solved once per process (:func:`_solve`, cached): the records of a sweep that
    share the bearing, the load and the contact law share the solution."""
    return np.array(_solve(float(k_hertz), float(exponent), float(clearance), float(mu), float(fx), float(fy),
                           int(n_balls), float(cage_angle)))


@lru_cache(maxsize=256)
def _solve(k_hertz: float, exponent: float, clearance: float, mu: float, fx: float, fy: float,
           n_balls: int, cage_angle: float) -> tuple[float, float]:
    """:func:`solve` as a tuple (cached: the same arguments give the same bits).

    Without friction the contact forces are the gradient of the convex potential
    V = sum_j K/(n+1) max(delta_j, 0)^(n+1), so the equilibrium is the unique minimum of V - F.u:
    Newton steps on the force residual from a displacement along the load (:func:`_newton`, compiled;
    a step is halved until it lowers the potential or the residual), and where they fail (no ball in
    contact at the start, a kink they cannot cross in 100 steps), a quasi-Newton minimisation of the
    potential polished by the same Newton steps.  Friction (Eq. 26) rotates every ball's force by
    atan(mu) and has no potential; for mu > 0 the frictionless point is polished by damped Newton steps on
    the full residual, and returned as is if they cannot converge across a contact kink (the caller's
    settle time absorbs the difference).  Without friction the residual ends below 1e-10 of the load.
    """
    load = math.hypot(fx, fy)
    if load == 0.0:
        return 0.0, 0.0
    target = np.array([fx, fy])
    deflection = (load / (k_hertz * max(n_balls / 4, 1))) ** (1 / exponent)  # of the loaded balls, roughly
    start = deflection + clearance  # Newton's start along the load
    phi = _ball_angles(n_balls, cage_angle)
    s, c = np.sin(phi), np.cos(phi)
    x, y, ok = _newton(start * fx / load, start * fy / load, k_hertz, exponent, clearance, 0.0, s, c, fx, fy, load, True)
    if not ok:
        scale = deflection + abs(clearance)  # the minimisation's unit of length: > 0 under preload too

        def energy(u):
            d = np.maximum(scale * (u[0] * s + u[1] * c) - clearance, 0.0)
            q = k_hertz * d**exponent
            value = np.sum(q * d) / (exponent + 1) - scale * (target @ u)
            grad = scale * (np.array([np.sum(q * s), np.sum(q * c)]) - target)
            return value / (load * scale), grad / (load * scale)

        from scipy import optimize  # the fallback only: imported when needed (scipy.optimize is slow to load)

        sol = optimize.minimize(energy, target / load, jac=True, method="BFGS", options={"gtol": 1e-12})
        x, y, ok = _newton(sol.x[0] * scale, sol.x[1] * scale, k_hertz, exponent, clearance, 0.0, s, c, fx, fy,
                           load, True)
        if not ok:
            raise RuntimeError("static equilibrium did not converge")
    if mu > 0.0:
        xf, yf, ok = _newton(x, y, k_hertz, exponent, clearance, mu, s, c, fx, fy, load, False)
        if ok:
            return float(xf), float(yf)
    return float(x), float(y)


@njit(cache=True)
def _forces(x, y, k, e, clr, mu, s, c):
    """Contact force (fx, fy), its Jacobian (j11, j12, j21, j22) and the potential sum K/(n+1) delta^(n+1) at
    (x, y): :func:`contact_force` and :func:`_jacobian` in one pass over the balls."""
    fx = fy = j11 = j12 = j21 = j22 = v = 0.0
    for i in range(s.shape[0]):
        d = x * s[i] + y * c[i] - clr
        if d > 0.0:
            q = k * d ** e
            kq = e * k * d ** (e - 1.0)
            gx = s[i] + mu * c[i]
            gy = c[i] - mu * s[i]
            fx += q * gx
            fy += q * gy
            j11 += kq * gx * s[i]
            j12 += kq * gx * c[i]
            j21 += kq * gy * s[i]
            j22 += kq * gy * c[i]
            v += q * d / (e + 1.0)
    return fx, fy, j11, j12, j21, j22, v


@njit(cache=True)
def _newton(x, y, k, e, clr, mu, s, c, tx, ty, load, potential):
    """Damped Newton on the force residual from (x, y) towards the external force (tx, ty): each step
    halved (down to 1e-6 of it) until it lowers the residual's norm or, with ``potential`` (the frictionless
    case), the potential V - F.u; a rank-one Jacobian (one ball in contact) takes the minimum-norm step.
    Returns (x, y, True) once the residual is within 1e-10 of the load, (x, y, False) after 100 steps or
    with no ball in contact."""
    fx, fy, j11, j12, j21, j22, v = _forces(x, y, k, e, clr, mu, s, c)
    rx, ry = fx - tx, fy - ty
    for _ in range(100):
        if max(abs(rx), abs(ry)) <= 1e-10 * load:
            return x, y, True
        # singular values of the Jacobian from J^T J = [[a, b], [b, d]]: the inverse while the smaller one is
        # above 1e-12 of the larger (numpy's lstsq cut-off), else the minimum-norm step along the larger one
        # (one ball carries the load: the Jacobian has rank one)
        a = j11 * j11 + j21 * j21
        b = j11 * j12 + j21 * j22
        d = j12 * j12 + j22 * j22
        big = 0.5 * (a + d) + math.sqrt(0.25 * (a - d) * (a - d) + b * b)
        if not big > 0.0:
            return x, y, False
        det = j11 * j22 - j12 * j21
        if abs(det) > 1e-12 * big:
            sx = (j12 * ry - j22 * rx) / det
            sy = (j21 * rx - j11 * ry) / det
        else:
            if b != 0.0:
                vx, vy = b, big - a
            elif a >= d:
                vx, vy = 1.0, 0.0
            else:
                vx, vy = 0.0, 1.0
            nv = math.hypot(vx, vy)
            vx, vy = vx / nv, vy / nv
            proj = (vx * (j11 * rx + j21 * ry) + vy * (j12 * rx + j22 * ry)) / big  # v . J^T r / sigma^2
            sx, sy = -proj * vx, -proj * vy
        norm = math.hypot(rx, ry)
        level = v - (tx * x + ty * y)
        lam = 1.0
        while True:
            xt, yt = x + lam * sx, y + lam * sy
            fx, fy, a11, a12, a21, a22, vt = _forces(xt, yt, k, e, clr, mu, s, c)
            rtx, rty = fx - tx, fy - ty
            better = math.hypot(rtx, rty) < norm or (potential and vt - (tx * xt + ty * yt) < level)
            if better or lam < 1e-6:
                break
            lam *= 0.5
        x, y, rx, ry, j11, j12, j21, j22, v = xt, yt, rtx, rty, a11, a12, a21, a22, vt
    return x, y, False


def stiffness(xy, k_hertz, exponent, clearance, mu, n_balls, cage_angle=0.0) -> float:
    """Largest eigenvalue magnitude (N/m) of the contact stiffness matrix at ``xy``."""
    mat = _jacobian(xy, k_hertz, exponent, clearance, mu, n_balls, cage_angle)
    return float(np.max(np.abs(np.linalg.eigvals(mat))))
