"""The accelerometer and the acquisition chain, at the output rate: sensor direction, DAQ filters, ADC.

* **Sensor direction** (``sensor.angle_deg`` = a, from the load direction +y towards +x; angles as the
  ball angles of the kernel, direction a = (sin a, cos a)): the record's channels become

      sensor = x sin a + y cos a      (the accelerometer's axis)
      cross  = x cos a - y sin a      (the axis at a + 90 deg)

  so a = 0 gives (cross, sensor) = (x, y) and a = 90 gives (y, x) up to the sign of the cross channel;
  an outer-race pit at 3 o'clock (90 deg) is seen by a vertical sensor (a = 0) as on the CWRU rig.
* **DAQ filters** (``acquisition.highpass_*``, ``acquisition.lowpass_*``): causal Butterworth filters
  (:func:`scipy.signal.butter`, second-order sections, applied with :func:`scipy.signal.sosfilt`), as a
  DAQ's AC coupling and anti-alias filter act (with their phase, not zero-phase).  They are digital
  filters at the output rate (bilinear transform, so the low-pass's stop band reaches a zero at the
  Nyquist frequency, as a decimating DAQ's digital filter does).  The filters start in their steady state
  for the first sample's level (a DAQ has been running before a record starts), so no start-up transient.
* **ADC** (``acquisition.bits``, ``acquisition.full_scale_m_s2``): a mid-tread quantiser with step
  2 FS / 2^bits, clipped to the codes -2^(bits-1) .. 2^(bits-1) - 1.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal as sps

SENSOR_CHANNELS = ("cross", "sensor")


def project(xy: np.ndarray, angle_deg: float) -> np.ndarray:
    """(2, n) rows x, y -> (2, n) rows cross, sensor (see the module docstring)."""
    a = math.radians(angle_deg)
    s, c = math.sin(a), math.cos(a)
    x, y = xy[0], xy[1]
    return np.stack([x * c - y * s, x * s + y * c])


def daq_filters(cfg, fs_hz: float) -> list[np.ndarray]:
    """The configured DAQ filters as second-order sections (empty when both are off)."""
    out = []
    if cfg["acquisition.highpass_hz"] > 0:
        out.append(sps.butter(cfg["acquisition.highpass_order"], cfg["acquisition.highpass_hz"], "highpass",
                              fs=fs_hz, output="sos"))
    if cfg["acquisition.lowpass_hz"] > 0:
        out.append(sps.butter(cfg["acquisition.lowpass_order"], cfg["acquisition.lowpass_hz"], "lowpass",
                              fs=fs_hz, output="sos"))
    return out


class DaqFilters:
    """The DAQ filters as a stream: ``apply(block)`` filters the next (channels, m) block causally, each
    filter's state carried from block to block (sosfilt's ``zi``), so the blocks give what one call over
    the whole record gives; each filter starts in steady state at the first sample it sees."""

    def __init__(self, sections: list[np.ndarray]):
        self.sections = sections
        self.state: list[np.ndarray | None] = [None] * len(sections)

    def apply(self, x: np.ndarray) -> np.ndarray:
        for i, sos in enumerate(self.sections):
            if self.state[i] is None:  # (sections, channels, 2)
                self.state[i] = np.moveaxis(sps.sosfilt_zi(sos)[None, :, :] * x[:, 0][:, None, None], 0, 1)
            x, self.state[i] = sps.sosfilt(sos, x, axis=-1, zi=self.state[i])
        return x


def apply_filters(x: np.ndarray, sections: list[np.ndarray]) -> np.ndarray:
    """Run ``x`` (channels, n) through the filters, causally, each started in steady state at x[:, 0]."""
    return DaqFilters(sections).apply(x)


def quantise(x: np.ndarray, bits: int, full_scale: float) -> np.ndarray:
    """Mid-tread quantisation to ``bits`` over +-``full_scale`` (codes -2^(bits-1) .. 2^(bits-1) - 1)."""
    step = 2.0 * full_scale / 2.0**bits
    codes = np.clip(np.round(x / step), -(2.0 ** (bits - 1)), 2.0 ** (bits - 1) - 1)
    return codes * step


def check(cfg, fs_hz: float) -> None:
    """ConfigError naming the key when a DAQ setting cannot be realised at ``fs_hz``."""
    from .errors import ConfigError

    nyq = 0.5 * fs_hz
    for key in ("acquisition.highpass_hz", "acquisition.lowpass_hz"):
        if cfg[key] >= nyq:
            raise ConfigError(f"{key} = {cfg[key]:g} Hz is not below the Nyquist frequency of signal.fs_hz "
                              f"({nyq:g} Hz)")
    if 0 < cfg["acquisition.lowpass_hz"] <= cfg["acquisition.highpass_hz"]:
        raise ConfigError(f"acquisition.lowpass_hz = {cfg['acquisition.lowpass_hz']:g} Hz is not above "
                          f"acquisition.highpass_hz = {cfg['acquisition.highpass_hz']:g} Hz")
    if cfg["acquisition.bits"] == 1:
        raise ConfigError("acquisition.bits = 1: a quantiser needs at least 2 bits (0: off)")


def is_on(cfg) -> bool:
    return (cfg["sensor.angle_deg"] is not None or cfg["acquisition.highpass_hz"] > 0
            or cfg["acquisition.lowpass_hz"] > 0 or cfg["acquisition.bits"] > 0)
