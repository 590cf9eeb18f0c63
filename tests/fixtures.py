"""Toy corpora for the tests: written straight through the data contract (:mod:`generator.io`).

Not physics: class-dependent impulse trains at the kinematic fault frequencies of the CWRU 6205 (a
decaying 3 kHz resonance struck at BPFO, at BPFI modulated by the shaft, at 2 x BSF modulated by the
cage) in white noise.  Seconds to make, so tests need no simulator.  Manifests are written by the
package's one manifest writer (:class:`generator.io.manifest.ManifestLedger`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from generator import __version__
from generator.bearing import PRESETS
from generator.io.hashing import canonical_json, canonical_sha256
from generator.io.manifest import ManifestLedger
from generator.io.records import read_records, write_records
from generator.ml import CLASSES
from generator.params import CLASSES as FILE_CLASSES

TOY_CONFIG = {"toy": True}


def toy_signal(cls: str, speed_rpm: float, n: int, fs_hz: float, rng: np.random.Generator,
               snr: float = 2.0) -> np.ndarray:
    """One channel of class ``cls`` (a name of CLASSES), float64 [n]."""
    t = np.arange(n) / fs_hz
    shaft = speed_rpm / 60.0
    f = PRESETS["cwru-6205-2rs"].fault_frequencies(shaft, "standard")
    x = rng.standard_normal(n) / snr
    if cls == "normal":
        return x + 0.2 * np.sin(2 * np.pi * shaft * t)
    rate, mod = {"outer_race": (f["bpfo_hz"], None), "inner_race": (f["bpfi_hz"], shaft),
                 "ball": (2 * f["bsf_hz"], f["ftf_hz"])}[cls]
    kernel_t = np.arange(int(0.004 * fs_hz)) / fs_hz
    kernel = np.exp(-kernel_t * 1500.0) * np.sin(2 * np.pi * 3000.0 * kernel_t)
    impulses = np.zeros(n)
    times = np.arange(rng.uniform(0, 1 / rate), n / fs_hz, 1 / rate)
    amp = np.ones_like(times) if mod is None else 0.6 + 0.4 * np.cos(2 * np.pi * mod * times)
    impulses[np.minimum((times * fs_hz).astype(int), n - 1)] = amp
    return x + 2.0 * np.convolve(impulses, kernel)[:n]


def write_toy_shard(path: str | Path, n_per_class: int = 2, length: int = 12000, fs_hz: float = 12000.0,
                    channels: Sequence[str] = ("x", "y"), speeds_rpm: Sequence[float] = (1797.0, 1750.0),
                    classes: Sequence[str] = CLASSES, seed: int = 0) -> Path:
    """A shard of ``n_per_class`` records per class (speeds cycled), columns like the simulator's."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    sig, labels, speed, size, ftype = [], [], [], [], []
    for ci, cls in enumerate(classes):
        for k in range(n_per_class):
            rpm = float(speeds_rpm[k % len(speeds_rpm)])
            sig.append(np.stack([toy_signal(cls, rpm, length, fs_hz, rng) for _ in channels]))
            labels.append(FILE_CLASSES.index(cls))
            speed.append(rpm)
            size.append(0.0 if cls == "normal" else 0.2 + 0.1 * k)
            ftype.append("none" if cls == "normal" else cls)
    n = len(labels)
    params = {"speed_rpm": speed, "defect_size_mm": size, "fault_type": ftype,
              "bearing": ["cwru-6205-2rs"] * n, "seed": list(range(seed * 1000, seed * 1000 + n))}
    units = {"speed_rpm": "rpm", "defect_size_mm": "mm"}
    return write_records(path, np.asarray(sig, dtype=np.float32), labels, FILE_CLASSES, channels, fs_hz, params,
                         units, canonical_json(TOY_CONFIG))


def write_toy_corpus(directory: str | Path, **shard_options) -> Path:
    """A finished one-shard corpus in ``directory``: ``shard-00000.h5`` (:func:`write_toy_shard` with
    ``shard_options``) and its manifest; returns the folder."""
    directory = Path(directory)
    write_manifest(directory, [write_toy_shard(directory / "shard-00000.h5", **shard_options)])
    return directory


def write_manifest(directory: str | Path, files: Sequence[str | Path], complete: bool = True,
                   records_planned: int | None = None) -> Path:
    """``directory/manifest.json`` listing ``files`` (shards in ``directory``, in order) as one sweep's
    shards; ``complete=False`` with ``records_planned`` makes it a manifest of an unfinished sweep."""
    directory = Path(directory)
    metas = [read_records(directory / Path(f).name, signals=False) for f in files]
    counts = [m["shape"][0] for m in metas]
    header = {"name": directory.name, "config_sha256": canonical_sha256(TOY_CONFIG), "config": TOY_CONFIG,
              "swept_keys": [], "fs_hz": metas[0]["fs_hz"], "length": metas[0]["shape"][2],
              "records_planned": sum(counts) if records_planned is None else records_planned,
              "shard_size": max(counts), "shards_planned": len(files), "skipped": []}
    ledger = ManifestLedger(directory, header, __version__)
    start = 0
    for index, (f, n) in enumerate(zip(files, counts)):
        ledger.add_file(index, directory / Path(f).name, start, start + n)
        start += n
    return ledger.write(complete=complete)
