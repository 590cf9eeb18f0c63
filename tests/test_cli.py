"""`faultgen simulate` end to end: output contract, reproducibility, and one-line errors for bad input."""

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from generator.io import file_sha256

ROOT = Path(__file__).resolve().parents[1]
SHORT = ["--set", "signal.duration_s=0.1", "--set", "signal.fs_hz=12000", "--set", "model.settle_s=0.01"]


def faultgen(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "generator", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or ROOT)


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "rec.h5"
    res = faultgen("simulate", ROOT / "configs/paper_1750rpm.toml", "--out", out, *SHORT,
                   "--plot", out.with_suffix(".png"))
    assert res.returncode == 0, res.stderr
    return out


def test_output_follows_the_data_contract(simulated):
    with h5py.File(simulated) as f:
        for key in ("schema_version", "generator_version", "fs_hz", "config_json", "config_sha256"):
            assert key in f.attrs
        assert f.attrs["fs_hz"] == 12000
        sig = f["signal"]
        assert sig.dtype == np.float32 and sig.shape == (1, 2, 1200)
        assert json.loads(sig.attrs["channels"]) == ["x", "y"]
        assert json.loads(f["label"].attrs["classes"]) == ["normal", "outer_race", "inner_race", "ball", "compound"]
        assert f["label"][0] == 1
        params = f["params"]
        for col in ("speed_rpm", "radial_load_n", "defect_size_mm", "seed", "bpfo_hz", "bpfi_hz", "bsf_hz",
                    "ftf_hz"):
            assert params[col].shape == (1,) and "unit" in params[col].attrs
        assert params["speed_rpm"][0] == 1750 and params["defect_size_mm"][0] == pytest.approx(0.2)
        assert params["bpfo_hz"].attrs["unit"] == "Hz"
        cfg = json.loads(f.attrs["config_json"])
        assert cfg["operating"]["speed_rpm"] == 1750 and cfg["signal"]["duration_s"] == 0.1
        assert np.all(np.isfinite(sig[()]))
    assert simulated.with_suffix(".png").stat().st_size > 10_000


def test_same_config_same_bytes(simulated, tmp_path):
    again = tmp_path / "again.h5"
    res = faultgen("simulate", ROOT / "configs/paper_1750rpm.toml", "--out", again, *SHORT)
    assert res.returncode == 0, res.stderr
    assert file_sha256(again) == file_sha256(simulated)


@pytest.mark.slow
def test_noise_follows_the_seed(tmp_path):
    paths = {}
    for seed in (1, 1, 2):
        p = tmp_path / f"n{seed}-{len(paths)}.h5"
        res = faultgen("simulate", ROOT / "configs/paper_1750rpm.toml", "--out", p, *SHORT,
                       "--set", "signal.snr_db=10", "--set", f"seed={seed}")
        assert res.returncode == 0, res.stderr
        paths[len(paths)] = p
    assert file_sha256(paths[0]) == file_sha256(paths[1])
    assert file_sha256(paths[0]) != file_sha256(paths[2])


