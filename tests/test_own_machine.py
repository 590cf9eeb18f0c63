"""A user's own machine: the window rule, ``faultgen init`` (a sweep config and training options from a record
index and a bearing), the window warning of ``faultgen train``, ``faultgen export``, and the whole path
through the command line on a rig made for the test (tests/own_machine_rigs.py: another bearing, 51.2 kHz,
a foreign .mat layout), whose index ``faultgen index`` writes from the file names (class, defect size,
speed) and the files' own rates.

The indexes of the init tests are written as plain CSV (records of noise, one per class and speed)."""

from __future__ import annotations

import csv
import json
import math
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.io import savemat

from generator.bearing import PRESETS, Bearing
from generator.cli import main
from generator.errors import ConfigError
from generator.io.records import read_records
from generator.machine_setup import (MACHINE_RANGES, MACHINE_STATIC, MIN_FAULT_PERIODS, MIN_TURNS, envelope_bands,
                                     init, model_rate, window_rule)
from generator.ml.transforms import DEFAULT_BANDS

from fixtures import write_manifest, write_toy_corpus, write_toy_shard
from own_machine_rigs import RIGS, bearing_toml, index_args, write_rig

ROOT = Path(__file__).resolve().parents[1]


def one_line_error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("faultgen: error: "), err
    return err.strip()


# --- the window rule ---------------------------------------------------------------------------------------

def test_the_window_rule_in_closed_form():
    b = PRESETS["cwru-6205-2rs"]
    # CWRU: 4096 samples at 12 kHz are 9.8 turns at 1720 rpm; 8 turns = 0.279 s = 3349 samples; BSF (2.357 orders)
    # is the slowest line: 16 periods need 16 / (2.357 x 28.67 Hz) = 0.237 s, so the turns bind
    c = window_rule(12000.0, 1720.0, [b], window=4096)
    bsf = b.fault_frequencies(1720 / 60)["bsf_hz"]
    assert c.line == "BSF" and c.periods == pytest.approx(4096 / 12000 * bsf)
    assert c.turns == pytest.approx(4096 / 12000 * 1720 / 60)
    assert c.needed == math.ceil(MIN_TURNS / (1720 / 60) * 12000) == 3349
    assert c.suggested == 4096 and c.enough and c.problem() is None
    # the failure of a hand-edited template: 4096 samples at 51.2 kHz, 600 rpm: 0.08 s, 0.8 turns
    c = window_rule(51200.0, 600.0, [b], window=4096)
    assert c.turns == pytest.approx(0.8) and not c.enough
    assert c.needed == math.ceil(8 / 10 * 51200) == 40960 and c.suggested == 40960
    assert c.problem() == ("window of 4096 samples at 51200 Hz = 0.08 s holds 0.8 shaft turns at 600 rpm and 1.89 "
                           "periods of BSF; at least 8 turns and 16 periods are needed to resolve the fault lines: "
                           "use --window 40960 (faultgen init writes it in the training options)")
    # a bearing whose slowest line lies below 2 orders: the periods bind (BSF = d_m / 2D (1 - gamma^2) = 0.75 x)
    fat = Bearing("fat", n_balls=5, ball_diameter_mm=20.0, pitch_diameter_mm=40.0, outer_diameter_mm=70.0,
                  inner_diameter_mm=10.0)
    c = window_rule(10000.0, 600.0, [fat])
    assert fat.fault_frequencies(10.0)["bsf_hz"] == pytest.approx(7.5)
    assert c.line == "BSF" and c.needed == math.ceil(MIN_FAULT_PERIODS / 7.5 * 10000) == 21334
    assert c.suggested == 21504 == 21 * 1024 and c.periods >= MIN_FAULT_PERIODS
    # without a bearing: the turns alone
    assert window_rule(10000.0, 600.0).line is None and window_rule(10000.0, 600.0).needed == 8000
    with pytest.raises(ConfigError, match="positive rate and speed"):
        window_rule(12000.0, 0.0)


def test_model_rate_and_envelope_bands():
    assert model_rate([51200.0, 51200.0]) == (25600.0, 2)
    assert model_rate([48000.0, 96000.0]) == (24000.0, 2)
    assert model_rate([12000.0, 48000.0]) == (12000.0, 1)
    assert model_rate([100000.0]) == (25000.0, 4)
    assert envelope_bands(12000.0) == [list(b) for b in DEFAULT_BANDS]  # CWRU's, unchanged
    bands = envelope_bands(25600.0)
    assert bands[0] == [500.0, 1500.0] and bands[-1][1] == 12400.0 and bands[-1][1] < 25600 / 2
    assert all(b[0] == a[1] for a, b in zip(bands, bands[1:]))


