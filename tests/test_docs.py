"""The documentation: generated pages are current, the front page is short and its test command is CI's,
and the pages speak of the software only."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def test_the_keys_reference_is_what_faultgen_keys_prints(capsys):
    from generator.cli import main

    assert main(["keys", "--markdown"]) == 0
    printed = capsys.readouterr().out
    committed = (ROOT / "docs" / "reference" / "keys.md").read_text(encoding="utf-8")
    assert committed == printed, ("docs/reference/keys.md is stale: run "
                                  "`faultgen keys --markdown > docs/reference/keys.md`")


def test_the_keys_reference_lists_every_registry_key_once():
    """Each table of the option registry has its section, which lists each of its keys once."""
    from generator.commands.keys import keys_page, tables

    page = keys_page()
    assert len(tables()) == 6
    for table in tables():
        rows = page.split(f"\n## {table.title}\n", 1)[1].split("\n## ", 1)[0].splitlines()
        for opt in table:
            assert sum(row.startswith(f"| `{opt.key}` |") for row in rows) == 1, (table.name, opt.key)


def test_the_validation_pages_are_what_the_renderer_writes():
    from benchmarks.render_docs import PAGES, render

    pages = render()
    assert set(pages) == {p.name for p in PAGES.glob("*.md")}, "docs/validation holds a page the renderer does not write"
    for name, text in pages.items():
        assert (PAGES / name).read_text(encoding="utf-8") == text, (
            f"docs/validation/{name} is stale: run `python -m benchmarks.render_docs`")


def test_the_figures_the_validation_pages_show_exist():
    from benchmarks.render_docs import PAGES, render

    for name, text in render().items():
        for target in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
            assert (PAGES / target).resolve().is_file(), (name, target)


def test_every_result_says_which_commit_date_and_machine_produced_it():
    files = sorted((ROOT / "docs" / "results").glob("*.json"))
    assert files
    for f in files:
        doc = json.loads(f.read_text(encoding="utf-8"))
        assert re.fullmatch(r"[0-9a-f]{12}(\+changes)?", doc["commit"]), f
        assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", doc["date"]), f
        assert doc["machine"]["cpu"] and doc["machine"]["cpus"] >= 1, f
        assert doc["figures"] and doc["command"].startswith("python benchmarks/"), f


def test_a_missing_result_gives_its_command_not_a_figure(tmp_path):
    """With no results at all every page says how to measure, and holds no figure of its own."""
    from benchmarks.render_docs import COMMANDS, PAGE_LIST, render

    pages = render(tmp_path)
    for name in ("table2.md", "likeness.md", "adaptation.md", "cost.md", "predictions.md", "prognostics.md",
                 "integrity.md", "own-machine.md"):
        assert "Not measured in this tree" in pages[name]
        assert not re.search(r"\| [\d.]+ \|", pages[name]), name
    for page, _, names, _ in PAGE_LIST:
        for name in names:
            assert COMMANDS[name] in pages[page], (page, name)


def test_every_result_and_command_belongs_to_a_page():
    """A result file no page reads, or a command no page lists, is a figure that reaches no reader."""
    from benchmarks.render_docs import COMMANDS, PAGE_LIST, RESULTS

    read = {name for _, _, names, _ in PAGE_LIST for name in names}
    assert read == set(COMMANDS)
    assert {f.name for f in RESULTS.glob("*.json")} <= read


def test_results_record_the_figure_lines_a_benchmark_prints(tmp_path, capsys):
    from benchmarks.results import parse_figures, recording

    out = tmp_path / "r.json"
    with recording(out, "benchmarks/x.py", ["--json", str(out)]) as rec:
        print("a table row 1.0 2.0")
        print("speed_ms=12.5 ratio=1.8")
        print("same=True")
        rec.data["rows"] = [1, 2]
    doc = json.loads(out.read_text())
    assert doc["figures"] == {"speed_ms": 12.5, "ratio": 1.8, "same": "True"} and doc["rows"] == [1, 2]
    assert "speed_ms=12.5" in capsys.readouterr().out  # still printed
    assert parse_figures("x=1 y\nz=2") == {"z": 2}


def test_a_failed_benchmark_writes_no_result(tmp_path):
    from benchmarks.results import recording

    out = tmp_path / "r.json"
    with pytest.raises(RuntimeError):
        with recording(out, "benchmarks/x.py", []):
            print("speed_ms=1")
            raise RuntimeError("boom")
    assert not out.exists()


def test_the_readme_is_short_and_its_test_command_is_what_ci_runs():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 200
    block = readme.split("## Tests", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0].strip()
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert block in ci, "the README's test command is not the one .ci/run runs"
    assert "mkdocs build --strict" in ci


def test_every_page_of_the_site_is_in_its_nav():
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    for page in (ROOT / "docs").rglob("*.md"):
        assert f" {page.relative_to(ROOT / 'docs').as_posix()}" in nav, page


DEVELOPMENT_WORDS = re.compile(r"\b(sessions?|helpers?|coordinators?|issues? \d+)\b", re.IGNORECASE)


def test_the_front_page_and_the_docs_speak_of_the_software_only():
    files = [ROOT / "README.md", ROOT / "CHANGELOG.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "configs").glob("*.toml"),
             *(ROOT / "datasets").rglob("*.md")]
    hits = [f"{f.relative_to(ROOT)}:{i}: {line.strip()[:80]}" for f in files
            for i, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1) if DEVELOPMENT_WORDS.search(line)]
    assert not hits, hits


def test_the_code_and_its_tests_speak_of_the_software_only():
    """Comments and docstrings of the package, the tests and the benchmarks name no development process
    (a process *session* of the operating system, ``start_new_session``, is software)."""
    words = re.compile(r"\b(helpers? (?:engineer|agent)|coordinators?|issues? \d+|(?:work|development) sessions?)\b",
                       re.IGNORECASE)
    files = [p for d in ("generator", "tests", "benchmarks") for p in (ROOT / d).rglob("*.py")
             if p != Path(__file__).resolve()]  # this file holds the patterns
    hits = [f"{f.relative_to(ROOT)}:{i}: {line.strip()[:80]}" for f in files
            for i, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1) if words.search(line)]
    assert not hits, hits


# The pages of the user guide whose figures live on rendered validation pages: they describe and link.
PROSE_PAGES = ("predictions.md", "prognostics.md", "own-machine.md", "integrity.md")
MEASURED = [
    re.compile(r"(?<![\w.])\d+\.\d{3,}(?![\w.])"),  # a score or a ratio: 0.767, 0.2038
    re.compile(r"(?<![\w.])\d+\.\d+ ?(?:s|ms|min|h|MB|GB|kB|MB/s|GiB)(?![\w/])"),  # a timing or a size: 28.4 s
    re.compile(r"(?<![\w.])\d+\.\d+ ?%"),  # a measured share: 96.4 %
    re.compile(r"\b[a-z][a-z0-9_.]*=[-+]?\d+\.\d+"),  # a benchmark's figure line quoted: ece=0.1269
]
PRINTED_LINE = re.compile(r"\s*(?:[A-Za-z_][\w.]*=\S+\s+)*[A-Za-z_][\w.]*=[-+]?\d\S*\s*")  # name=value ... only
NOT_MEASURED = {  # numbers of the prose pages that no benchmark measures
    "0.075": "the default of degradation.initiation_life_factor",
    "0.0004": "the default of degradation.growth_coefficient",
    "0.001": "PRONOSTIA's quantum in g; the lower bound of a parameter's range",
    "0.003": "the RUL model's learning rate (RulOptions.lr)",
    "0.1 s": "the length of a PRONOSTIA snapshot",
    "0.417": "the lower end of init's anti-alias band, a fraction of the model rate",
    "0.483": "the upper end of init's anti-alias band and envelope bands, a fraction of the model rate",
    "9.80665": "standard gravity in m/s^2 (a record index's scale for samples in g)",
}


def typed_figures(text: str) -> list[str]:
    """The measured-looking figures of a Markdown page typed by hand: scores and ratios of three or more
    decimals, timings and sizes with decimals, decimal percentages and quoted ``name=value`` figures in the
    prose, and, in code blocks, lines of ``name=value`` figures only (a benchmark's output pasted); numbers in
    :data:`NOT_MEASURED` pass."""
    hits, fence = [], False
    for i, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith(("```", "~~~")):
            fence = not fence
            continue
        if fence or line.startswith("    "):
            if PRINTED_LINE.fullmatch(line):
                hits.append(f"{i}: {line.strip()}")
            continue
        found = sorted({m.span() for p in MEASURED for m in p.finditer(line) if m.group(0) not in NOT_MEASURED})
        hits += [f"{i}: {line[a:b]}" for a, b in found if not any(c <= a and b <= d and (c, d) != (a, b)
                                                                  for c, d in found)]  # the longest of overlaps
    return hits


def test_the_check_for_typed_figures_finds_them():
    page = ("Window macro 0.767 at 600 rpm, 28.4 s a life, 96.4 % right (`ece=0.1269`).\n\n"
            "```text\nadapt_gain_min=-0.0082\n```\n\n    record_accuracy=0.7391\n")
    assert [h.split(": ", 1)[1] for h in typed_figures(page)] == [
        "0.767", "28.4 s", "96.4 %", "ece=0.1269", "adapt_gain_min=-0.0082", "record_accuracy=0.7391"]
    allowed = "a 0.1 s snapshot, 8 turns, 70 % coverage, `--set epochs=6`, T = 2, lr 0.003\n"
    assert typed_figures(allowed) == []


@pytest.mark.parametrize("page", PROSE_PAGES)
def test_the_user_guide_types_no_measured_figure(page):
    """Measured figures live on the validation pages, written from the benchmarks' results; the user guide
    describes and links to them."""
    hits = typed_figures((ROOT / "docs" / page).read_text(encoding="utf-8"))
    assert not hits, (f"docs/{page} types measured figures by hand: render them from a benchmark's JSON "
                      f"(benchmarks/render_docs.py) and link to the page: {hits}")



@pytest.mark.slow
def test_the_own_machine_benchmark_records_what_the_path_did(tmp_path):
    """benchmarks/own_machine.py on rig B, small (2 s records, 4 per class): the figures of its JSON are those
    of the files the commands wrote, and the rigs' page renders them."""
    from benchmarks.own_machine import main
    from benchmarks.render_docs import page_own_machine

    out = tmp_path / "results" / "own_machine_rig_b.json"
    out.parent.mkdir()
    assert main(["--rigs", "rig_b", "--seconds", "2", "--records", "4", "--work", str(tmp_path / "w"), "--keep",
                 "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    f, rig = doc["figures"], doc["rigs"]["rig_b"]
    res = json.loads((tmp_path / "w" / "rig_b" / "rig.json").read_text())
    assert f["rig_b.window_macro"] == round(res["macro_accuracy"], 3)
    assert f["rig_b.windows"] == sum(p["windows"] for p in res["per_record"])
    assert f["rig_b.corpus_records"] == 4 * len(rig["classes"]) == 12 and f["rig_b.records"] == 18
    assert f["rig_b.model_fs_hz"] == 25000 and f"window: {f['rig_b.window']} samples" in "\n".join(rig["init_output"])
    assert all(f[f"rig_b.{s}_wall_s"] > 0 for s in ("init", "sweep", "train", "evaluate"))
    page = page_own_machine(out.parent)
    assert f"**{f['rig_b.window_macro']:.3f}** ({f['rig_b.windows']} windows)" in page
    assert "Not measured in this tree: `docs/results/own_machine_rig_a.json`" in page


def _with_every_option(synopsis: str) -> str:
    """A usage synopsis as one command that gives every option: ``[--x X]`` -> ``--x X``, ``(A | B)`` and
    ``a|b`` -> the first, a group that repeats (``[--data D2 ...]``) dropped."""
    line = re.sub(r"\[[^\[\]]*\.\.\.[^\[\]]*\]", "", synopsis)
    while re.search(r"\[[^\[\]]*\]", line):
        line = re.sub(r"\[([^\[\]]*)\]", r"\1", line)
    line = re.sub(r"\(([^()|]*)\|[^()]*\)", r"\1", line)
    return re.sub(r"(?<![\w'])([\w.-]+)\|[\w.|-]+", r"\1", line)


def _documented_commands():
    """Every ``faultgen ...`` line of the bash blocks of README.md and the docs (continuations joined,
    comments dropped), with the page it is on."""
    import shlex

    pages = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    found = []
    for page in pages:
        blocks, inside = [], None
        for line in page.read_text(encoding="utf-8").splitlines():
            if line.lstrip().startswith("```"):
                if inside is None:
                    inside = []
                else:
                    blocks.append("\n".join(inside))
                    inside = None
            elif inside is not None:
                inside.append(line)
        for block in blocks:
            for line in block.replace("\\\n", " ").splitlines():
                line = line.strip().removeprefix("$ ")
                if not line.startswith("faultgen "):
                    continue
                line = _with_every_option(line)
                words = shlex.split(line, comments=True)
                for cut in ("&&", "|", ";", ">"):  # the first command of a chain
                    if cut in words:
                        words = words[:words.index(cut)]
                found.append((page.relative_to(ROOT).as_posix(), words[1:]))
    return found


def test_every_documented_command_line_is_one_the_command_line_accepts(capsys):
    """A command of the README or the docs with a misspelt subcommand or option, or a missing argument,
    is refused by faultgen's own parser (nothing is run)."""
    from generator.cli import build_parser

    commands = _documented_commands()
    assert len(commands) >= 20 and any(w[:2] == ["life", "simulate"] for _, w in commands)
    parser = build_parser()
    bad = []
    for page, words in commands:
        if "..." in words or any(w.startswith("<") for w in words):  # an elided line, not a command
            continue
        try:
            parser.parse_args(words)
        except SystemExit as exc:
            err = capsys.readouterr().err.strip().splitlines()[-1]
            if exc.code not in (0, None) and not re.search(r"invalid (?:int|float) value: '[A-Z][A-Z0-9_]*'", err):
                bad.append(f"{page}: faultgen {' '.join(words)}: {err}")  # a placeholder (N, K) is no mistake
    capsys.readouterr()
    assert not bad, "\n".join(bad)
