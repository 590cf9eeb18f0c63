"""A phasor turned by a small angle: the kernels' cheap sin/cos of an angle that advances a little per half-step."""

from __future__ import annotations

from ._jit import njit

_INV6, _INV12, _INV20, _INV30 = 1.0 / 6.0, 1.0 / 12.0, 1.0 / 20.0, 1.0 / 30.0  # no division in the loop


@njit(inline="always", error_model="numpy")
def rotate(s, c, delta):
    """(sin, cos) of a + delta from (sin a, cos a), delta small (|delta| < 0.01 rad: Taylor to delta^6, whose
    remainder is below 3e-21); inlined, so it is compiled with its caller's floating-point flags."""
    d2 = delta * delta
    sd = delta * (1.0 - d2 * _INV6 * (1.0 - d2 * _INV20))
    cd = 1.0 - d2 * 0.5 * (1.0 - d2 * _INV12 * (1.0 - d2 * _INV30))
    return s * cd + c * sd, c * cd - s * sd
