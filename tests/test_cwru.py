"""CWRU records: the registry, both file forms (real .npz records, .mat fixtures), the Dataset, download."""

from __future__ import annotations

import hashlib
import json
import threading
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest
from scipy.io import savemat

from generator.cli import main
from generator.errors import ConfigError
from generator.ml import CLASSES, cwru
from generator.ml.cwru_download import METADATA_FILE, parse_records

FS = 12000.0


def write_mat(path: Path, number: int, n: int = 24000, channels=("DE", "FE", "BA"), rpm: float | None = 1796.0,
              key_number: int | None = None, seed: int = 0, tone_hz: float | None = None,
              fs: float = FS) -> Path:
    """A small official-style .mat fixture (random signal, optionally plus a tone)."""
    rng = np.random.default_rng(seed)
    k = number if key_number is None else key_number
    data = {}
    for ch in channels:
        x = rng.standard_normal((n, 1)) * 0.1
        if tone_hz:
            x[:, 0] += np.sin(2 * np.pi * tone_hz * np.arange(n) / fs)
        data[f"X{k:03d}_{ch}_time"] = x
    if rpm is not None:
        data[f"X{k:03d}RPM"] = np.array([[rpm]])
    savemat(str(path), data)
    return path


def test_registry_follows_the_cwru_tables():
    reg = cwru.REGISTRY
    assert len(reg) == 64
    counts = {c: sum(r.fault_type == c for r in reg.values()) for c in CLASSES}
    assert counts == {"normal": 4, "outer_race": 28, "inner_race": 16, "ball": 16}
    cases = {97: ("Normal", 0, 0, 48000.0), 100: ("Normal", 0, 3, 48000.0), 105: ("IR", 7, 0, FS),
             108: ("IR", 7, 3, FS), 169: ("IR", 14, 0, FS), 212: ("IR", 21, 3, FS), 3001: ("IR", 28, 0, FS),
             118: ("B", 7, 0, FS), 188: ("B", 14, 3, FS), 222: ("B", 21, 0, FS), 3008: ("B", 28, 3, FS),
             130: ("OR@6", 7, 0, FS), 197: ("OR@6", 14, 0, FS), 237: ("OR@6", 21, 3, FS),
             144: ("OR@3", 7, 0, FS), 249: ("OR@3", 21, 3, FS), 156: ("OR@12", 7, 0, FS),
             258: ("OR@12", 21, 0, FS), 261: ("OR@12", 21, 3, FS)}
    for number, (code, mils, hp, fs) in cases.items():
        r = reg[number]
        assert (r.code, r.size_mils, r.load_hp, r.fs_hz) == (code, mils, hp, fs), number
    r = reg[234]
    assert r.speed_rpm == 1797.0 and r.size_mm == pytest.approx(0.5334) and r.position_deg == 0.0
    assert reg[246].position_deg == 90.0 and reg[258].position_deg == 180.0 and np.isnan(reg[105].position_deg)
    assert reg[106].speed_rpm == 1772.0 and reg[107].speed_rpm == 1750.0 and reg[108].speed_rpm == 1730.0
    assert reg[105].bearing == "cwru-6205-2rs" and reg[97].fault_end is None and reg[105].fault_end == "DE"
    assert reg[97].mat_key("DE") == "X097_DE_time" and reg[3001].rpm_key == "X3001RPM"
    assert reg[3001].channels == ("DE",) and reg[97].channels == ("DE", "FE")
    assert reg[171].npz_name == "1750_IR_14_DE12.npz" and reg[97].npz_name == "1797_Normal.npz"
    assert cwru.record_for_name("1772_OR@12_21_DE12.npz").number == 259
    assert cwru.record_for_name("3005.mat").number == 3005 and cwru.record_for_name("96.mat") is None
    json.dumps([r.to_dict() for r in reg.values()])  # plain JSON


def test_real_folder_maps_to_the_registry_with_checksums(cwru_dir):
    files = cwru.find_records(cwru_dir)
    names = {p.name for p in cwru_dir.glob("*.npz")}
    assert {f.path.name for f in files} == names and len(files) == 46
    for f in files:
        assert f.record.npz_name == f.path.name
        assert hashlib.sha256(f.path.read_bytes()).hexdigest() == cwru.NPZ_SHA256[f.path.name]
    sums = dict(line.split()[::-1] for line in (cwru_dir / "SHA256SUMS").read_text().splitlines() if line.strip())
    assert {k: v for k, v in sums.items() if k.endswith(".npz")} == cwru.NPZ_SHA256


