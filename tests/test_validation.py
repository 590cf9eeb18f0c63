"""The one option registry (generator.validation): every table refuses every failure class through the entry
point its users call, in one sentence shape; the simulator's config hashes are those of before the registry
held more than the simulator's keys."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import pytest

from generator import config
from generator.commands.keys import tables
from generator.errors import ConfigError
from generator.life import degradation as dg
from generator.life import model as rul
from generator.life import trajectory as tj
from generator.ml.adapt.common import AdaptConfig
from generator.ml.options import TrainConfig
from generator.validation import Option, refuse, written

ROOT = Path(__file__).resolve().parents[1]
LIVES = ROOT / "configs" / "pronostia.toml"

ENTRY = {  # table name -> how its users hand it one value
    "simulator": lambda key, value: config.build(None, {key: value}),
    "life": lambda key, value: tj.load_spec(LIVES, {key: value}),
    "degradation": lambda key, value: dg.Degradation.from_mapping({key: value}),
    "training": lambda key, value: TrainConfig().set(key, value),
    "adaptation": lambda key, value: AdaptConfig.from_mapping({key: value}),
    "rul": lambda key, value: rul.RulOptions.from_mapping({key: value}),
}

ONE_SHAPE = re.compile(r"^\S.*?: (must be \S.*|unknown \S.* \((did you mean '[^']+'\?|known: .+|faultgen keys "
                       r"lists them)\))$")
"""Every refusal: the option as written, then what it must be, or that it is unknown and what is near."""


def _shown(table, opt: Option) -> str:
    """The name a refusal shows: the flag of an adaptation option that has one, else the key."""
    return opt.flag if table.name == "adaptation" and opt.flag and opt.key != "guard" else opt.key


def _cases():
    """(table, failure class, option or key, value, expected message) for every class each table can fail."""
    out = []
    for table in tables():
        opts = list(table)
        numeric = [o for o in opts if o.kind in ("int", "float") and "." not in o.name]
        bounded = next(o for o in numeric if o.low is not None)
        typed = numeric[0]
        required = next(o for o in opts if not o.optional)
        base = next(o for o in opts if o.key.startswith("life.")) if table.name == "life" else opts[0]
        low = int(bounded.low) if bounded.kind == "int" else bounded.low
        below = low if bounded.low_open else low - 1
        out.append((table, "out of range", bounded.key, below,
                    f"{written(_shown(table, bounded), below)}: must be {bounded.expects()}"))
        out.append((table, "wrong type", typed.key, "x", f"{written(_shown(table, typed), 'x')}: must be {typed.expects()}"))
        out.append((table, "missing", required.key, None, f"{_shown(table, required)}: must be set"))
        out.append((table, "unknown", base.key + "x", 1,
                    f"{base.key}x: unknown {table.noun} (did you mean '{base.key}'?)"))
        chosen = next((o for o in opts if o.kind == "str" and o.choices), None)
        if chosen is not None:
            out.append((table, "not one of the choices", chosen.key, "zzz",
                        f"{written(_shown(table, chosen), 'zzz')}: must be one of "
                        + ", ".join(repr(c) for c in chosen.choices)))
    return out


CASES = _cases()


def test_every_table_meets_every_failure_class():
    names = {t.name for t in tables()}
    assert names == set(ENTRY)
    classes = {(t.name, c) for t, c, *_ in CASES}
    for name in names:
        assert {c for n, c in classes if n == name} >= {"out of range", "wrong type", "missing", "unknown"}, name
    assert {n for n, c in classes if c == "not one of the choices"} == {"simulator", "training", "adaptation", "rul"}


@pytest.mark.parametrize("table, failure, key, value, expected", CASES,
                         ids=[f"{t.name}-{c}" for t, c, *_ in CASES])
def test_each_refusal_is_the_one_sentence(table, failure, key, value, expected):
    with pytest.raises(ConfigError) as err:
        ENTRY[table.name](key, value)
    message = str(err.value)
    assert message.endswith(expected), (failure, message)
    assert ONE_SHAPE.match(message) and "\n" not in message, message


def test_every_default_passes_its_own_declaration():
    for table in tables():
        for opt in table:
            value = opt.default_value()
            if opt.kind == "tables":
                assert value and opt.check(value) == value
            elif value is not None or opt.optional:
                checked = opt.check(value)
                assert checked == value or list(checked) == list(value), (table.name, opt.key)


def test_cross_field_rules_speak_the_same_sentence():
    refusals = []
    for call in (lambda: config.resolve({"fault.type": "ball"}),
                 lambda: TrainConfig.preset(augment_gain=(2.0, 1.0)),
                 lambda: TrainConfig.preset(windows="grid"),
                 lambda: AdaptConfig(portion=0.6).check(),
                 lambda: dg.Degradation(initial_spall_mm=2.0, failure_spall_mm=1.5),
                 lambda: tj.load_spec(LIVES, {"life.interval_s": 0.05})):
        with pytest.raises(ConfigError) as err:
            call()
        refusals.append(str(err.value))
    assert all(ONE_SHAPE.match(m) and ": must be " in m for m in refusals), refusals
    assert refusals[0] == "fault.size_mm = 0.0: must be > 0 for fault.type = 'ball'"
    assert refusals[3] == "portion = 0.6: must be <= portion_max = 0.5"
    assert str(refuse("--guard-changes", -1, "an integer >= 0")) == "--guard-changes -1: must be an integer >= 0"


def test_a_near_key_is_found_beside_its_table_prefix():
    with pytest.raises(ConfigError, match=r"^degradation.paris_exponnt: unknown degradation key \(did you mean "
                                          r"'degradation.paris_exponent'\?\)$"):
        dg.Degradation.from_mapping({"paris_exponnt": 3})
    with pytest.raises(ConfigError, match=r"^degradation.zzzzzzzz: unknown degradation key \(faultgen keys lists them\)$"):
        dg.Degradation.from_mapping({"zzzzzzzz": 3})


def test_values_are_coerced_as_each_option_set_always_did():
    assert config.resolve({"bearing.preset": "paper-6205", "bearing.n_balls": 9.0})["bearing.n_balls"] == 9  # a whole float is a simulator integer
    with pytest.raises(ConfigError, match=r"^epochs = 2.0: must be an integer >= 1$"):
        TrainConfig().set("epochs", 2.0)  # a training integer is an integer
    assert dg.Degradation.from_mapping({"paris_exponent": 3}).paris_exponent == 3.0
    assert type(rul.RulOptions.from_mapping({"lr": 1}).lr) is float
    spec = tj.load_spec(LIVES)
    assert spec.conditions == ((1800.0, 4000.0), (1650.0, 4200.0), (1500.0, 5000.0)) and spec.seed == 2012


# The simulator's config hash of every shipped config, computed by the code of before the one registry (the
# registry of simulator keys alone): a config's hash names every record and corpus made from it, so a
# change here is a change of every corpus.  configs/pronostia.toml is a lives config (its keys make no
# simulator config).
CONFIG_SHA256 = {
    "cwru_ball.toml": "fc77a665e638e803caa78891dcddbc92534d30e052d077de5097dcf788c30f7e",
    "cwru_inner_race.toml": "97660870c71ff0cbe420ca4b08a89fed4b1b0b8c98108cad250998154e8c0d27",
    "cwru_normal.toml": "ff4e8e83e367695911e5c60f5962c0ba72027f5f82041e80b1cf1a89df2c73ea",
    "cwru_outer_race.toml": "efb19860a9f26e91253f343893d504f731541161e9006d7ef3df8d39f9aa3871",
    "cwru_sim2real.toml": "98bb2abfa7e4192dcf9a51ff7e2d6b70da4609cf9e79eccecb7919d1e4ddcc13",
    "default.toml": "59e96691707a932e3a0ee7fbdbacf5390d0ae1c2678e855a6bf8a69f97b84d3a",
    "existing_model_1750rpm.toml": "dbcba45a13991c5aa16717016d8cf107f510d6b82b52f1a4cbe5ae1f138cb81d",
    "paper_1000rpm.toml": "8bded39a4d43b6fb9e17ba5db230aedc5f91f7996c04a28e625c8fa7a84d8981",
    "paper_1750rpm.toml": "cedb63c389e04c6cc8a6d4a01625b21f5b709cf5f2aaf0fb5ceca65cba295267",
    "smoke.toml": "49818eaa884d6a203a3f434d0201c0eb6042efd3c26563d5c3b561f7411925ac",
    "template_sim2real.toml": "f2cb2786e2183253d23e654146e5ced6509e39dd5ec02d27b8ba3adec0d55cf0",
}


@pytest.mark.parametrize("name", sorted(CONFIG_SHA256))
def test_the_simulator_config_hash_of_every_shipped_config_is_unchanged(name):
    from generator.corpus import spec as sweep_spec

    path = ROOT / "configs" / name
    doc = config.read_toml(path)
    if {"sweep", "static"} & set(doc):
        got = sweep_spec.spec_sha256(sweep_spec.load_spec(path))
    else:
        got = hashlib.sha256(config.to_json(config.load(path)).encode()).hexdigest()
    assert got == CONFIG_SHA256[name]


def test_every_shipped_config_is_hashed():
    shipped = {p.name for p in (ROOT / "configs").glob("*.toml")} - {"pronostia.toml"}
    assert shipped == set(CONFIG_SHA256)


def test_the_training_and_adaptation_config_hashes_are_unchanged():
    """What a model file's config_sha256 covers, for the recipes' and adapt's defaults (computed as above)."""
    import dataclasses

    from generator.io.hashing import canonical_sha256

    assert canonical_sha256(TrainConfig.preset("sim2real").identity()) == \
        "8b7963920168f9e3e3e8000eed62e6dce2fb9a955267ee4287876bfba3e83400"
    assert canonical_sha256(TrainConfig.preset("plain").identity()) == \
        "e6d519fa664d265c723cf93ed962036be18393de5933c19ae76c388195a5249c"
    assert canonical_sha256(dataclasses.asdict(AdaptConfig())) == \
        "6a1cee9611399501a25030f52fabc776c597dd497cc49446818e7d289731251d"


