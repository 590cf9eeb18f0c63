"""``faultgen index DIR --pattern ...`` and :func:`generator.realdata.folder.index_folder`: the record index of a
rig that is not CWRU, from records written here in foreign layouts (a .mat struct with its own field names
and a rate field, one variable name per file, MATLAB v7.3, .wav, .npz, nested folders)."""

from __future__ import annotations

import csv
from pathlib import Path

import h5py
import numpy as np
import pytest
from scipy.io import savemat, wavfile

from generator.cli import main
from generator.errors import ConfigError
from generator.realdata import index_folder
from generator.realdata.index import G, read_index
from generator.realdata.readers import file_speed
from generator.realdata.source import IndexSource

FS = 51200.0


def sig(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal(n)


def write_mat73(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """A MATLAB v7.3 file as MATLAB writes one: HDF5 behind a 512-byte header, vectors stored [1, n]."""
    with h5py.File(path, "w", userblock_size=512) as f:
        for name, x in arrays.items():
            x = np.asarray(x, dtype=np.float64)
            f.create_dataset(name.replace(".", "/"), data=x[None, :] if x.ndim == 1 else x).attrs[
                "MATLAB_class"] = np.bytes_("double")
    with open(path, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: test HDF5 schema 1.00 .".ljust(116))


@pytest.fixture()
def rig_a(tmp_path) -> Path:
    """Rig A: MATLAB files named LABEL+SEVERITY_SPEED, each a struct with its own field names and a rate
    field (and one file per variable name), no ball faults; a v7.3 file; a note that is no record."""
    d = tmp_path / "rigA"
    d.mkdir()
    savemat(d / "IR007_600.mat", {"meas": {"vib": sig(6000, 1)[:, None], "Fs": np.array([[FS]]), "rpm": 600.0}})
    savemat(d / "IR014_1200.mat", {"meas": {"vib": sig(6000, 2)[:, None], "Fs": np.array([[FS]])}})
    savemat(d / "OR007_600.mat", {"OR007_600_acc": sig(6000, 3)[:, None], "fs": FS})  # its own variable name
    write_mat73(d / "OR014_1200.mat", {"rec.signal": sig(6000, 4), "rec.sampling_rate": np.array([FS])})
    savemat(d / "N000_600.mat", {"healthy_run": sig(6000, 5)[:, None]})  # no rate in this one
    (d / "README.txt").write_text("rig A, accelerometer in g\n")  # .txt is a record format: listed as unmatched
    return d


@pytest.fixture()
def rig_b(tmp_path) -> Path:
    """Rig B: nested folders CLASS/SPEED/*.wav|*.npz, no healthy record."""
    d = tmp_path / "rigB"
    for i, (cls, speed) in enumerate([("inner", 900), ("inner", 1500), ("ball", 900), ("outer", 1500)]):
        (d / cls / str(speed)).mkdir(parents=True, exist_ok=True)
        x = (sig(8000, 10 + i) * 3000).astype(np.int16)
        if i % 2:
            wavfile.write(d / cls / str(speed) / "run1.wav", 48000, x)
        else:
            np.savez(d / cls / str(speed) / "run1.npz", acc=x.astype(np.float64), fs_hz=np.array(48000.0))
    return d


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _one_line_error(capsys, rc, text):
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("faultgen: error: ") and text in err, err


A_ARGS = ["--pattern", "{label}{severity}_{speed_rpm}.mat", "--label", "IR=inner_race", "--label", "OR=outer_race",
          "--label", "N=normal", "--unit", "g", "--bearing", "cwru-6205-2rs", "--group", "{label}_{severity}"]


def test_index_of_a_rig_from_file_name_patterns(rig_a, tmp_path, capsys):
    out = tmp_path / "a.csv"
    assert main(["index", str(rig_a), *A_ARGS, "--fs-hz", str(FS), "--out", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == ["faultgen: note: 1 record file matched no pattern: README.txt",
                   f"5 records (inner_race 2, normal 1, outer_race 2) -> {out}"], err
    rows = _rows(out)
    assert list(rows[0]) == ["path", "label", "fs_hz", "speed_rpm", "variable", "channel", "scale", "group", "bearing",
                             "severity"]
    got = [(r["path"], r["label"], float(r["fs_hz"]), float(r["speed_rpm"]), r["variable"], r["group"], r["severity"])
           for r in rows]
    assert got == [("rigA/IR007_600.mat", "inner_race", FS, 600.0, "meas.vib", "inner_race_007", "007"),
                   ("rigA/IR014_1200.mat", "inner_race", FS, 1200.0, "meas.vib", "inner_race_014", "014"),
                   ("rigA/N000_600.mat", "normal", FS, 600.0, "healthy_run", "normal_000", "000"),
                   ("rigA/OR007_600.mat", "outer_race", FS, 600.0, "OR007_600_acc", "outer_race_007", "007"),
                   ("rigA/OR014_1200.mat", "outer_race", FS, 1200.0, "rec.signal", "outer_race_014", "014")]
    assert {(float(r["scale"]), r["bearing"]) for r in rows} == {(G, "cwru-6205-2rs")}
    idx = read_index(out)  # what every command reads: the rows load, at the file's own rate
    src = IndexSource(idx)
    src.load_all()
    assert src.n_records == 5 and src.fs_hz == FS and idx.rows[0].extra["severity"] == 7
    np.testing.assert_allclose(src.signal(0)[0], (sig(6000, 1) * G).astype(np.float32), rtol=1e-6)


def test_the_python_function_returns_the_rows_the_command_writes(rig_a, tmp_path):
    out = tmp_path / "a.csv"
    idx = index_folder(rig_a, ["{label}{severity}_{speed_rpm}.mat"], labels={"IR": "inner_race", "OR": "outer_race",
                                                                             "N": "normal"},
                       fs_hz=FS, unit="g", bearing="cwru-6205-2rs", out=out)
    assert [r.path for r in idx.rows] == [r.path.removeprefix("rigA/") for r in read_index(out).rows]
    assert idx.base == rig_a.resolve() and IndexSource(idx).n_records == 5
    assert main(["index", str(rig_a), *A_ARGS[:-2], "--fs-hz", str(FS), "--out", str(tmp_path / "b.csv")]) == 0
    assert (tmp_path / "b.csv").read_bytes() == out.read_bytes()


def test_nested_folders_several_patterns_and_rates_from_the_files(rig_b, tmp_path, capsys):
    out = rig_b / "index.csv"  # inside the folder: not listed as a record of it
    assert main(["index", str(rig_b), "--pattern", "{label:inner|outer}/{speed_rpm}/*.wav",
                 "--pattern", "{label}/{speed_rpm}/*", "--label", "inner=inner_race", "--label", "outer=outer_race",
                 "--channel", "acc_x", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "matched no pattern" not in err, err
    rows = _rows(out)
    assert [(r["path"], r["label"], r["fs_hz"], r["speed_rpm"], r["variable"], r["channel"]) for r in rows] == [
        ("ball/900/run1.npz", "ball", "48000.0", "900.0", "acc", "acc_x"),
        ("inner/1500/run1.wav", "inner_race", "48000.0", "1500.0", "0", "acc_x"),
        ("inner/900/run1.npz", "inner_race", "48000.0", "900.0", "acc", "acc_x"),
        ("outer/1500/run1.wav", "outer_race", "48000.0", "1500.0", "0", "acc_x")]
    assert IndexSource(out).n_records == 4
    assert main(["index", str(rig_b), "--pattern", "**/{label}/{speed_rpm}/run1.npz", "--label",
                 "inner=inner_race"]) == 0  # to stdout
    printed = capsys.readouterr()
    assert printed.out.count("\n") == 3 and str(rig_b.resolve() / "ball/900/run1.npz") in printed.out
    assert "2 record files matched no pattern: inner/1500/run1.wav, outer/1500/run1.wav" in printed.err


def test_a_rate_that_contradicts_the_file_is_refused_naming_both(rig_a, rig_b, tmp_path, capsys):
    """A typo (5120 for 51200) against the rate the file states: refused before anything is written."""
    out = tmp_path / "a.csv"
    _one_line_error(capsys, main(["index", str(rig_a), *A_ARGS, "--fs-hz", "5120", "--out", str(out)]),
                    f"{rig_a / 'IR007_600.mat'}: fs_hz 5120 from --fs-hz, but the file is sampled at 51200 Hz "
                    "(meas.Fs in the file)")
    _one_line_error(capsys, main(["index", str(rig_b), "--pattern", "{label}/{speed_rpm}/*", "--label",
                                  "inner=inner_race", "--label", "outer=outer_race", "--fs-hz", "44100"]),
                    f"{rig_b / 'ball/900/run1.npz'}: fs_hz 44100 from --fs-hz, but the file is sampled at 48000 Hz")
    (rig_b / "ball/900/run1.npz").unlink()
    _one_line_error(capsys, main(["index", str(rig_b), "--pattern", "{label}/{speed_rpm}/*", "--label",
                                  "inner=inner_race", "--label", "outer=outer_race", "--fs-hz", "44100"]),
                    f"{rig_b / 'inner/1500/run1.wav'}: fs_hz 44100 from --fs-hz, but the file is sampled at 48000 "
                    "Hz (the .wav header)")
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))


@pytest.mark.parametrize("args, text", [
    (["--pattern", "{label}{severity}_{speed_rpm}.mat", "--fs-hz", "51200"],
     "labels 'IR' (IR007_600.mat), 'N' (N000_600.mat), 'OR' (OR007_600.mat) not one of normal, outer_race, "
     "inner_race, ball: map each to a class with --label NAME=CLASS (--label IR=...)"),
    (A_ARGS, "N000_600.mat: the file states no sample rate: give --fs-hz (or an {fs_hz} field)"),
    (["--pattern", "{label}-{speed_rpm}.wav"], "no file matches --pattern {label}-{speed_rpm}.wav (6 record files"),
    (["--pattern", "{label{x}}.mat"], "--pattern {label{x}}.mat: "),
    (["--pattern", "{1abc}.mat"], "--pattern {1abc}.mat: {1abc} is not a field"),
    (["--pattern", "{kind}{severity}_{speed_rpm}.mat", "--fs-hz", "51200"], "gives no label (a {label} field"),
    (["--pattern", "{lable}{severity}_{speed_rpm}.mat", "--fs-hz", "51200"],
     "--pattern {lable}{severity}_{speed_rpm}.mat: {lable} is an extra column, not the label (did you mean {label}?)"),
    ([*A_ARGS, "--fs-hz", "1e-300"], "--fs-hz: 1e-300 is outside the physical range (100 to 1e+08 Hz)"),
    ([*A_ARGS[:8], "--scale", "1e40", "--fs-hz", "51200"], "--scale: 1e+40 is outside the physical range"),
    ([*A_ARGS, "--fs-hz", "51200", "--label", "B=crack"], "--label B=crack: 'crack' is not one of normal"),
    ([*A_ARGS, "--fs-hz", "51200", "--unit", "V"], "--unit V: one of m/s^2"),
    ([*A_ARGS[:10], "--bearing", "nosuch", "--fs-hz", "51200"], "--bearing: bearing 'nosuch' is neither a preset"),
    ([*A_ARGS[:-2], "--group", "{load}", "--fs-hz", "51200"], "--group '{load}' names the field 'load'"),
])
def test_refusals_are_one_line_and_write_nothing(rig_a, tmp_path, capsys, args, text):
    out = tmp_path / "a.csv"
    _one_line_error(capsys, main(["index", str(rig_a), *args, "--out", str(out)]), text)
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))


def test_scale_and_unit_exclude_each_other(rig_a, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["index", str(rig_a), *A_ARGS, "--scale", "2"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1 and "--scale: not allowed with argument --unit" in err, err


def test_a_file_with_several_signals_needs_a_variable(tmp_path, capsys):
    d = tmp_path / "rig"
    d.mkdir()
    savemat(d / "IR_600.mat", {"X001_DE": sig(4000, 1)[:, None], "X001_FE": sig(4000, 2)[:, None]})
    args = ["index", str(d), "--pattern", "{label}_{speed_rpm}.mat", "--label", "IR=inner_race", "--fs-hz", "12000"]
    _one_line_error(capsys, main(args), "IR_600.mat: holds several signals (X001_DE, X001_FE): name one in the "
                                        "index's variable column; give --variable")
    assert main(args + ["--variable", "X001_FE"]) == 0
    assert capsys.readouterr().out.splitlines()[1].split(",")[4] == "X001_FE"
    _one_line_error(capsys, main(args + ["--variable", "X{record}_DE"]), "names the field 'record'")
    (d / "IR_600.mat").rename(d / "IR_001_600.mat")
    assert main(["index", str(d), "--pattern", "{label}_{record}_{speed_rpm}.mat", "--label", "IR=inner_race",
                 "--fs-hz", "12000", "--variable", "X{record}_DE"]) == 0
    line = capsys.readouterr().out.splitlines()[1].split(",")
    assert (line[4], line[-1]) == ("X001_DE", "001")


def test_the_cwru_index_writer_shares_the_publishing(tmp_path):
    """``faultgen cwru index --out`` and ``faultgen index --out`` write through one function: relative paths,
    absolute on stdout, bearing files rebased to the index's folder."""
    from generator.realdata.index import IndexRow, RecordIndex, index_text, publish_index

    (tmp_path / "recs").mkdir()
    np.save(tmp_path / "recs" / "a.npy", sig(3000, 0))
    (tmp_path / "recs" / "b.toml").write_text("[bearing]\npreset = 'cwru-6205-2rs'\n")
    idx = RecordIndex([IndexRow("a.npy", "ball", 12000.0, 1797.0, bearing="b.toml")], tmp_path / "recs")
    publish_index(idx, tmp_path / "out" / "i.csv")
    text = (tmp_path / "out" / "i.csv").read_text()
    assert text.splitlines()[1].startswith("../recs/a.npy,ball,12000.0,1797.0,,,1.0,,../recs/b.toml")
    assert IndexSource(tmp_path / "out" / "i.csv").bearings[0].name == "cwru-6205-2rs"
    assert str(tmp_path / "recs" / "a.npy") in index_text(idx)


def test_an_index_the_writer_cannot_describe_names_the_file(tmp_path):
    d = tmp_path / "rig"
    d.mkdir()
    (d / "IR_600.npz").write_bytes(b"not a zip file")
    with pytest.raises(ConfigError, match=r"IR_600.npz: not a readable .npz file"):
        index_folder(d, ["{label}_{speed_rpm}.npz"], labels=["IR=inner_race"], fs_hz=12000)
    with pytest.raises(ConfigError, match=r"no such folder"):
        index_folder(d / "nowhere", ["*.npz"])


def test_speed_from_the_file_and_labels_given_together(tmp_path, capsys):
    """A speed no pattern gives is the file's own (a number named like rpm beside the signal, as CWRU's
    X097RPM); --label takes several pairs at once."""
    d = tmp_path / "rig"
    d.mkdir()
    savemat(d / "IR_a.mat", {"meas": {"vib": sig(4000, 1)[:, None], "rpm": 1480.0, "fs": 20000.0}, "X1RPM": 999.0})
    savemat(d / "OR_b.mat", {"X097_DE_time": sig(4000, 2)[:, None], "X097RPM": 1796.0})
    args = ["index", str(d), "--pattern", "{label}_*.mat", "--label", "IR=inner_race", "OR=outer_race",
            "--fs-hz", "20000"]
    assert main(args) == 0
    rows = [ln.split(",") for ln in capsys.readouterr().out.splitlines()[1:]]
    assert [(r[1], r[3], r[4]) for r in rows] == [("inner_race", "1480.0", "meas.vib"),
                                                  ("outer_race", "1796.0", "X097_DE_time")]
    savemat(d / "OR_b.mat", {"X097_DE_time": sig(4000, 2)[:, None]})
    _one_line_error(capsys, main(args), f"{d / 'OR_b.mat'}: no speed (a {{speed_rpm}} field in --pattern")
    # a speed given beside one the file states: within 5 % it is the given one, else refused naming both
    _one_line_error(capsys, main(args + ["--speed-rpm", "1750"]), f"{d / 'IR_a.mat'}: speed_rpm 1750 from --speed-rpm, "
                    "but the file states 1480 rpm (meas.rpm in the file), more than 5% apart")
    assert main(args + ["--speed-rpm", "1500"]) == 0
    assert [ln.split(",")[3] for ln in capsys.readouterr().out.splitlines()[1:]] == ["1500.0", "1500.0"]
    assert file_speed(d / "IR_a.mat", "meas.vib") == (1480.0, "meas.rpm in the file")
    assert file_speed(d / "IR_a.mat", "X1RPM") == (999.0, "X1RPM in the file")
    (d / "IR_a.mat").rename(d / "IR_a_1100.mat")  # a name that contradicts the file's own 1480 rpm
    by_name = ["index", str(d), "--pattern", "{label}_a_{speed_rpm}.mat", "--label", "IR=inner_race",
               "--fs-hz", "20000"]
    _one_line_error(capsys, main(by_name), f"{d / 'IR_a_1100.mat'}: speed_rpm 1100 from its name, but the file "
                    "states 1480 rpm")
    _one_line_error(capsys, main(by_name + ["--speed-rpm", "1480"]), "--speed-rpm 1480 and a {speed_rpm} field in "
                    "--pattern {label}_a_{speed_rpm}.mat both give the speed: give one")


def test_append_indexes_files_of_another_unit_in_a_run_of_their_own(tmp_path, capsys):
    """A folder whose .mat files are in g and whose .wav files are in g/50, one a rate the other does not
    state: two runs into one index (--append), each with its own --unit/--scale and --fs-hz; a record listed
    by both runs is refused, and --append without an index to add to says so."""
    d = tmp_path / "rig"
    d.mkdir()
    savemat(d / "IR_600.mat", {"m": {"vib": sig(6000, 1)[:, None], "fs": 12000.0}})
    wavfile.write(d / "OR_900.wav", 12000, (sig(6000, 2) / 50).astype(np.float32))
    out = tmp_path / "index.csv"
    base = ["index", str(d), "--label", "IR=inner_race", "OR=outer_race", "--out", str(out)]
    _one_line_error(capsys, main(base + ["--pattern", "{label}_{speed_rpm}.wav", "--scale", "490.3325",
                                         "--append"]), f"--out {out}: no index to append to")
    assert main(base + ["--pattern", "{label}_{speed_rpm}.mat", "--unit", "g"]) == 0
    assert main(base + ["--pattern", "{label}_{speed_rpm}.wav", "--scale", "490.3325", "--append"]) == 0
    rows = read_index(out).rows
    assert [(r.path, r.label, r.speed_rpm, r.scale) for r in rows] == [
        ("rig/IR_600.mat", "inner_race", 600.0, pytest.approx(9.80665)),
        ("rig/OR_900.wav", "outer_race", 900.0, pytest.approx(490.3325))]
    capsys.readouterr()
    _one_line_error(capsys, main(base + ["--pattern", "{label}_{speed_rpm}.wav", "--scale", "490.3325",
                                         "--append"]), f"the same record as row 3 (file {d / 'OR_900.wav'}")
    assert len(read_index(out).rows) == 2  # nothing written by the refused run


def test_append_keeps_the_earlier_rows_byte_for_byte(tmp_path, capsys):
    """--append adds rows after the index's own, which keep their bytes: a field with leading zeros
    (severity 050) is not read back as the number 50, and a hand-written index keeps its cells, its line
    ends and its byte-order mark; the appended rows are written in its header's columns."""
    d = tmp_path / "rig"
    d.mkdir()
    for name, seed in (("IR_050_1500.wav", 1), ("OR_007_1500.wav", 2)):
        wavfile.write(d / name, 12000, sig(6000, seed).astype(np.float32))
    out = tmp_path / "index.csv"
    base = ["index", str(d), "--label", "IR=inner_race", "OR=outer_race", "--out", str(out)]
    assert main(base + ["--pattern", "{label:IR}_{severity}_{speed_rpm}.wav"]) == 0
    before = out.read_bytes()
    assert b",050" in before
    assert main(base + ["--pattern", "{label:OR}_{severity}_{speed_rpm}.wav", "--append"]) == 0
    after = out.read_bytes()
    assert after.startswith(before) and after[len(before):].count(b"\n") == 1
    assert after[len(before):].rstrip().endswith(b",007")
    # a hand-written index: CRLF line ends, a byte-order mark, a rate without ".0", a column order of its own
    hand = "\ufeffpath,label,speed_rpm,fs_hz,variable,severity\r\nrig/IR_050_1500.wav,inner_race,1500,12000,0,050\r\n"
    out.write_bytes(hand.encode("utf-8"))
    assert main(base + ["--pattern", "{label:OR}_{severity}_{speed_rpm}.wav", "--append"]) == 0
    assert out.read_bytes() == (hand + "rig/OR_007_1500.wav,outer_race,1500.0,12000.0,0,007\r\n").encode("utf-8")
    capsys.readouterr()
    # new rows filling a column the index lacks are refused, the index left as it was
    _one_line_error(capsys, main(base + ["--pattern", "{label:IR}_{severity}_{speed_rpm}.wav", "--channel", "housing",
                                         "--append"]), f"--append: {out} has no 'channel' column")
    assert out.read_bytes().startswith(hand.encode("utf-8"))
