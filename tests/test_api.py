"""The Python face, called as a user would: ``import generator`` and the names the README shows."""

import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import generator
from generator import ConfigError, config

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"signal.duration_s": 0.05, "signal.fs_hz": 12000.0, "model.settle_s": 0.01}
SWEEP = {"name": "api", "seed": 3, "shard_size": 2,
         "static": {"signal": {"duration_s": 0.05, "fs_hz": 12000}, "model": {"settle_s": 0.01}},
         "sweep": {"operating": {"speed_rpm": [1730, 1797]}, "zip": {"fault": {"type": ["none", "outer_race"], "size_mm": [0.0, 0.2]}}}}


def test_import_generator_loads_no_heavy_library():
    code = ("import sys, generator; heavy = [m for m in ('numpy', 'h5py', 'numba', 'torch', 'scipy') "
            "if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"


def test_the_command_line_parser_loads_no_torch():
    # every subcommand's configure() runs for any command: one that imported torch (faultgen adapt's did)
    # made `faultgen simulate` carry torch's 240 MB and its start-up time
    code = "import sys; from generator import cli; cli.build_parser(); print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "False"


def test_simulate_takes_a_flat_dict_and_fills_the_defaults():
    # the call: a flat dict without bearing.preset (it died with KeyError: 'bearing.preset')
    rec = generator.simulate({"fault.type": "ball", "fault.size_mm": 0.3, **SHORT})
    assert rec.params["fault_type"] == "ball" and rec.params["defect_size_mm"] == pytest.approx(0.3)
    assert rec.params["bearing"] == config.BY_KEY["bearing.preset"].default
    assert rec.signal.shape == (2, 600) and rec.fs_hz == 12000.0


def test_simulate_nested_flat_toml_and_keywords_agree(tmp_path):
    toml = tmp_path / "c.toml"
    toml.write_text('[fault]\ntype = "inner_race"\nsize_mm = 0.2\n[signal]\nduration_s = 0.05\nfs_hz = 12000\n'
                    '[model]\nsettle_s = 0.01\n')
    flat = generator.simulate({"fault.type": "inner_race", "fault.size_mm": 0.2, **SHORT})
    nested = generator.simulate({"fault": {"type": "inner_race", "size_mm": 0.2},
                                 "signal": {"duration_s": 0.05, "fs_hz": 12000}, "model": {"settle_s": 0.01}})
    from_path = generator.simulate(toml)
    keywords = generator.simulate(overrides=SHORT, fault_type="inner_race", fault_size_mm=0.2)
    for other in (nested, from_path, keywords):
        assert np.array_equal(other.signal, flat.signal)
    noisy = generator.simulate(toml, signal_snr_db=20.0)  # a top-level key and a keyword key
    assert not np.array_equal(generator.simulate(toml, signal_snr_db=20.0, seed=1).signal, noisy.signal)


def test_simulate_matches_the_cli_record(tmp_path):
    out = tmp_path / "rec.h5"
    args = [f"--set={k}={v}" for k, v in SHORT.items()]
    res = subprocess.run([sys.executable, "-m", "generator", "simulate", str(ROOT / "configs/cwru_ball.toml"),
                          "--out", str(out), *args], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    rec = generator.simulate(ROOT / "configs/cwru_ball.toml", overrides=SHORT)
    got = generator.read_records(out)
    assert np.array_equal(got["signal"][0], rec.signal)
    assert got["attrs"]["config_sha256"] == hashlib.sha256(got["attrs"]["config_json"].encode()).hexdigest()


@pytest.mark.parametrize("call, message", [
    (lambda: generator.simulate({"fault.tpye": "ball"}), "fault.tpye: unknown key (did you mean 'fault.type'?)"),
    (lambda: generator.simulate(fault_sise_mm=0.3), "fault_sise_mm= (read as fault.sise_mm: unknown key"),
    (lambda: generator.simulate({"fault.type": "ball"}), "fault.size_mm = 0.0: must be > 0 for fault.type = 'ball'"),
    (lambda: generator.simulate("no/such.toml"), "no/such.toml: no such config file"),
    (lambda: generator.simulate(3), "config: expected a TOML path or a dict, got int"),
])
def test_simulate_mistakes_are_one_config_error(call, message):
    with pytest.raises(ConfigError) as info:
        call()
    assert message in str(info.value) and "\n" not in str(info.value)


def test_simulate_and_sweep_are_plain_functions_beside_their_modules():
    import types

    from generator import corpus, simulator

    for name in ("simulate", "sweep", "train", "evaluate", "adapt"):
        assert isinstance(getattr(generator, name), types.FunctionType) and name in dir(generator)
    assert generator.simulate is generator.api.simulate and generator.sweep is generator.api.sweep
    assert corpus.run_sweep is not generator.sweep  # the engine has its own name
    cfg = config.build(None, SHORT)
    assert np.array_equal(simulator.simulate(cfg).signal, generator.simulate(overrides=SHORT).signal)


def test_sweep_writes_a_corpus_and_resumes(tmp_path):
    res = generator.sweep(SWEEP, tmp_path / "c", progress=False)
    assert res.complete and res.n_records == 4 and res.shards_done == 2
    again = generator.sweep(SWEEP, tmp_path / "c", progress=False)
    assert again.complete and again.resumed_from == 2 and again.shards_this_run == 0
    other = generator.sweep(SWEEP, tmp_path / "d", overrides={"seed": 4}, progress=False)
    a = generator.read_records(tmp_path / "c" / "shard-00000.h5")
    b = generator.read_records(tmp_path / "d" / "shard-00000.h5")
    assert list(a["params"]["seed"]) != list(b["params"]["seed"]) and other.n_records == 4


def test_sweep_from_a_path_with_overrides_is_the_cli_corpus(tmp_path):
    over = {"signal.duration_s": 0.05, "name": "tiny"}
    generator.sweep(ROOT / "configs/smoke.toml", tmp_path / "py", overrides=over, progress=False)
    res = subprocess.run([sys.executable, "-m", "generator", "sweep", str(ROOT / "configs/smoke.toml"), "--quiet",
                          "--out", str(tmp_path / "cli"), "--set", "signal.duration_s=0.05", "--set", 'name="tiny"'],
                         capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    for name in ("manifest.json", "shard-00000.h5", "shard-00003.h5"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()


def test_sweep_mistakes_are_one_config_error(tmp_path):
    with pytest.raises(ConfigError, match="static.signal.fs_hx: unknown key"):
        generator.sweep({**SWEEP, "static": {"signal": {"fs_hx": 1}}}, tmp_path / "x", progress=False)
    with pytest.raises(ConfigError, match=r"^seed = \[1, 2\]: a sweep override is a number, a string or a boolean$"):
        generator.sweep(SWEEP, tmp_path / "x", overrides={"seed": [1, 2]}, progress=False)
    with pytest.raises(ConfigError, match=r"^signal.snr_db = None: .* \(a sweep cannot unset a key: leave it out"):
        generator.sweep(SWEEP, tmp_path / "x", overrides={"signal.snr_db": None}, progress=False)


def test_read_records_of_a_folder_and_of_a_damaged_file(tmp_path):
    with pytest.raises(ConfigError, match="a folder; read_records reads one .h5 file"):
        generator.read_records(tmp_path)
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(100))
    with pytest.raises(ConfigError, match="junk.h5: not a readable faultgen file"):
        generator.read_records(junk)


def test_window_dataset_from_the_package_face(tmp_path):
    generator.sweep(SWEEP, tmp_path, progress=False)
    ds = generator.ml.WindowDataset(tmp_path, window=256)
    assert ds.n_records == 4 and len(ds) == 4 * (600 // 256)
    assert ds[0]["x"].shape == (2, 256)
    with pytest.raises(ConfigError, match=r"^records of 600 samples are shorter than the 1024-sample window$"):
        generator.ml.WindowDataset(tmp_path, window=1024)  # no record gives a window: said, not an empty dataset


def test_train_evaluate_and_adapt_are_the_commands(tmp_path):
    """The Python functions against their commands on a toy corpus and a toy rig of real-looking records: the
    same model file's weights and history, the same metrics, the same adapted weights."""
    import json

    import torch

    import fixtures as toy
    from generator.cli import main
    from test_adapt import write_rig

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        corpus = toy.write_toy_corpus(tmp_path / "corpus", n_per_class=2, length=12000)
        rig = write_rig(tmp_path / "rig")
        options = {"epochs": 1, "batch_size": 16, "val_fraction": 0.0}
        py = generator.train(corpus, tmp_path / "py.pt", recipe="plain", options=options, progress=False)
        assert main(["train", "--recipe", "plain", "--data", str(corpus), "--out", str(tmp_path / "cli.pt"),
                     "--epochs", "1", "--batch-size", "16", "--val-fraction", "0", "--quiet"]) == 0
        cli = torch.load(tmp_path / "cli.pt", weights_only=True)
        assert py["weights_sha256"] == cli["weights_sha256"] and py["history"] == cli["history"]
        assert py["config_sha256"] == cli["config_sha256"]

        metrics = generator.evaluate(tmp_path / "py.pt", rig / "index.csv")
        assert main(["evaluate", "--model", str(tmp_path / "cli.pt"), "--index", str(rig / "index.csv"),
                     "--json", str(tmp_path / "m.json")]) == 0
        assert json.loads(json.dumps(metrics)) == json.loads((tmp_path / "m.json").read_text())

        adapted = generator.adapt(tmp_path / "py.pt", tmp_path / "py_a.pt", index=rig / "nolabel.csv",
                                  method="adabn", progress=False)
        assert main(["adapt", "--model", str(tmp_path / "cli.pt"), "--index", str(rig / "nolabel.csv"),
                     "--out", str(tmp_path / "cli_a.pt"), "--method", "adabn", "--quiet"]) == 0
        assert adapted["weights_sha256"] == torch.load(tmp_path / "cli_a.pt", weights_only=True)["weights_sha256"]
        assert adapted["weights_sha256"] != py["weights_sha256"]  # adaptation changed the batch statistics
    finally:
        torch.set_num_threads(before)


def test_the_python_functions_refuse_as_the_commands_do(tmp_path):
    with pytest.raises(ConfigError, match=r"^epochz=1: unknown training option \(did you mean 'epochs'\?\)$"):
        generator.train(tmp_path, None, options={"epochz": 1})
    with pytest.raises(ConfigError, match="stride = 0: must be an integer >= 1"):
        generator.evaluate(tmp_path / "m.pt", tmp_path / "i.csv", stride=0)
    with pytest.raises(ConfigError, match="channel selects a CWRU sensor"):
        generator.evaluate(tmp_path / "m.pt", tmp_path / "i.csv", channel="DE")
    with pytest.raises(ConfigError, match="--method nope: must be one of 'adabn', 'cbst', 'coral'"):
        generator.adapt(tmp_path / "m.pt", None, index=tmp_path / "i.csv", method="nope")


def test_the_functions_of_index_inspect_init_and_export_are_the_ones_their_commands_call():
    """generator.index, describe_file, init and export resolve, and each is the function its command imports."""
    import ast
    from pathlib import Path

    import generator
    from generator import corpus_export, machine_setup
    from generator.realdata import describe, folder

    assert generator.index is folder.index_folder and generator.describe_file is describe.describe_file
    assert generator.init is machine_setup.init and generator.export is corpus_export.export
    assert {"index", "describe_file", "init", "export"} <= set(dir(generator))
    commands = Path(generator.__file__).parent / "commands"
    for command, module, name in (("index", "realdata.folder", "index_folder"), ("inspect", "realdata.describe",
                                   "describe_file"), ("init", "machine_setup", "init"),
                                  ("export", "corpus_export", "export")):
        tree = ast.parse((commands / f"{command}.py").read_text())
        imported = {(node.module, alias.name) for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                    for alias in node.names}
        assert (module, name) in imported, (command, sorted(imported))
