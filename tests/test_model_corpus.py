"""The training corpus a model file records, found again from another folder: a relative path is as the
training command was given it, looked for in the folder the command runs in and in the model file's folder,
the recorded manifest choosing between two; a refusal names both folders."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import fixtures as toy
from generator.errors import ConfigError
from generator.io.snapshot import open_corpus
from generator.ml.adapt import recorded_corpus, source_data_paths


@pytest.fixture()
def trained(tmp_path) -> tuple[dict, Path]:
    """A corpus beside a model file (its path recorded as the training command was given it)."""
    toy.write_toy_corpus(tmp_path / "rig" / "corpus", n_per_class=1, length=4000)
    sha = open_corpus(tmp_path / "rig" / "corpus", verify=False).identity()["manifest_sha256"]
    return {"data": [{"path": "corpus", "shards": [], "manifest_sha256": sha}]}, tmp_path / "rig" / "m.pt"


def test_the_corpus_beside_the_model_file_is_found_from_another_folder(trained, tmp_path, monkeypatch):
    ckpt, model = trained
    (tmp_path / "w").mkdir()
    monkeypatch.chdir(tmp_path / "w")
    assert source_data_paths(ckpt, None, Path("../rig/m.pt")) == [Path("../rig/corpus")]
    monkeypatch.chdir(tmp_path / "rig")  # where it was trained: the path as recorded
    assert source_data_paths(ckpt, None, Path("m.pt")) == [Path("corpus")]


def test_the_recorded_manifest_chooses_between_two_corpora_of_that_name(trained, tmp_path, monkeypatch):
    ckpt, model = trained
    toy.write_toy_corpus(tmp_path / "w" / "corpus", n_per_class=2, length=4000)  # another corpus, same name
    monkeypatch.chdir(tmp_path / "w")
    [(path, want, where)] = recorded_corpus(ckpt, Path("../rig/m.pt"))
    assert path == Path("../rig/corpus") and where == "the model file's folder ../rig"
    shutil.rmtree(tmp_path / "rig" / "corpus")  # only the other one left: found, and adapt's check refuses it
    [(path, want, where)] = recorded_corpus(ckpt, Path("../rig/m.pt"))
    assert path == Path("corpus") and where == "the folder this command runs in"


def test_a_corpus_in_neither_folder_is_refused_naming_both(trained, tmp_path, monkeypatch):
    ckpt, model = trained
    shutil.rmtree(tmp_path / "rig" / "corpus")
    (tmp_path / "w").mkdir()
    monkeypatch.chdir(tmp_path / "w")
    with pytest.raises(ConfigError, match=r"^corpus: not found in the folder this command runs in nor in the "
                                          r"model file's folder \.\./rig \(the model file's training corpus"):
        source_data_paths(ckpt, None, Path("../rig/m.pt"))
