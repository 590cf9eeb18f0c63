"""The registry and the TOML/--set loader."""

from pathlib import Path

import pytest

from generator import config
from generator.errors import ConfigError
from generator.params import BY_KEY, PARAMS

ROOT = Path(__file__).resolve().parents[1]


def test_defaults_resolve_and_round_trip_through_json():
    cfg = config.resolve({})
    assert set(cfg) == set(BY_KEY)
    assert config.from_json(config.to_json(cfg)) == cfg


def test_set_overrides_parse_toml_values_and_bare_strings(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[fault]\ntype = "outer_race"\nsize_mm = 0.2\n')
    cfg = config.load(path, ["operating.speed_rpm=1000", "model.deformation=false", "model.kinematics=standard"])
    assert cfg.operating.speed_rpm == 1000.0 and cfg.model.deformation is False
    assert cfg.model.kinematics == "standard" and cfg.fault.size_mm == 0.2


@pytest.mark.parametrize("flat,message", [
    ({"operating.speed_rpm": 0}, "operating.speed_rpm = 0: must be a number > 0 and <= 60000 rpm"),
    ({"model.deformation": 1}, "model.deformation = 1: must be true or false"),
    ({"bearing.n_balls": 2.5}, "bearing.n_balls = 2.5: must be an integer >= 3 and <= 64"),
    ({"fault.type": "outer_race"}, "fault.size_mm = 0.0: must be > 0 for fault.type = 'outer_race'"),
    ({"signal.fs_hz": float("inf")}, "signal.fs_hz = inf: must be a number > 0 and <= 1e+07 Hz"),
    ({"model.friction_coefficient": 2}, "model.friction_coefficient = 2: must be a number >= 0 and <= 1"),
])
def test_resolve_rejects_with_the_key_named(flat, message):
    with pytest.raises(ConfigError) as err:
        config.resolve(flat)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_every_key_has_unit_help_and_a_valid_default():
    for p in PARAMS:
        assert p.help and p.column
        assert p.check(p.default) == p.default or p.default is None


def test_nested_tables_and_top_level_keys(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("seed = 7\n[signal]\nsnr_db = 20\n")
    cfg = config.load(path)
    assert cfg.seed == 7 and cfg.signal.snr_db == 20.0
    path.write_text("signal = 3\n")
    with pytest.raises(ConfigError, match=r"signal: expected a \[signal\] table"):
        config.load(path)


def test_set_none_unsets_an_optional_number_only():
    """TOML has no null: `--set KEY=none` leaves an optional number at its default (None), in a record's
    config and a sweep's [static]; a required number refuses it, and a string key keeps "none" as text."""
    from generator.config import load, parse_override
    from generator.corpus.spec import apply_overrides

    assert parse_override("sensor.angle_deg=none") == ("sensor.angle_deg", None)
    assert parse_override("signal.snr_db=None") == ("signal.snr_db", None)
    assert parse_override("fault.type=none") == ("fault.type", "none")
    assert load(None, ["sensor.angle_deg=30", "sensor.angle_deg=none"]).sensor.angle_deg is None
    with pytest.raises(ConfigError, match="operating.speed_rpm = 'none': must be a number > 0"):
        load(None, ["operating.speed_rpm=none"])
    doc = apply_overrides({"static": {"signal": {"snr_db": 30}}}, ["signal.snr_db=none"])
    assert doc["static"]["signal"]["snr_db"] is None


def test_set_records_or_repeats_that_no_case_uses_is_refused_and_a_partial_one_named():
    """`--set records=N` on a sweep whose every case sets its own records changed nothing (2400 records
    swept for `--set records=1`): refused; where some cases keep their own, a warning names them."""
    from generator.corpus.spec import apply_overrides, load_spec

    every = {"records": 5, "sweep": {"cases": [{"fault": {"type": "none"}, "records": 3},
                                                {"fault": {"type": "ball"}, "records": 4}]}}
    with pytest.raises(ConfigError, match=r"^--set records=1: no \[\[sweep.cases\]\] uses the top-level records "
                                          r"\(each sets its own or draws nothing\)"):
        apply_overrides(every, ["records=1"])
    some = {"repeats": 2, "sweep": {"cases": [{"fault": {"type": "none"}, "repeats": 4}, {"fault": {"type": "ball"}}]}}
    with pytest.warns(UserWarning, match=r"^--set repeats=1: case 1 of \[\[sweep.cases\]\] keeps its own repeats$"):
        assert apply_overrides(some, ["repeats=1"])["repeats"] == 1
    with pytest.raises(ConfigError, match=r"cwru_sim2real.toml: --set records=2: no \[\[sweep.cases\]\] uses"):
        load_spec(ROOT / "configs/cwru_sim2real.toml", ["records=2"])
    # one case draws and sets its own records, the other draws nothing: records=50 reached no case
    mixed = {"sweep": {"cases": [{"signal": {"snr_db": {"uniform": [0, 30]}}, "records": 3},
                                 {"fault": {"type": "ball"}}]}}
    with pytest.raises(ConfigError, match=r"^--set records=50: no \[\[sweep.cases\]\] uses the top-level records"):
        apply_overrides(mixed, ["records=50"])
    shared = {"sweep": {"signal": {"snr_db": {"uniform": [0, 30]}},  # [sweep]'s draw: every case uses records
                        "cases": [{"records": 3}, {"fault": {"type": "ball"}}]}}
    with pytest.warns(UserWarning, match=r"case 1 of \[\[sweep.cases\]\] keeps its own records"):
        assert apply_overrides(shared, ["records=50"])["records"] == 50


def test_a_config_with_a_byte_order_mark_reads_as_without(tmp_path):
    """Windows editors start UTF-8 files with a BOM, which TOML parsers refuse ("invalid statement at line 1,
    column 1", naming nothing): it is dropped."""
    text = '[operating]\nspeed_rpm = 1200\n'
    (tmp_path / "plain.toml").write_text(text, encoding="utf-8")
    (tmp_path / "bom.toml").write_text(text, encoding="utf-8-sig")
    assert (tmp_path / "bom.toml").read_bytes().startswith(b"\xef\xbb\xbf")
    assert config.load(tmp_path / "bom.toml") == config.load(tmp_path / "plain.toml")
    assert config.load(tmp_path / "bom.toml").operating.speed_rpm == 1200


def test_the_typed_config_is_the_flat_one_in_sections():
    """Config.from_flat and to_flat: the resolved flat dict again (same keys in registry order, same values and
    types), so the canonical JSON and hash are the flat form's; every registry key is one field."""
    import dataclasses
    from pathlib import Path

    from generator.params import PARAMS

    root = Path(__file__).resolve().parents[1] / "configs"
    singles = [p for p in sorted(root.glob("*.toml")) if not {"sweep", "static"} & set(config.read_toml(p))]
    assert len(singles) >= 5
    for source in [None, *singles]:
        flat = config.resolve({} if source is None else config.flatten(config.read_toml(source)))
        typed = config.load(source)
        assert list(typed.to_flat()) == [p.key for p in PARAMS] == list(flat)
        assert all(type(a) is type(b) and a == b for a, b in zip(typed.to_flat().values(), flat.values()))
        assert config.to_json(typed) == config.to_json(flat) and config.Config.from_flat(typed.to_flat()) == typed
    cfg = config.load(None, ["structure.mode2_hz=1500", "structure.mode3_gain_y=0.5", "seed=4"])
    assert cfg.structure.modes[1].hz == 1500.0 and cfg.structure.modes[2].gain_y == 0.5 and cfg.seed == 4
    assert len(cfg.structure.modes) == config.N_MODES == 3 and not cfg.structure.modes[0].is_on
    assert cfg.operating.speed_rpm == config.BY_KEY["operating.speed_rpm"].default
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.operating.speed_rpm = 1.0


def test_with_keys_checks_as_the_registry_does():
    cfg = config.load(None)
    assert cfg.with_keys({"fault.type": "ball", "fault.size_mm": 0.3}).fault.kinds == ("ball",)
    with pytest.raises(ConfigError, match="fault.size_mx: unknown key"):
        cfg.with_keys({"fault.size_mx": 0.3})
    with pytest.raises(ConfigError, match=r"operating.speed_rpm = -1: must be a number > 0"):
        cfg.with_keys({"operating.speed_rpm": -1})
    with pytest.raises(ConfigError, match="fault.size_mm = 0.0: must be > 0 for fault.type = 'ball'"):
        cfg.with_keys({"fault.type": "ball"})
