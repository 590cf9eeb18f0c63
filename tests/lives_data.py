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


def damage_chunk(path, chunk: int = 1, n: int = 16) -> None:
    """Flip ``n`` bytes inside chunk ``chunk`` of a lives file's ``signal`` (its size unchanged): the file opens
    and its labels read, but that snapshot's decompression fails."""
    import h5py

    path = Path(path)
    with h5py.File(path, "r") as f:
        info = f["signal"].id.get_chunk_info(chunk)
    raw = bytearray(path.read_bytes())
    start = info.byte_offset + info.size // 3
    for i in range(start, start + n):
        raw[i] ^= 0xFF
    path.write_bytes(bytes(raw))