def test_the_machine_ranges_are_the_templates():
    """init draws what configs/template_sim2real.toml draws (the CWRU corpus without its bearing and rate)."""
    template = tomllib.loads((ROOT / "configs" / "template_sim2real.toml").read_text())
    cwru = tomllib.loads((ROOT / "configs" / "cwru_sim2real.toml").read_text())

    def flat(table):
        return {f"{s}.{k}": v for s, keys in table.items() if isinstance(keys, dict) for k, v in keys.items()}

    swept = flat({k: v for k, v in template["sweep"].items() if k != "cases"})
    rate_keys = {"transfer.resonance_hz", "acquisition.lowpass_hz", "background.emi_hz", "operating.speed_rpm"}
    assert set(swept) - rate_keys == set(MACHINE_RANGES)
    assert {k: swept[k] for k in MACHINE_RANGES} == MACHINE_RANGES
    static = flat(template["static"])
    for key, value in MACHINE_STATIC.items():
        assert static.get(key, flat(cwru["static"]).get(key)) == value, key  # model.dt_s: the CWRU corpus's
    # at 12 kHz the rate-dependent ranges are about the CWRU corpus's (5.0-5.8 kHz, 3.5-5.5 kHz)
    cw = flat({k: v for k, v in cwru["sweep"].items() if k != "cases"})
    from generator.machine_setup import _rate_range
    for key in ("acquisition.lowpass_hz", "background.emi_hz"):
        assert _rate_range(key, 12000.0)["uniform"] == pytest.approx(cw[key]["uniform"], rel=0.01), key


# --- init ----------------------------------------------------------------------------------------------------

