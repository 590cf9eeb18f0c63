"""Short simulated lives for the tests of lives corpora and datasets: PRONOSTIA's bearing and laws, 15-30
snapshots of 10 ms at 12.8 kHz a life (about a quarter of a second each to simulate)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "pronostia.toml"
FAST = {"signal.duration_s": 0.01, "signal.fs_hz": 12800, "model.settle_s": 0.005,
        "degradation.initiation_life_factor": 0.0005, "degradation.growth_coefficient": 5e-3}
SETS = [a for k, v in FAST.items() for a in ("--set", f"{k}={v}")]
"""FAST as ``faultgen life simulate`` options."""


def fast_spec():
    from generator.life import trajectory as tj

    return tj.load_spec(CONFIG, FAST)
