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
    from benchmarks.render_docs import COMMANDS, render

    pages = render(tmp_path)
    for name in ("table2.md", "likeness.md", "adaptation.md", "cost.md"):
        assert "Not measured in this tree" in pages[name]
        assert not re.search(r"\| [\d.]+ \|", pages[name]), name
    assert COMMANDS["sim2real.json"] in pages["sim-to-real.md"]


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
    files = [ROOT / "README.md", ROOT / "CHANGELOG.md", *(ROOT / "docs").rglob("*.md")]
    hits = [f"{f.relative_to(ROOT)}:{i}: {line.strip()[:80]}" for f in files
            for i, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1) if DEVELOPMENT_WORDS.search(line)]
    assert not hits, hits