def write_noise_rig(folder: Path, rows, seconds: float = 1.0) -> Path:
    """Records of noise (init reads only their headers) in a .mat struct, and their index; rows: (label, rpm, fs)."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    out = []
    for i, (label, rpm, fs) in enumerate(rows):
        name = f"rec{i}"
        savemat(folder / f"{name}.mat", {name: {"acc": rng.standard_normal((int(seconds * fs), 1)), "rate": fs}})
        out.append([f"{name}.mat", label, f"{fs:g}", f"{rpm:g}", f"{name}.acc"])
    with open(folder / "index.csv", "w", newline="") as fh:
        csv.writer(fh).writerows([["path", "label", "fs_hz", "speed_rpm", "variable"]] + out)
    return folder / "index.csv"


def test_init_writes_a_sweep_config_and_training_options_from_the_index(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    index = write_noise_rig(tmp_path / "rig", [("normal", 600, 51200.0), ("outer_race", 900, 51200.0),
                                               ("inner_race", 1500, 51200.0)], seconds=2.0)
    (tmp_path / "bearing.toml").write_text(bearing_toml("rig_a"))
    assert main(["init", "--index", str(index), "--bearing", "bearing.toml", "--out", "m.toml",
                 "--records", "7"]) == 0
    out = capsys.readouterr().out
    sweep = tomllib.loads(Path("m.toml").read_text())
    train = tomllib.loads(Path("m.train.toml").read_text())["train"]
    static, swept = sweep["static"], sweep["sweep"]
    assert {k: static["bearing"][k] for k in RIGS["rig_a"]["bearing"]} == pytest.approx(RIGS["rig_a"]["bearing"])
    assert static["signal"]["fs_hz"] == 25600  # 51.2 kHz / 2
    assert swept["operating"]["speed_rpm"] == {"uniform": [570, 1575]}  # 600-1500, 5 % wider
    assert swept["acquisition"]["lowpass_hz"] == {"uniform": [round(0.417 * 25600), round(0.483 * 25600)]}
    assert [c["fault"]["type"] for c in swept["cases"]] == ["none", "outer_race", "inner_race"]  # no ball: none
    assert sweep["records"] == 7
    b = Bearing("a", inner_diameter_mm=40.0, **RIGS["rig_a"]["bearing"])
    rule = window_rule(25600.0, 570.0, [b])
    assert train["window"] == rule.suggested == 22528 and rule.turns >= MIN_TURNS
    assert static["signal"]["duration_s"] == pytest.approx(math.ceil(2.9 * 22528 / 25600 * 10) / 10)
    assert train["classes"] == ["normal", "outer_race", "inner_race"]
    assert train["transform"] == [{"name": "envorder", "bands": envelope_bands(25600.0)}]
    assert "window: 22528 samples" in out and "faultgen sweep m.toml" in out and "--config m.train.toml" in out
    # the training options are faultgen train's, the sweep config is a sweep's
    from generator.ml.options import resolve
    cfg = resolve(config_file="m.train.toml")
    assert cfg.window == 22528 and cfg.classes == ["normal", "outer_race", "inner_race"]
    assert main(["sweep", "m.toml", "--dry-run"]) == 0
    assert "21 records (normal 7, outer_race 7, inner_race 7)" in capsys.readouterr().out
    # a preset named in the index's bearing column, the machine's 12 kHz: the CWRU corpus's rate, window, bands
    index = write_noise_rig(tmp_path / "cw", [("ball", 1730, 12000.0), ("normal", 1797, 12000.0)])
    text = index.read_text().splitlines()
    index.write_text("\n".join([text[0] + ",bearing"] + [t + ",cwru-6205-2rs" for t in text[1:]]) + "\n")
    setup = init(index, out="cw.toml")
    assert setup.fs_hz == 12000.0 and setup.window.window == 4096 and setup.duration_s == 1.0
    doc = tomllib.loads(Path("cw.toml").read_text())
    assert doc["static"]["bearing"] == {"preset": "cwru-6205-2rs"}
    assert tomllib.loads(Path("cw.train.toml").read_text())["train"] == {"window": 4096,
                                                                       "classes": ["normal", "ball"]}


def test_init_refuses_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    index = write_noise_rig(tmp_path / "rig", [("normal", 600, 51200.0), ("inner_race", 1500, 51200.0)], seconds=0.5)
    args = ["init", "--index", str(index), "--out", "m.toml"]
    assert "no bearing column to read the bearing from: give --bearing" in one_line_error(capsys, args)
    err = one_line_error(capsys, args + ["--bearing", "cwru-6205-2rs"])
    rule = window_rule(25600.0, 570.0, [PRESETS["cwru-6205-2rs"]])
    assert (f"row 2 (rec0.mat): 12800 samples at the model rate 25600 Hz, shorter than one window of the window rule "
            f"({rule.describe()}; at least 8 turns at the slowest speed): give longer records") in err
    assert not Path("m.toml").exists() and not Path("m.train.toml").exists()  # nothing half-written
    assert "neither a preset" in one_line_error(capsys, args + ["--bearing", "nosuch.toml"])
    assert "--records 0: must be an integer >= 1" in one_line_error(capsys, args + ["--bearing", "cwru-6205-2rs",
                                                                               "--records", "0"])
    index.write_text(index.read_text().replace("inner_race", "spalled"))
    assert "row 3 (rec1.mat): label 'spalled' is not one of" in one_line_error(capsys, args + ["--bearing",
                                                                                               "cwru-6205-2rs"])
    index.write_text(index.read_text().replace("spalled", "normal"))
    assert "only normal to learn" in one_line_error(capsys, args + ["--bearing", "cwru-6205-2rs"])
    # a --bearing that contradicts the index's bearing column: the corpus would be of another bearing
    index = write_noise_rig(tmp_path / "rig2", [("normal", 600, 51200.0), ("inner_race", 1500, 51200.0)], seconds=4)
    rows = index.read_text().splitlines()
    index.write_text("\n".join([rows[0] + ",bearing"] + [r + ",cwru-6203-2rs" for r in rows[1:]]) + "\n")
    err = one_line_error(capsys, ["init", "--index", str(index), "--out", "m.toml", "--bearing", "cwru-6205-2rs"])
    assert err.startswith("faultgen: error: --bearing cwru-6205-2rs (9 balls of 7.94 mm") and \
        "names bearing cwru-6203-2rs (8 balls of 6.746 mm" in err and "the corpus would be of another bearing" in err
    assert not Path("m.toml").exists()


def test_init_keeps_the_files_one_may_have_edited_unless_told(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    index = write_noise_rig(tmp_path / "rig", [("normal", 600, 51200.0), ("inner_race", 1500, 51200.0)], seconds=4)
    args = ["init", "--index", str(index), "--out", "m.toml", "--bearing", "cwru-6205-2rs"]
    assert main(args) == 0
    capsys.readouterr()
    Path("m.train.toml").write_text(Path("m.train.toml").read_text() + "# my edit\n")
    edited = {p: Path(p).read_bytes() for p in ("m.toml", "m.train.toml")}
    err = one_line_error(capsys, args)
    assert err.strip() == "faultgen: error: --out m.toml: exists (it may hold your edits); --overwrite replaces it"
    Path("m.toml").unlink()
    assert "--train-out m.train.toml: exists" in one_line_error(capsys, args)
    assert not Path("m.toml").exists() and Path("m.train.toml").read_bytes() == edited["m.train.toml"]
    assert main(args + ["--overwrite"]) == 0
    assert Path("m.toml").read_bytes() == edited["m.toml"] and b"# my edit" not in Path("m.train.toml").read_bytes()


def test_train_warns_about_a_window_that_breaks_the_rule(tmp_path, capsys):
    corpus = write_toy_corpus(tmp_path / "c", n_per_class=1, length=4096 * 3, fs_hz=51200.0, speeds_rpm=(600.0,))
    (tmp_path / "t.toml").write_text("[train]\nepochs = 1\nmembers = 1\nwindows_per_record = 1\n")
    assert main(["train", "--data", str(corpus), "--out", str(tmp_path / "m.pt"), "--config", str(tmp_path / "t.toml"),
                 "--quiet"]) == 0
    warns = [ln for ln in capsys.readouterr().err.splitlines() if "shaft turns" in ln]
    assert warns == ["faultgen: warning: window of 4096 samples at 51200 Hz = 0.08 s holds 0.8 shaft turns at 600 rpm "
                     "and 1.89 periods of BSF; at least 8 turns and 16 periods are needed to resolve the fault lines: "
                     "use --window 40960 (faultgen init writes it in the training options)"]
    # the window of the rule: no warning; the plain recipe (normalised raw windows, no spectrum): not checked
    corpus2 = write_toy_corpus(tmp_path / "c2", n_per_class=1, length=41984, fs_hz=51200.0, speeds_rpm=(600.0,))
    for extra in (["--window", "40960"], ["--recipe", "plain", "--epochs", "1"]):
        assert main(["train", "--data", str(corpus2), "--out", str(tmp_path / "m2.pt"), "--config",
                     str(tmp_path / "t.toml"), "--quiet"] + extra) == 0
        assert "shaft turns" not in capsys.readouterr().err


# --- export ----------------------------------------------------------------------------------------------------

def test_export_npz_and_parquet_hold_the_corpus(tmp_path, capsys):
    folder = tmp_path / "c"
    folder.mkdir()
    shards = [write_toy_shard(folder / f"shard-0000{i}.h5", n_per_class=1, length=600, seed=i) for i in range(2)]
    write_manifest(folder, shards)
    recs = [read_records(s) for s in shards]
    assert main(["export", str(folder), "--format", "npz", "--out", str(tmp_path / "c.npz")]) == 0
    assert "wrote" in capsys.readouterr().out
    with np.load(tmp_path / "c.npz", allow_pickle=False) as z:
        assert np.array_equal(z["signal"], np.concatenate([r["signal"] for r in recs]))
        assert z["signal"].dtype == np.float32 and z["label"].tolist() == sum((r["label"].tolist() for r in recs), [])
        assert z["classes"].tolist() == list(recs[0]["classes"]) and z["channels"].tolist() == ["x", "y"]
        assert float(z["fs_hz"]) == 12000.0
        assert np.array_equal(z["params/speed_rpm"], np.concatenate([r["params"]["speed_rpm"] for r in recs]))
        assert z["params/fault_type"].tolist() == sum((r["params"]["fault_type"].tolist() for r in recs), [])
    first = (tmp_path / "c.npz").read_bytes()
    assert main(["export", str(folder), "--out", str(tmp_path / "again.npz")]) == 0  # the suffix names the format
    assert (tmp_path / "again.npz").read_bytes() == first  # the same corpus, the same bytes
    assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in zipfile.ZipFile(tmp_path / "c.npz").infolist())

    pq = pytest.importorskip("pyarrow.parquet")
    assert main(["export", str(folder), "--format", "parquet", "--out", str(tmp_path / "c.parquet")]) == 0
    table = pq.read_table(tmp_path / "c.parquet")
    assert table.num_rows == 8 and table.column("label").to_pylist() == z_labels(recs)
    assert table.column("class").to_pylist() == [recs[0]["classes"][i] for i in z_labels(recs)]
    x = np.array(table.column("signal_y").to_pylist(), dtype=np.float32)
    assert np.array_equal(x, np.concatenate([r["signal"][:, 1, :] for r in recs]))
    assert table.column("speed_rpm").to_pylist() == np.concatenate([r["params"]["speed_rpm"] for r in recs]).tolist()
    meta = table.schema.metadata
    assert json.loads(meta[b"faultgen.channels"]) == ["x", "y"] and float(meta[b"faultgen.fs_hz"]) == 12000.0


def z_labels(recs):
    return sum((r["label"].tolist() for r in recs), [])


def test_export_refuses_an_unverified_or_unfinished_corpus(tmp_path, capsys):
    folder = write_toy_corpus(tmp_path / "c", n_per_class=1, length=600)
    out = tmp_path / "c.npz"
    shard = folder / "shard-00000.h5"
    data = bytearray(shard.read_bytes())
    data[-100] ^= 0xFF
    shard.write_bytes(bytes(data))
    err = one_line_error(capsys, ["export", str(folder), "--out", str(out)])
    assert "corrupted: shard-00000.h5 (sha256 differs from the manifest)" in err and not out.exists()
    folder = tmp_path / "u"
    folder.mkdir()
    write_manifest(folder, [write_toy_shard(folder / "shard-00000.h5", n_per_class=1, length=600)], complete=False,
                   records_planned=12)
    assert "incomplete" in one_line_error(capsys, ["export", str(folder), "--out", str(out)]) and not out.exists()
    assert "no such corpus folder" in one_line_error(capsys, ["export", str(tmp_path / "none"), "--out", str(out)])
    assert "names neither" in one_line_error(capsys, ["export", str(folder), "--out", str(tmp_path / "c.csv")])
    err = one_line_error(capsys, ["export", str(folder), "--format", "npz", "--out", str(tmp_path / "c.parquet")])
    assert "a .parquet name for --format npz" in err and not (tmp_path / "c.parquet").exists()


# --- the whole path ----------------------------------------------------------------------------------------------

PATH_MACRO = 0.9


@pytest.mark.slow
def test_the_whole_path_on_a_rig_through_the_command_line(tmp_path, monkeypatch, capsys):
    """Rig A (tests/own_machine_rigs.py: a 6308-size bearing at 51.2 kHz, one struct of its own name per .mat
    file with the rate inside, no ball faults) at 1000 and 1500 rpm, then only faultgen commands: index (from
    the file names), init (40 records per class), sweep, train (its options, 6 epochs and 2 members instead of
    12 and 6), evaluate --index.  Measured: window macro 1.000 (2026-12-25, this machine); the bar is 0.9."""
    monkeypatch.chdir(tmp_path)
    truth = write_rig("rig_a", "rig", seconds=2.0, speeds=[1000, 1500], sizes=[0.4])
    assert {r["label"] for r in truth} == {"normal", "outer_race", "inner_race"}
    assert not Path("rig/index.csv").exists()

    def run(*argv):
        rc = main(list(argv))
        out, err = capsys.readouterr()
        assert rc == 0, err
        return out, err

    # the index, from the names and the files: every record's class, speed, rate, struct field, unit and specimen
    _, err = run(*index_args("rig_a", "rig", "rig/index.csv"))
    assert err.startswith(f"{len(truth)} records (") and err.rstrip().endswith("-> rig/index.csv"), err
    with open("rig/index.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    key = ("path", "label", "fs_hz", "speed_rpm", "variable", "scale", "group")
    got = sorted(tuple(r[k] if k in ("path", "label", "variable", "group") else float(r[k]) for k in key)
                 for r in rows)
    assert got == sorted(tuple(t[k] for k in key) for t in truth)
    assert {r["bearing"] for r in rows} == {"bearing.toml"} and {r["severity"] for r in rows} == {"000", "040"}

    out, _ = run("init", "--index", "rig/index.csv", "--bearing", "rig/bearing.toml", "--out", "rig.toml",
                 "--records", "40")
    assert "model rate: 25600 Hz" in out
    run("sweep", "rig.toml", "--out", "corpus", "--jobs", "2", "--quiet")
    _, err = run("train", "--data", "corpus", "--config", "rig.train.toml", "--set", "epochs=6", "--set", "members=2",
                 "--out", "rig.pt", "--quiet", "--threads", "1")
    assert "shaft turns" not in err  # init's window keeps the rule
    out, err = run("evaluate", "--model", "rig.pt", "--index", "rig/index.csv", "--json", "rig.json")
    assert "faultgen: warning" not in err  # every record inside the training domain
    res = json.loads(Path("rig.json").read_text())
    assert [p["fs_native_hz"] for p in res["per_record"]] == [51200.0] * len(rows)
    assert sum(p["windows"] for p in res["per_record"]) > 0
    print(f"whole_path_window_macro={res['macro_accuracy']:.3f} record_accuracy={res['record_accuracy']:.3f}")
    assert res["macro_accuracy"] >= PATH_MACRO, res["per_class"]
