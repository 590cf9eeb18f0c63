"""Rotor and motor forces on the inner ring: unbalance, runout / misalignment, electromagnetic pull.

Forces in newtons at given times, shaft angles and speeds (the general kernel takes them at every
half-step beside the shaft angle).  Directions as the kernel's ball angles: an angle a from the load
direction +y towards +x is the unit vector (sin a, cos a); the shaft turns towards +a.

* unbalance U = m e (``rotor.unbalance_g_mm``): F = U omega(t)^2 along theta_s(t) + p_u, the centripetal
  force of the eccentric mass (the tangential term U omega' of a speed change is left out: below 1e-3 of
  it for the shipped ramps);
* runout / bent shaft (``rotor.runout_1x_n``): F_1 along theta_s(t) + p_1, a force of fixed size turning at
  1 x (a bent shaft pressed into the bearing; its size does not grow with speed);
* misalignment (``rotor.misalignment_2x_n``): F_2 along 2 theta_s(t) + p_2 (Sekhar & Prabhu, Mech. Mach.
  Theory 30 (1995) 1227: the flexible coupling's reaction at 2 x);
* the induction motor's unbalanced magnetic pull (``motor.em_force_n``): along +y (the static eccentricity
  of a rotor sagging under its weight), sum_k F_em r^(k-1) cos(2 pi 2 k f_line t), k = 1..``em_harmonics``
  (the radial magnetic force of a two-pole field pulses at twice the line frequency; Finley, Hodowanec &
  Holter, IEEE Trans. Ind. Appl. 36 (2000) 1156, "An analytical approach to solving motor vibration
  problems").  Only its oscillating part: the mean pull is a static load, already in the radial load.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import njit
from .general import rotate


@dataclass(frozen=True)
class RotorForces:
    unbalance_kg_m: float = 0.0
    unbalance_phase: float = 0.0  # rad
    runout_1x_n: float = 0.0
    runout_1x_phase: float = 0.0
    misalignment_2x_n: float = 0.0
    misalignment_2x_phase: float = 0.0
    line_hz: float = 60.0
    em_force_n: float = 0.0
    em_harmonics: int = 1
    em_harmonic_ratio: float = 0.5

    @classmethod
    def from_config(cls, cfg) -> "RotorForces":
        return cls(unbalance_kg_m=cfg["rotor.unbalance_g_mm"] * 1e-6,
                   unbalance_phase=math.radians(cfg["rotor.unbalance_phase_deg"]),
                   runout_1x_n=cfg["rotor.runout_1x_n"], runout_1x_phase=math.radians(cfg["rotor.runout_1x_phase_deg"]),
                   misalignment_2x_n=cfg["rotor.misalignment_2x_n"],
                   misalignment_2x_phase=math.radians(cfg["rotor.misalignment_2x_phase_deg"]),
                   line_hz=cfg["motor.line_hz"], em_force_n=cfg["motor.em_force_n"],
                   em_harmonics=cfg["motor.em_harmonics"], em_harmonic_ratio=cfg["motor.em_harmonic_ratio"])

    @property
    def is_on(self) -> bool:
        return bool(self.unbalance_kg_m or self.runout_1x_n or self.misalignment_2x_n or self.em_force_n)

    def force(self, t: np.ndarray, shaft_angle: np.ndarray, shaft_speed: np.ndarray, first: int = 0) -> np.ndarray:
        """(len(t), 2) force (x, y) on the inner ring, N, at the half-steps ``first``, ``first + 1``, ... of a run.

        sin/cos of the shaft angle and of the line phase are not evaluated at every half-step (that cost
        more than the integration): :func:`_forces` takes exact values at half-steps that are multiples of
        ``PHASOR_RESYNC`` and small rotations in between, so each value depends only on its own half-step
        index (blocks of a run give the values of the whole run) and errs by < 1e-12 of the force."""
        out = np.empty((len(t), 2))
        _forces(t, shaft_angle, shaft_speed, first, self.unbalance_kg_m, self.unbalance_phase, self.runout_1x_n,
                self.runout_1x_phase, self.misalignment_2x_n, self.misalignment_2x_phase, self.em_force_n,
                self.em_harmonics, self.em_harmonic_ratio, 2 * math.pi * 2 * self.line_hz, out)
        return out


PHASOR_RESYNC = 1024  # half-steps between exact sin/cos (a kernel block starts on a multiple of this)


@njit(cache=True)
def _forces(t, angle, speed, first, unb, p_u, f1, p_1, f2, p_2, f_em, n_em, ratio, w_em, out):
    """The forces of :meth:`RotorForces.force` into ``out`` (a loop, one rotation per half-step)."""
    cu, su, c1, s1, c2, s2 = math.cos(p_u), math.sin(p_u), math.cos(p_1), math.sin(p_1), math.cos(p_2), math.sin(p_2)
    s = c = se = ce = 0.0
    for i in range(t.shape[0]):
        d = angle[i] - angle[i - 1] if i > 0 else 0.0
        de = w_em * (t[i] - t[i - 1]) if i > 0 else 0.0
        if i == 0 or (first + i) % PHASOR_RESYNC == 0 or abs(d) > 0.01 or abs(de) > 0.01:
            s, c = math.sin(angle[i]), math.cos(angle[i])
            se, ce = math.sin(w_em * t[i]), math.cos(w_em * t[i])
        else:
            s, c = rotate(s, c, d)
            se, ce = rotate(se, ce, de)
        a = unb * speed[i] * speed[i]
        # direction theta + p: (sin, cos)(theta + p) = (s cos p + c sin p, c cos p - s sin p)
        fx = a * (s * cu + c * su) + f1 * (s * c1 + c * s1)
        fy = a * (c * cu - s * su) + f1 * (c * c1 - s * s1)
        s2t, c2t = 2.0 * s * c, c * c - s * s  # 2 theta
        fx += f2 * (s2t * c2 + c2t * s2)
        fy += f2 * (c2t * c2 - s2t * s2)
        if f_em != 0.0:
            ck1, ck = 1.0, ce  # cos(k x) by the Chebyshev recurrence cos((k+1)x) = 2 cos x cos kx - cos((k-1)x)
            amp = f_em
            for _ in range(n_em):
                fy += amp * ck
                ck1, ck = ck, 2.0 * ce * ck - ck1
                amp *= ratio
        out[i, 0] = fx
        out[i, 1] = fy