def test_real_records_load_and_normal_is_resampled(cwru_dir):
    files = {f.record.number: f for f in cwru.find_records(cwru_dir, records=[97, 105, 3001])}
    assert sorted(files) == [97, 105, 3001]
    normal = files[97]
    assert cwru.channel_length(normal, "DE") == 243938
    x = cwru.load(normal, "DE", FS)
    assert x.dtype == np.float32 and len(x) == cwru.resampled_length(243938, 48000.0, FS) == 60985
    raw, _ = cwru.load_native(normal, "DE")
    assert abs(x.std() - raw.std()) / raw.std() < 0.1  # the healthy signal's energy lies below 6 kHz
    assert cwru.channel_length(files[105], "DE") == 121265 and len(cwru.load(files[105], "DE", FS)) == 121265
    assert cwru.channel_length(files[3001], "FE") is None  # 28 mil records have only DE
    src = cwru.CwruSource(cwru_dir, channel="FE", records=[105, 3001], warn=lambda m: None)
    assert src.skipped == ["1797_IR_28_DE12.npz"] and src.columns["cwru_record"].tolist() == [105]


def test_anti_alias_filter_on_the_48k_baseline(tmp_path):
    fs48 = 48000.0
    lo = write_mat(tmp_path / "97.mat", 97, n=48000, channels=("DE",), tone_hz=1000.0, fs=fs48)
    f = cwru.find_records(tmp_path)[0]
    x = cwru.load(f, "DE", FS)
    assert len(x) == 12000
    write_mat(lo, 97, n=48000, channels=("DE",), tone_hz=9000.0, fs=fs48)  # above the new Nyquist
    y = cwru.load(f, "DE", FS)
    assert np.std(x) > 0.65 and np.std(y) < 0.15  # 1 kHz kept (rms 0.707 + noise), 9 kHz removed


def test_mat_fixtures(tmp_path):
    write_mat(tmp_path / "130.mat", 130, n=30000, rpm=1796.0)
    write_mat(tmp_path / "105.mat", 105, key_number=999, rpm=None)  # variables of another number, no rpm
    write_mat(tmp_path / "1.mat", 1)  # not in the registry
    notes = []
    src = cwru.CwruSource(tmp_path, channel="DE", warn=notes.append)
    assert src.columns["cwru_record"].tolist() == [105, 130]
    assert src.columns["speed_rpm"].tolist() == [1797.0, 1796.0]  # nominal where the file has no rpm
    assert src.columns["fault_type"].tolist() == ["inner_race", "outer_race"]
    assert src.lengths.tolist() == [24000, 30000]
    assert any("1.mat: not in the CWRU registry" in n for n in notes)
    x, key = cwru.load_native(src.files[0], "DE")
    assert key == "X999_DE_time" and len(x) == 24000
    assert cwru.mat_key(["X105_DE_time", "X999_DE_time"], 105, "DE") == "X105_DE_time"
    with pytest.raises(ConfigError, match="several candidates"):
        cwru.mat_key(["X998_DE_time", "X999_DE_time"], 105, "DE")
    (tmp_path / "118.mat").write_bytes(b"not a mat file")
    with pytest.raises(ConfigError, match="118.mat: not a readable .mat file"):
        cwru.CwruSource(tmp_path, warn=lambda m: None)


def test_both_forms_of_one_record_use_the_mat(tmp_path, cwru_dir):
    (tmp_path / "1797_IR_7_DE12.npz").symlink_to(cwru_dir / "1797_IR_7_DE12.npz")
    write_mat(tmp_path / "105.mat", 105)
    notes = []
    files = cwru.find_records(tmp_path, warn=notes.append)
    assert [f.path.name for f in files] == ["105.mat"]
    assert notes == ["1797_IR_7_DE12.npz: record 105 is also in 105.mat, using 105.mat"]