@pytest.mark.parametrize("argv", [
    ["train", "--data", "D", "--out", "M.pt", "--threads", "0"],
    ["adapt", "--model", "M.pt", "--cwru", "D", "--out", "A.pt", "--threads", "0"],
    ["evaluate", "--model", "M.pt", "--cwru", "D", "--stride", "0"],
    ["life", "simulate", "configs/pronostia.toml", "--out", "L", "--lives", "0"],
    ["life", "simulate", "configs/pronostia.toml", "--out", "L", "--lives", "2", "--jobs", "0"],
], ids=lambda a: f"{a[0]}-{a[-2]}")
def test_command_line_counts_are_refused_in_the_same_sentence(argv, tmp_path, monkeypatch, capsys):
    from generator.cli import main

    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    argv = [str(tmp_path / a) if a in ("D", "M.pt", "A.pt", "L") else a for a in argv]
    (tmp_path / "D").mkdir()
    if "--model" in argv:
        (tmp_path / "M.pt").write_bytes(b"")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"faultgen: error: {argv[-2]} 0: must be an integer >= 1"
    assert not (tmp_path / "L").exists() and not (tmp_path / "A.pt").exists()


def test_a_life_s_severe_stage_needs_a_spall():
    with pytest.raises(ConfigError, match=r"^life.severe_spall_mm = -1: must be a number > 0 mm$"):
        tj.load_spec(Path(__file__).resolve().parents[1] / "configs" / "pronostia.toml", {"life.severe_spall_mm": -1})