BAD = [
    ("missing file", ["simulate", "nope.toml"], "nope.toml: no such config file"),
    ("invalid toml", ["simulate", "{bad}"], "invalid TOML"),
    ("unknown key", ["simulate", "{good}", "--set", "operating.sped_rpm=3"],
     "--set operating.sped_rpm=3: unknown key (did you mean 'operating.speed_rpm'?)"),
    ("wrong type", ["simulate", "{good}", "--set", "operating.speed_rpm=fast"],
     "operating.speed_rpm = 'fast': must be a number > 0 and <= 60000 rpm"),
    ("negative speed", ["simulate", "{good}", "--set", "operating.speed_rpm=-5"],
     "operating.speed_rpm = -5: must be a number > 0 and <= 60000 rpm"),
    ("defect larger than the ball", ["simulate", "{good}", "--set", "fault.size_mm=9"],
     "fault.size_mm = 9 mm is not smaller than the ball"),
    ("zero balls", ["simulate", "{good}", "--set", "bearing.n_balls=0"], "bearing.n_balls = 0: must be an integer >= 3 and <= 64"),
    ("dt too large", ["simulate", "{good}", "--set", "model.dt_s=5e-4"], "model.dt_s = 0.0005 s is too large to be stable"),
    ("overdamped contact", ["simulate", "{good}", "--set", "model.damping_ns_per_m=1e7"],
     "model.damping_ns_per_m: C_b = 1e+07 N s/m overdamps the contact mode"),
    ("healthy with a defect", ["simulate", "{good}", "--set", "fault.type=\"none\""],
     "fault.size_mm = 0.2: must be 0 for a healthy bearing (fault.type = 'none')"),
    ("unknown fault type", ["simulate", "{good}", "--set", "fault.type=crack"], "fault.type = 'crack': must be 'none', or distinct ones of"),
    ("unknown section", ["simulate", "{unknown_section}"], "operatin: unknown section in"),
    ("not UTF-8", ["simulate", "{latin1}"], "latin1.toml: not UTF-8 text (byte 4: invalid start byte)"),
    ("sweep config", ["simulate", str(ROOT / "configs/smoke.toml")], "smoke.toml: a sweep config (it has [sweep]): run "
     "it with faultgen sweep"),
    ("no sample", ["simulate", "{good}", "--set", "signal.duration_s=1e-6"],
     "signal.duration_s = 1e-06 s: no sample at signal.fs_hz = 12000 Hz"),
]


@pytest.mark.parametrize("name,args,message", BAD, ids=[b[0] for b in BAD])
def test_bad_input_is_one_line_exit_2_and_no_file(tmp_path, name, args, message):
    bad = tmp_path / "bad.toml"
    bad.write_text("[operating\nspeed_rpm = 3\n")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[operatin]\nspeed_rpm = 3\n")
    latin1 = tmp_path / "latin1.toml"
    latin1.write_bytes("# Gr\u00fc\u00dfe\n".encode("latin-1"))  # byte 4, latin-1 u umlaut, is not UTF-8
    subs = {"{bad}": bad, "{good}": ROOT / "configs/paper_1750rpm.toml", "{unknown_section}": unknown,
            "{latin1}": latin1}
    args = [subs.get(a, a) for a in args]
    out = tmp_path / "out.h5"
    res = faultgen(*args[:2], "--out", out, *SHORT, *args[2:], cwd=tmp_path)  # the case's --set after SHORT's
    assert res.returncode == 2, (res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("faultgen: error: "), res.stderr
    assert message in lines[0]
    assert not out.exists()
    assert list(tmp_path.glob("*.h5")) == [] and list(tmp_path.glob(".tmp-*")) == []


def test_every_subcommand_has_help():
    from generator.cli import COMMANDS

    for name in COMMANDS:
        res = faultgen(name, "--help")
        assert res.returncode == 0 and "usage: faultgen " + name in res.stdout
    res = faultgen("--help")
    assert res.returncode == 0 and "simulate" in res.stdout


def test_keys_lists_the_registry():
    res = faultgen("keys")
    assert res.returncode == 0
    from generator.params import PARAMS

    for p in PARAMS:
        assert p.key in res.stdout
    # the ranges say what the checks accept
    assert "seed = 0  (>= 0 and <= 9223372036854775807)  -> params/seed" in res.stdout
    assert "transfer.housing = False  (true or false)  -> params/housing" in res.stdout
    assert "acquisition.bits = 0  (0 (off), or 2 to 32)  -> params/acquisition_bits" in res.stdout
    assert ("fault.type = 'none'  ('none', or distinct ones of 'outer_race', 'inner_race', 'ball' joined by "
            "'+')  -> params/fault_type") in res.stdout
    assert "fault.size_mm [mm] = 0.0  (>= 0 and <= 100)  -> params/defect_size_mm" in res.stdout
    assert "(any)" not in res.stdout


def test_plot_draws_the_accelerometer_channel(tmp_path):
    """With sensor.angle_deg set the record's channels are cross and sensor: --plot draws sensor."""
    out = tmp_path / "r.h5"
    res = faultgen("simulate", ROOT / "configs/cwru_ball.toml", "--out", out, *SHORT, "--set", "sensor.angle_deg=45",
                   "--plot", tmp_path / "r.png")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "r.png").stat().st_size > 0
    from generator.io.records import read_records

    assert list(read_records(out)["channels"]) == ["cross", "sensor"]