def test_cwru_dataset_has_the_shard_interface(tmp_path, cwru_dir):
    from generator.ml.dataset import cwru_dataset

    (tmp_path / "1750_B_7_DE12.npz").symlink_to(cwru_dir / "1750_B_7_DE12.npz")
    write_mat(tmp_path / "156.mat", 156, n=10000)
    ds = cwru_dataset(tmp_path, channel="DE", window=2048, transform="order", meta=("cwru_record", "load_hp"))
    assert ds.channels == ("DE",) and ds.fs_hz == FS and ds.classes == CLASSES
    assert ds.records["cwru_record"].tolist() == [120, 156]
    assert ds.records["n_windows"].tolist() == [121556 // 2048, 10000 // 2048]
    s = ds[len(ds) - 1]
    assert set(s) == {"x", "y", "index", "record", "start", "cwru_record", "load_hp"}
    assert int(s["cwru_record"]) == 156 and int(s["record"]) == 1
    assert s["x"].shape == (1, 512) and int(s["y"]) == CLASSES.index("outer_race") and int(s["load_hp"]) == 0
    raw = ds.read_windows([0])[0, 0]
    ref = cwru.load(cwru.find_records(tmp_path)[0], "DE", FS)[:2048]
    np.testing.assert_array_equal(raw, ref)
    with pytest.raises(ConfigError, match="clashes with a sample key"):
        cwru_dataset(tmp_path, meta=("record",))
    with pytest.raises(ConfigError, match="unknown CWRU channel"):
        cwru_dataset(tmp_path, channel="XY")
    with pytest.raises(ConfigError, match="CWRU folder not found"):
        cwru_dataset(tmp_path / "missing")


def test_default_dir_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(cwru.ENV_DIR, str(tmp_path))
    assert cwru.default_dir() == tmp_path
    monkeypatch.delenv(cwru.ENV_DIR)
    assert cwru.default_dir() == Path(__file__).resolve().parents[1].parent / "shared" / "cwru"


def test_cwru_list(cwru_dir, capsys):
    assert main(["cwru", "list", str(cwru_dir)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"46 CWRU records in {cwru_dir}") and "1797_Normal.npz" in out
    assert main(["cwru", "list", "--registry"]) == 0
    assert "3008" in capsys.readouterr().out


# --- download against a local server ------------------------------------------------------------

class _Quiet(SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture()
def server(tmp_path):
    root = tmp_path / "served"
    root.mkdir()
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), partial(_Quiet, directory=str(root)))
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield root, f"http://127.0.0.1:{httpd.server_address[1]}/files"
    httpd.shutdown()
    httpd.server_close()


def test_download_verifies_and_writes_metadata(server, tmp_path, capsys):
    root, url = server
    (root / "files").mkdir()
    write_mat(root / "files" / "105.mat", 105, n=20000)
    write_mat(root / "files" / "97.mat", 97, n=48000, channels=("DE", "FE"))
    dest = tmp_path / "cwru"
    assert main(["cwru", "download", str(dest), "--records", "97,105", "--base-url", url]) == 0
    out = capsys.readouterr().out
    assert "105.mat: fetched" in out and "2 of 2 records verified" in out
    meta = json.loads((dest / METADATA_FILE).read_text())
    assert "no checksums" in meta["note"] and meta["source"] == url
    e = meta["records"]["105"]
    assert e["sha256"] == hashlib.sha256((root / "files" / "105.mat").read_bytes()).hexdigest()
    assert e["channels"] == {"DE": "X105_DE_time", "FE": "X105_FE_time", "BA": "X105_BA_time"}
    assert e["samples"] == 20000 and e["fault_type"] == "inner_race" and e["exact_key"] is True
    assert meta["records"]["97"]["fs_hz"] == 48000.0
    assert (dest / "105.mat").read_bytes() == (root / "files" / "105.mat").read_bytes()
    # present files are verified, not fetched again; the downloaded folder loads like any other
    assert main(["cwru", "download", str(dest), "--records", "105", "--base-url", url]) == 0
    assert "105.mat: present" in capsys.readouterr().out
    assert [f.record.number for f in cwru.find_records(dest)] == [97, 105]
    assert sorted(json.loads((dest / METADATA_FILE).read_text())["records"]) == ["105", "97"]


def test_download_failures_leave_nothing_behind(server, tmp_path, capsys):
    root, url = server
    (root / "files").mkdir()
    (root / "files" / "106.mat").write_bytes(b"<html>moved</html>")  # what a wrong URL tends to return
    write_mat(root / "files" / "107.mat", 107, channels=("FE",))  # no drive-end variable
    write_mat(root / "files" / "108.mat", 108, n=500)  # too short to be a record
    dest = tmp_path / "cwru"
    rc = main(["cwru", "download", str(dest), "--records", "106-109", "--base-url", url, "--timeout", "10"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "106.mat: FAILED (not a readable .mat file" in out
    assert "107.mat: FAILED (no X107_DE_time variable" in out
    assert "108.mat: FAILED (X108_DE_time has only 500 samples)" in out
    assert "failed: 106, 107, 108" in out  # 109 is not a drive-end fault record: range picks 106-108
    assert sorted(p.name for p in dest.iterdir()) == [METADATA_FILE]
    rc = main(["cwru", "download", str(dest), "--records", "105", "--base-url", url])
    assert rc == 1 and "105.mat: FAILED (HTTP Error 404" in capsys.readouterr().out


def test_download_bad_arguments(tmp_path, capsys):
    assert parse_records(None) == list(cwru.REGISTRY) and parse_records(["3001-3003"]) == [3001, 3002, 3003]
    for bad, msg in [("96", "--records 96: not in the CWRU registry"), ("abc", "--records abc: not a record number")]:
        assert main(["cwru", "download", str(tmp_path), "--records", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and msg in err
