"""Refusals of the command line name what the user typed: a misspelt ``--set`` key is the ``--set``'s, with
the closest key, never blamed on the config file; an unknown flag of a subcommand points to that
subcommand's help."""

from __future__ import annotations

from pathlib import Path

import pytest

from generator.cli import main

ROOT = Path(__file__).resolve().parents[1]


def one_error(capsys, argv: list[str]) -> str:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's refusals exit from the parser
        code = exc.code
    assert code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("faultgen: error: "), lines
    return lines[0].removeprefix("faultgen: error: ")


@pytest.mark.parametrize("argv, message", [
    (["sweep", "configs/smoke.toml", "--dry-run", "--set", "recods=3"],
     "--set recods=3: unknown key (did you mean 'records'?)"),
    (["sweep", "configs/smoke.toml", "--dry-run", "--set", "operating.sped_rpm=3"],
     "--set operating.sped_rpm=3: unknown key (did you mean 'operating.speed_rpm'?)"),
    (["simulate", "configs/cwru_ball.toml", "--out", "{tmp}/x.h5", "--set", "fault.sise_mm=0.2"],
     "--set fault.sise_mm=0.2: unknown key (did you mean 'fault.size_mm'?)"),
    (["life", "simulate", "configs/pronostia.toml", "--lives", "1", "--out", "{tmp}/l", "--set", "life.interval=5"],
     "--set life.interval=5: unknown [life] key (did you mean 'life.interval_s'?)"),
    (["life", "simulate", "configs/pronostia.toml", "--lives", "1", "--out", "{tmp}/l", "--set", "sed=3"],
     "--set sed=3: unknown key of a lives config (did you mean 'seed'?)"),
    (["train", "--task", "rul", "--data", "{tmp}/none.h5", "--out", "{tmp}/m.pt", "--set", "step=9"],
     "--set step=9: unknown RUL option (did you mean 'steps'?)"),
])
def test_a_misspelt_set_key_is_named_as_written_with_the_closest_key(capsys, monkeypatch, tmp_path, argv, message):
    monkeypatch.chdir(ROOT)
    got = one_error(capsys, [a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert got == message
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, sub", [
    (["sweep", "configs/smoke.toml", "--bogus"], "sweep"),
    (["evaluate", "--model", "m.pt", "--bogus"], "evaluate"),
    (["life", "simulate", "configs/pronostia.toml", "--lives", "1", "--out", "l", "--bogus"], "life simulate"),
])
def test_an_unknown_flag_points_to_the_subcommand_s_help(capsys, monkeypatch, argv, sub):
    monkeypatch.chdir(ROOT)
    got = one_error(capsys, argv)
    assert got == f"{sub}: unrecognized arguments: --bogus (see `faultgen {sub} --help`)"


def test_evaluate_takes_threads_as_train_and_adapt_do(capsys, monkeypatch, tmp_path):
    import torch

    seen = []
    monkeypatch.setattr(torch, "set_num_threads", seen.append)
    one_error(capsys, ["evaluate", "--model", str(tmp_path / "none.pt"), "--index", str(tmp_path / "i.csv"),
                       "--threads", "1"])  # refused for the missing model, after the threads were set
    assert seen == [1]
    assert "--threads" in one_error(capsys, ["evaluate", "--model", "m.pt", "--threads", "0"])
    assert seen == [1]


def test_sweep_dry_run_says_normal_and_counts_one_shard_in_the_singular(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["sweep", "configs/smoke.toml", "--dry-run", "--set", "shard_size=100"]) == 0
    out = capsys.readouterr().out
    assert "32 records (normal 8, outer_race 8, inner_race 8, ball 8) in 1 shard of 100;" in out


def test_evaluate_with_no_records_says_to_give_an_index(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("FAULTGEN_CWRU_DIR", str(tmp_path / "none"))
    (tmp_path / "m.pt").write_bytes(b"")  # a model file there: the records are what is missing
    got = one_error(capsys, ["evaluate", "--model", str(tmp_path / "m.pt")])
    assert got.startswith("give the records to evaluate on: --index INDEX.csv (your own records) or --cwru DIR")


def test_train_on_lives_points_to_task_rul(capsys, tmp_path):
    import h5py

    with h5py.File(tmp_path / "lives.h5", "w") as f:
        f.attrs["file_type"] = "faultgen-lives"
    got = one_error(capsys, ["train", "--data", str(tmp_path / "lives.h5"), "--out", str(tmp_path / "m.pt")])
    assert got == (f"{tmp_path / 'lives.h5'}: simulated lives (faultgen life simulate), not fault records: a RUL "
                   "model trains on them with --task rul (the fault classifier, on a corpus of faultgen sweep)")


def test_a_window_longer_than_the_records_names_the_corpus(capsys, tmp_path):
    import fixtures as toy

    corpus = toy.write_toy_corpus(tmp_path / "c", n_per_class=1, length=4000)
    got = one_error(capsys, ["train", "--data", str(corpus), "--out", str(tmp_path / "m.pt"), "--window", "8192"])
    assert got.startswith(f"{corpus}") and "records of 4000 samples are shorter than the 8192-sample window" in got
    assert not (tmp_path / "m.pt").exists()