@pytest.mark.parametrize("args, text", [
    (["train", "--data", "x", "--out", "y.pt", "--epochs", "x"],
     "faultgen: error: train: argument --epochs: invalid int value: 'x' (see `faultgen train --help`)"),
    (["evaluate"], "faultgen: error: evaluate: the following arguments are required: --model"),
    (["train", "--data", "x", "--out", "y.pt", "--recipe", "foo"], "argument --recipe: invalid choice: 'foo'"),
    (["nonsense"], "faultgen: error: argument COMMAND: invalid choice: 'nonsense'"),
])
def test_a_bad_flag_is_one_line_not_the_usage_block(args, text):
    res = faultgen(*args)
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.count("\n") == 1 and text in res.stderr and "usage:" not in res.stderr, res.stderr


def test_a_file_size_limit_is_one_line_naming_the_file(tmp_path):
    """`ulimit -f`: the system refuses to grow the file (EFBIG), which h5py reports as a RuntimeError when it
    closes it; the command says so in one line naming the output, and leaves no temporary file."""
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (50 * 1024, 50 * 1024))

    out = tmp_path / "x.h5"
    res = subprocess.run([sys.executable, "-m", "generator", "simulate", str(ROOT / "configs/cwru_ball.toml"), "--out",
                          str(out)], capture_output=True, text=True, cwd=ROOT, preexec_fn=limit)
    assert res.returncode == 2 and res.stderr == f"faultgen: error: {out}: File too large\n", res.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_too_little_memory_is_one_line(monkeypatch, capsys):
    """An allocation refused (numpy's MemoryError names the array): one line, exit 1, as the standard asks."""
    import numpy as np

    from generator import cli
    from generator.commands import keys

    def refuse(args):
        np.empty((2, 1 << 58))  # 2^62 bytes, more than any machine has: numpy raises its MemoryError

    monkeypatch.setattr(keys, "run", refuse)
    assert cli.main(["keys"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("faultgen: error: out of memory: Unable to allocate") and err.count("\n") == 1, err


def test_inspect_of_a_folder_without_shards_is_one_line(tmp_path):
    """A folder with neither a manifest nor an .h5 file (a wrong path, a sweep not started): inspect says so
    as train does, exit 2 (it reported a "corpus of 0 records" and exit 0); an unfinished write's temporary
    file is not a shard."""
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / ".tmp-shard-00000.h5.abc").write_bytes(b"half")
    for cmd in (["inspect"], ["inspect", "--verify"]):
        res = faultgen(*cmd, tmp_path / "empty")
        assert res.returncode == 2 and res.stderr == (f"faultgen: error: {tmp_path / 'empty'}: no shards (no "
                                                      "manifest.json and no *.h5 files)\n"), (cmd, res.stderr)


def test_inspect_names_a_shard_whose_label_is_not_a_class(tmp_path):
    """The one records reader refuses a label that indexes no class: `faultgen inspect` says it in one line
    (a shard) or lists the shard as unreadable with the reason (a corpus), as training does."""
    import fixtures as toy

    f = toy.write_toy_shard(tmp_path / "bad.h5", n_per_class=1, length=4096)
    with h5py.File(f, "r+") as h:
        labels = h["label"][()]
        labels[1] = 17
        h["label"][...] = labels
    res = faultgen("inspect", f)
    assert res.returncode == 2 and res.stderr == (f"faultgen: error: {f}: record 1: label 17 is not an index of the "
                                                  "file's 5 classes (0-4: normal, outer_race, inner_race, ball, "
                                                  "compound)\n"), res.stderr
