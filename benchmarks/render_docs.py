"""Write the validation pages of the documentation from the benchmarks' JSON results.

    python -m benchmarks.render_docs [--results docs/results] [--out docs/validation] [--no-figures]

Reads the files of ``docs/results/`` (each written by a benchmark's ``--json``, or by
``python -m benchmarks.results OUT.json -- BENCHMARK ARGS`` for a benchmark without one, with the commit, date
and machine of its run: :mod:`benchmarks.results`) and writes ``docs/validation/*.md``: every figure and
table on those pages comes from these files, and each page says which run produced it.  A result that is
missing is not filled in: its page gives the command that measures it (:data:`COMMANDS`).  It also draws the
sim-to-real confusion matrix (``docs/figures/sim2real_confusion.png``) from the same results, unless
``--no-figures``.  ``tests/test_docs.py`` fails when a committed page differs from what this writes.

Where the figures of the user guide go.  The pages that explain (predictions, prognostics, integrity, your
own machine) keep no measured figure: their figures are on validation pages of their own
(``validation/predictions.md``, ``prognostics.md``, ``integrity.md``, ``own-machine.md``), and the guide
describes what is measured and links there.  Rendering marked blocks inside the guide's pages was the other
way; it was not taken because (1) a page that is partly generated is edited by hand and by this command, so
every hand edit near a block risks a stale-page failure or an overwritten sentence, while a page that is
wholly generated has one author; (2) the guide's sentences that interpret a figure ("0.127, above its floor
of 0.077") go stale silently when the benchmark is run again, while a link to a page rendered from the
latest result cannot; (3) the pages keep one shape, with the run's provenance beside the figures it
produced, and a test can hold the guide to "no measured figure typed by hand" without exceptions for
blocks.  The price is one click from the explanation to its figures.

To measure again: run the benchmark's command (:data:`COMMANDS`, listed on ``validation/index.md``) into
``docs/results/NAME.json``, then this command.  The JSON keeps the benchmark's own format (its ``--json``
output, or its ``name=value`` lines under ``figures`` and the lines it printed under ``printed``), so a
benchmark that prints a new figure shows it without a change here (the predictions page lists every figure
of its run).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path
from statistics import mean

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
PAGES = ROOT / "docs" / "validation"
FIGURES = ROOT / "docs" / "figures"
CLASSES = ("normal", "outer_race", "inner_race", "ball")
CLASS_NAMES = {"normal": "normal", "outer_race": "outer race", "inner_race": "inner race", "ball": "ball"}

# result file -> the command that writes it
COMMANDS = {
    "table2.json": "python benchmarks/table2.py --json docs/results/table2.json --plot docs/figures/paper_1750rpm.png",
    "likeness.json": "python benchmarks/likeness.py --cwru DIR --json docs/results/likeness.json --plots docs/figures",
    "sim2real.json": "python benchmarks/sim2real_cwru.py --cwru DIR --json docs/results/sim2real.json",
    "signatures.json": ("python -m benchmarks.results docs/results/signatures.json -- benchmarks/cwru_signatures.py "
                        "--cwru DIR --json SIGNATURES_ROWS.json"),
    "adaptation.json": ("python -m benchmarks.results docs/results/adaptation.json -- benchmarks/adapt_cwru.py "
                        "--model M.pt --threads 1 --cwru DIR"),
    "cost.json": "python benchmarks/bench_simulate.py --repeats 7 --json docs/results/cost.json",
    "sweep.json": "python benchmarks/bench_sweep.py --json docs/results/sweep.json",
    "dataloader.json": "python benchmarks/bench_dataloader.py --json docs/results/dataloader.json",
    "predictions.json": ("python -m benchmarks.results docs/results/predictions.json -- benchmarks/predictions_cwru.py "
                         "--model M.pt --threads 1"),
    "life_real.json": ("python -m benchmarks.results docs/results/life_real.json -- benchmarks/life_real.py "
                       "--runs RUNS --json LIFE_REAL_ROWS.json"),
    "rul.json": ("python -m benchmarks.results docs/results/rul.json -- benchmarks/rul_pronostia.py "
                 "--model RUL.pt --runs RUNS --json RUL_ROWS.json"),
    "rul_vibration.json": ("python -m benchmarks.results docs/results/rul_vibration.json -- benchmarks/rul_pronostia.py "
                           "--model RUL_VIBRATION.pt --runs RUNS --json RUL_ROWS.json"),
    "rul_lobo.json": "python benchmarks/rul_lobo.py --data LIVES --runs RUNS --json docs/results/rul_lobo.json",
    "life_cost.json": "python benchmarks/bench_life.py --lives 4 --json docs/results/life_cost.json",
    "life_likeness.json": ("python -m benchmarks.results docs/results/life_likeness.json -- benchmarks/life_likeness.py "
                           "--lives 6 --runs RUNS --plot docs/figures/life_likeness.png"),
    "integrity.json": "python benchmarks/bench_integrity.py --json docs/results/integrity.json",
    "own_machine_rig_a.json": ("python benchmarks/own_machine.py --rigs rig_a --window-baseline 4096 "
                               "--json docs/results/own_machine_rig_a.json"),
    "own_machine_rig_b.json": "python benchmarks/own_machine.py --rigs rig_b --export --json docs/results/own_machine_rig_b.json",
    "own_machine_rig_c.json": "python benchmarks/own_machine.py --rigs rig_c --json docs/results/own_machine_rig_c.json",
}
GENERATED = ("<!-- Generated by `python -m benchmarks.render_docs` from docs/results/*.json; do not edit: "
             "tests/test_docs.py fails when this page differs from what the command writes. -->\n")


def load(results: Path, name: str) -> dict | None:
    path = results / name
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None


def fmt(value, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    return f"{value:.{digits}f}"


def provenance(doc: dict, name: str) -> str:
    """One paragraph: which run produced the figures of ``doc``."""
    m = doc.get("machine", {})
    load_avg = m.get("load_average")
    versions = ", ".join(f"{k} {v}" for k, v in doc.get("versions", {}).items())
    where = f"{m.get('cpu', 'unknown CPU')}, {m.get('cpus', '?')} CPUs" + (
        f", load average {' / '.join(fmt(x, 2) for x in load_avg)} at the start" if load_avg else "")
    command = " ".join(Path(t).name if t.startswith("/") else t for t in doc.get("command", COMMANDS[name]).split())
    return (f"Measured at commit `{doc.get('commit', 'unknown')}` on {doc.get('date', 'an unknown date')}, "
            f"on {where} ({versions}), by `{command}` "
            f"(`docs/results/{name}`).\n")


def missing(name: str) -> str:
    return (f"Not measured in this tree: `docs/results/{name}` is missing.  It is written by\n\n"
            f"```bash\n{COMMANDS[name]}\n```\n\nafter which `python -m benchmarks.render_docs` writes this page "
            "again.\n")


def table(head: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out) + "\n"


# --- pages -------------------------------------------------------------------------------------------------

def page_table2(results: Path) -> str:
    doc = load(results, "table2.json")
    parts = ["# Table 2 of the paper\n", GENERATED,
             "`benchmarks/table2.py` simulates the paper's operating points from the shipped configs "
             "(`configs/paper_1000rpm.toml`, `configs/paper_1750rpm.toml`, `configs/existing_model_1750rpm.toml`: "
             "500 N radial load, a 0.2 mm outer-race defect, dt = 1e-5 s, 2 s at 100 kHz) with the paper's "
             "kinematics (Eq. 20), the textbook kinematics and the paper's \"existing model\" (no contact "
             "deformation, textbook kinematics), and reads the strongest line of the envelope spectrum and its "
             "2nd-4th harmonics divided by the harmonic number, beside the kinematic BPFO of the simulated "
             "record and the value of the paper's Table 2.\n"]
    if doc is None:
        return "\n".join(parts + [missing("table2.json")])
    rows = [[r["model"], str(r["rpm"]), fmt(r["peak_hz"], 2), " ".join(fmt(h, 2) for h in r["harmonics_over_k_hz"]),
             fmt(r["bpfo_model_hz"], 2), fmt(r["paper_hz"], 1), fmt(r["peak_hz"] - r["paper_hz"], 2)]
            for r in doc["rows"]]
    parts.append(table(["model", "rpm", "envelope peak (Hz)", "2nd-4th harmonic / k (Hz)", "BPFO of the record (Hz)",
                        "paper, Table 2 (Hz)", "peak - paper (Hz)"], rows))
    parts.append("The fault line follows the cage speed: the paper's frequencies come from Eq. (20)'s cage speed "
                 "with R_o = D_o/2, not from the deformation terms, which change the excitation (how strong the "
                 "line is), not where it lies ([the model](../model.md)).\n")
    by = {(r["variant"], r["rpm"]): r for r in doc["rows"]}
    between = [rpm for (v, rpm), r in by.items() if v == "existing" and ("standard", rpm) in by and ("paper", rpm) in by
               and min(by["standard", rpm]["peak_hz"], by["paper", rpm]["peak_hz"]) < r["paper_hz"]
               < max(by["standard", rpm]["peak_hz"], by["paper", rpm]["peak_hz"])]
    if between:
        parts.append(f"At {' and '.join(str(x) for x in between)} rpm the paper's \"existing model\" value lies "
                     "between the lines of the two kinematics: no reading of its equations gives it.\n")
    parts.append(provenance(doc, "table2.json"))
    if (ROOT / "docs" / "figures" / "paper_1750rpm.png").is_file():
        parts.append("![the paper's model at 1750 rpm: time signal and envelope spectrum](../figures/paper_1750rpm.png)\n")
    return "\n".join(parts)


def page_likeness(results: Path) -> str:
    doc = load(results, "likeness.json")
    parts = ["# Likeness to real records\n", GENERATED,
             "`benchmarks/likeness.py` simulates each of `configs/cwru_normal.toml`, `cwru_outer_race.toml`, "
             "`cwru_inner_race.toml` and `cwru_ball.toml` and puts the record beside the 1797 rpm drive-end CWRU "
             "record it imitates with `faultgen compare`: the normalised log-PSD distance (Welch, 1024-sample "
             "segments, each PSD divided by its sum, RMS of the dB difference over 100-5500 Hz) and the kurtosis "
             "ratio simulated / real.  The configs' machine was fitted jointly to these four records "
             "([the model](../model.md#the-machine-around-the-bearing)); nothing was fitted to the 1772 and 1750 "
             "rpm records.  The target the fit aimed at: a distance of at most 5 dB and a kurtosis ratio within "
             "1/1.5-1.5.\n"]
    if doc is None:
        return "\n".join(parts + [missing("likeness.json")])
    reps = doc["reports"]
    parts.append(f"Records of {fmt(doc['duration_s'], 1)} s, seed {doc['seed']}.\n")
    rows = []
    for cls, r in reps.items():
        ok = (r["psd_distance_db"] <= 5.0, 1 / 1.5 <= r["kurtosis_ratio"] <= 1.5)
        rows.append([CLASS_NAMES.get(cls, cls), f"`{r['config']}`", f"`{r['record']}`", fmt(r["psd_distance_db"], 2),
                     fmt(r["kurtosis_ratio"], 2), "yes" if ok[0] else "no", "yes" if ok[1] else "no"])
    parts.append(table(["class", "config", "real record", "PSD distance (dB)", "kurtosis ratio",
                        "distance <= 5 dB", "kurtosis in 1/1.5-1.5"], rows))
    parts.append("What `faultgen compare` reports for each pair (simulated / real):\n")
    rows = []
    for cls, r in reps.items():
        s, q = r["simulated"], r["real"]
        rows.append([CLASS_NAMES.get(cls, cls), f"{fmt(s['rms'], 2)} / {fmt(q['rms'], 2)}",
                     f"{fmt(s['kurtosis'], 1)} / {fmt(q['kurtosis'], 1)}",
                     f"{fmt(s['energy_2_4khz_fraction'], 2)} / {fmt(q['energy_2_4khz_fraction'], 2)}",
                     f"{fmt(s['spectrum_peak_hz'], 0)} / {fmt(q['spectrum_peak_hz'], 0)}",
                     f"{fmt(s['envelope_peak_hz'], 2)} / {fmt(q['envelope_peak_hz'], 2)}",
                     f"{s['signature']} / {q['signature']}"])
    parts.append(table(["class", "RMS (m/s^2)", "kurtosis", "energy 2-4 kHz", "spectrum peak (Hz)",
                        "envelope peak (Hz)", "signature"], rows))
    parts.append(provenance(doc, "likeness.json"))
    for cls in reps:
        if (ROOT / "docs" / "figures" / f"compare_{cls}.png").is_file():
            parts.append(f"![{CLASS_NAMES.get(cls, cls)}: simulated and real](../figures/compare_{cls}.png)\n")
    return "\n".join(parts)


def speed_table(tables: dict) -> str:
    speeds = []
    for key in tables:
        speed = key.split("/", 1)[0]
        if speed not in speeds:
            speeds.append(speed)
    rows = []
    for speed in speeds:
        row = ["all records" if speed == "all" else speed]
        for c in CLASSES:
            v = tables.get(f"{speed}/{c}")
            row.append("-" if v is None else
                       f"{fmt(v['window_recall'])} ({round(v['record_recall'] * v['records'])}/{v['records']})")
        m = tables.get(f"{speed}/macro", {})
        row.append(f"{fmt(m.get('window_recall'))} / {fmt(m.get('record_recall'))}")
        rows.append(row)
    return table(["speed (rpm)", *(CLASS_NAMES[c] for c in CLASSES), "macro (window / record)"], rows)


def page_sim2real(results: Path) -> str:
    doc = load(results, "sim2real.json")
    sig = load(results, "signatures.json")
    parts = ["# Sim-to-real\n", GENERATED,
             "A classifier trained on synthetic records only, tested on every real CWRU drive-end record: the "
             "12 kHz fault records at 1797, 1772 and 1750 rpm and the normal baseline (48 kHz, resampled to "
             "12 kHz).  `benchmarks/sim2real_cwru.py` simulates the domain-randomised corpus of "
             "`configs/cwru_sim2real.toml` (speed, load, clearance, rotor mass, slip, sensor resonance, the "
             "machine around the bearing, defect size and position drawn per record), trains the default "
             "recipe on it (`sim2real`: a WDCNN ensemble on band envelope order spectra, a random gain and sign "
             "per window; what `faultgen train --data CORPUS --out M.pt --threads 1` runs), evaluates it, and "
             "trains a real-to-real reference for comparison (the same transform and network trained on the "
             "1797 and 1772 rpm records, tested on 1750 rpm).  With `--trained M.pt` it evaluates a model file "
             "trained that way.  Choices of the corpus and the recipe were made looking at the 1797 rpm records "
             "only; the only normal record is at 1797 rpm.\n"]
    if doc is None:
        parts.append(missing("sim2real.json"))
    else:
        res = doc["sim2real"]
        tc = doc.get("sim2real_config", {})
        model = doc.get("model")
        if model:
            parts.append(f"Model file `{model['file']}` (sha256 `{model['sha256'][:16]}...`): recipe "
                         f"`{tc.get('recipe')}`, {tc.get('members')} members, {tc.get('epochs')} epochs, window "
                         f"{tc.get('window')}, training seed {tc.get('seed')}.\n")
        else:
            parts.append(f"Trained in the same run: recipe `{tc.get('recipe')}`, {tc.get('members')} members, "
                         f"{tc.get('epochs')} epochs, window {tc.get('window')}, training seed {tc.get('seed')}.\n")
        parts.append("Window recall per speed and class; in brackets, records right by majority vote of their "
                     "windows:\n")
        parts.append(speed_table(doc["tables"]))
        parts.append(f"Window macro accuracy over all {len(res['per_record'])} records "
                     f"(`sim2real_macro_accuracy=`): **{fmt(res['macro_accuracy'], 4)}**; record accuracy "
                     f"{fmt(res['record_accuracy'], 3)}.  Real-to-real reference (1750 rpm, "
                     f"`real2real_macro_accuracy=`): {fmt(doc['real2real']['macro_accuracy'], 4)}.\n"
                     if "real2real" in doc else
                     f"Window macro accuracy: **{fmt(res['macro_accuracy'], 4)}**.\n")
        classes = res["classes"]
        conf = res["confusion"]
        rows = [[c, *(str(v) for v in row)] for c, row in zip(classes, conf)]
        parts.append("Confusion matrix (windows; rows: true class, columns: predicted):\n")
        parts.append(table(["true \\ predicted", *classes], rows))
        wrong = [r for r in res["per_record"] if not r["correct"]]
        if wrong:
            parts.append(f"The {len(wrong)} records wrong by majority vote:\n")
            parts.append(table(["record", "class", "predicted", "windows right"],
                               [[r["file"], r["class"], r["predicted"], fmt(r["window_accuracy"], 2)] for r in wrong]))
        parts.append(provenance(doc, "sim2real.json"))
        if (FIGURES / "sim2real_confusion.png").is_file():
            parts.append("![confusion matrix of the sim-to-real model](../figures/sim2real_confusion.png)\n")
    parts.append("## What limits it\n")
    parts.append("A model trained on bearing physics can only recognise a fault from what the physics puts in "
                 "the signal: impacts at the defect's kinematic frequency.  `benchmarks/cwru_signatures.py` (a "
                 "thin caller of `faultgen signatures`) asks of each drive-end record which fault class's "
                 "kinematic line (BPFO, BPFI, 2xBSF or BSF, within 1.5 %) stands highest over its local "
                 "background in the 2-5.5 kHz envelope spectrum, at least 4 times; a classifier right exactly on "
                 "the records that carry their own class's line scores the signature bound (a record-level macro "
                 "accuracy, to compare with the record column above).\n")
    if sig is None:
        parts.append(missing("signatures.json"))
        return "\n".join(parts)
    f = sig["figures"]
    rows = sig["rows"]
    counts = {c: (sum(r["diagnosable"] for r in rows if r["class"] == c), sum(r["class"] == c for r in rows))
              for c in CLASSES}
    parts.append(f"Measured: normal {counts['normal'][0]} of {counts['normal'][1]}, outer race "
                 f"{counts['outer_race'][0]} of {counts['outer_race'][1]} records, inner race "
                 f"{counts['inner_race'][0]} of {counts['inner_race'][1]} records, ball {counts['ball'][0]} of "
                 f"{counts['ball'][1]} records carry their class's line, so "
                 f"`signature_bound_macro_accuracy={f['signature_bound_macro_accuracy']:.4f}` "
                 f"(1797: {f['signature_bound_macro_accuracy_1797']:.3f}, "
                 f"1772: {f['signature_bound_macro_accuracy_1772']:.3f}, "
                 f"1750: {f['signature_bound_macro_accuracy_1750']:.3f}).\n")
    lacking = [r for r in rows if not r["diagnosable"]]
    wrong_files = set() if doc is None else {r["file"] for r in doc["sim2real"]["per_record"] if not r["correct"]}
    head = ["record", "class", "signature (normal: no line 4 times its background)"] + (["sim-to-real model by vote"] if doc else [])
    body = []
    for r in lacking:
        row = [r["record"], r["class"], r["signature"] or "none"]
        if doc:
            row.append("wrong" if r["file"] in wrong_files else "right")
        body.append(row)
    parts.append("The records without their own class's line:\n")
    parts.append(table(head, body))
    if doc:
        lacking_files = {r["file"] for r in lacking}
        both = len(wrong_files & lacking_files)
        parts.append(f"Of the {len(wrong_files)} records the sim-to-real model gets wrong, {both} are among these "
                     f"{len(lacking_files)}.\n")
    parts.append(provenance(sig, "signatures.json"))
    return "\n".join(parts)


ADAPT_FIGURES = [
    ("(a) transductive: adapted on all drive-end records, evaluated on them",
     "source_only_transductive_macro_accuracy", "uda_transductive_macro_accuracy"),
    ("(b) inductive: adapted on the 1797 rpm records, evaluated on 1772 and 1750 rpm",
     "source_only_inductive_macro_accuracy", "uda_inductive_macro_accuracy"),
    ("(c) fine-tuned on one labelled record per class at 1797 rpm, evaluated on 1772 and 1750 rpm",
     "source_only_fewshot1_macro_accuracy", "fewshot1_macro_accuracy"),
]


def page_adaptation(results: Path) -> str:
    doc = load(results, "adaptation.json")
    parts = ["# Adaptation\n", GENERATED,
             "`benchmarks/adapt_cwru.py` takes a sim-trained model (one per training seed) and measures three "
             "protocols on the CWRU drive-end records, each beside the same model's source-only figure (window "
             "macro accuracy): (a) `faultgen adapt` on all 46 records, evaluated on them; (b) `faultgen adapt` "
             "on the 16 records at 1797 rpm, evaluated on the 30 at 1772 and 1750 rpm (three classes: there is "
             "no normal record at those speeds); (c) `faultgen train --finetune` on one labelled record per class "
             "at 1797 rpm (`1797_Normal`, `1797_IR_7_DE12`, `1797_B_7_DE12`, `1797_OR@6_7_DE12`, chosen by a rule "
             "fixed beforehand: the smallest defect of each class), evaluated on 1772 and 1750 rpm.  The methods: "
             "[training, evaluation and adaptation](../machine-learning.md#adapting-to-your-machine).\n"]
    if doc is None:
        return "\n".join(parts + [missing("adaptation.json")])
    f = doc["figures"]
    words = doc.get("command", "").split()
    method = words[words.index("--method") + 1] if "--method" in words[:-1] else "cbst"
    models = words.count("--model")
    parts.append(f"Adaptation method `{method}`; {models or 'the'} source model{'s' if models > 1 else ''}"
                 + (" (the figures are means over them, the minimum and maximum in brackets)" if models > 1 else "")
                 + ".\n")
    rows = []
    for label, src, adapted in ADAPT_FIGURES:
        if src in f or adapted in f:
            rng = (f" ({fmt(f[adapted + '_min'])}-{fmt(f[adapted + '_max'])})" if adapted + "_min" in f else "")
            rows.append([label, fmt(f.get(src)), fmt(f.get(adapted)) + rng])
    parts.append(table(["protocol", "source-only", "adapted"], rows))
    if "adapt_seconds_max" in f:
        parts.append(f"The longest adaptation took {fmt(f['adapt_seconds_max'], 1)} s"
                     + (f"; evaluating the records once, {fmt(f['evaluate_seconds'], 1)} s in the same run"
                        if "evaluate_seconds" in f else "") + ".\n")
    parts.append(provenance(doc, "adaptation.json"))
    return "\n".join(parts)


COST = {  # figure -> what it measures
    "numba_ms_per_simulated_second": "the paper's model, fast 2-DOF kernel (ms CPU per simulated second)",
    "full_model_ms_per_simulated_second": "the richest bearing model's kernel (housing, ball defect, slip), "
                                          "as `simulate()` runs it",
    "python_ms_per_simulated_second": "baseline: the paper kernel run as Python (`NUMBA_DISABLE_JIT=1`)",
    "plain_simulate_ms_per_simulated_second": "whole `simulate()` of `configs/cwru_ball.toml`, machine off",
    "realistic_model_ms_per_simulated_second": "whole `simulate()` of `configs/cwru_ball.toml`, every effect of "
                                               "the machine on, 12 kHz output",
    "realistic_to_paper_kernel_ratio": "the realistic record over the paper kernel, timed alternately",
    "peak_rss_1s_mb": "peak resident memory of `faultgen simulate`, 1 s record (MB)",
    "peak_rss_60s_mb": "the same, 60 s record (MB)",
    "peak_rss_ratio_60s_to_1s": "60 s over 1 s",
    "bytes_per_output_sample_and_channel": "memory per extra output sample and channel (bytes)",
    "bytes_per_output_sample_and_channel_machine": "the same with every effect of the machine on (bytes)",
    "bytes_per_integration_step_and_channel_spline": "the spline resampler's memory per integration step and "
                                                     "channel (bytes)",
    "records_per_second_jobs1": "sweep, `--jobs 1` (records per second)",
    "records_per_second_jobs2": "sweep, `--jobs 2`, default backend",
    "parallel_efficiency": "jobs 2 over twice jobs 1",
    "write_overhead_percent": "share of the serial sweep outside `simulate()` (%)",
    "records_per_second_jobs2_loky": "sweep, `--jobs 2`, loky",
    "byte_identical": "the corpora of every run are the same bytes",
    "windows_per_second_workers0": "DataLoader, no worker process (windows per second)",
    "windows_per_second_workers2": "DataLoader, 2 worker processes",
    "baseline_numpy_in_memory_windows_per_second": "baseline: the same gather from an in-memory array",
}
COST_SECTIONS = [
    ("Simulation", "cost.json", "`benchmarks/bench_simulate.py`: CPU time per simulated second on one core with "
     "one numba thread, best of the repeats, each kernel against the same kernel run as Python in the same run; "
     "the realistic record against the paper kernel timed alternately (the machine's speed drifts within a run, "
     "so only figures of one run compare); peak resident memory of a 60 s record against a 1 s one, each in a "
     "process of its own."),
    ("Sweeps", "sweep.json", "`benchmarks/bench_sweep.py`: 400 one-second 12 kHz records of the paper-compatible "
     "model, shards of 50, `--jobs 1` and `--jobs 2` in the same run; the corpora must be byte-identical."),
    ("Data loading", "dataloader.json", "`benchmarks/bench_dataloader.py`: a corpus of 1.05 GB of 2048-sample "
     "float32 windows read from the page cache, shuffled batches of 256, through the loader `faultgen train` "
     "uses, against the same gather from memory."),
]


def page_cost(results: Path) -> str:
    parts = ["# Cost\n", GENERATED,
             "What a record, a corpus and a training batch cost.  Timings depend on the machine and on what "
             "else it runs: compare a figure with its baseline of the same run, not with another run's.\n"]
    for title, name, text in COST_SECTIONS:
        parts.append(f"## {title}\n")
        parts.append(text + "\n")
        doc = load(results, name)
        if doc is None:
            parts.append(missing(name))
            continue
        rows = [[f"`{k}`", str(v), COST.get(k, "")] for k, v in doc["figures"].items()]  # as printed
        parts.append(table(["figure", "value", "what"], rows))
        parts.append(provenance(doc, name))
    return "\n".join(parts)


# --- the pages the user guide links to: predictions, prognostics, integrity, own machine ---------------------

def printed_rows(doc: dict, first: str) -> list[tuple[dict, list[str]]]:
    """The lines of ``doc["printed"]`` whose first figure is ``first=`` (one line per target, say), each as
    its figures and the indented lines printed under it (the guard's line)."""
    from benchmarks.results import parse_figures

    out: list[tuple[dict, list[str]]] = []
    for line in doc.get("printed", []):
        if line.startswith(f"{first}="):
            out.append((parse_figures(line), []))
        elif out and line.startswith(" ") and line.strip():
            out[-1][1].append(line.strip())
    return out


def figures_of(doc: dict) -> dict:
    """A result's figures: its ``figures`` (the ``name=value`` lines it printed), else, for a benchmark's own
    JSON without them, its top-level numbers."""
    return doc.get("figures") or {k: v for k, v in doc.items() if isinstance(v, (int, float))}


def figure_list(doc: dict, skip=()) -> str:
    """Every figure of a result, as printed: the table that keeps a page whole when a benchmark prints more."""
    rows = [[f"`{k}`", f"`{v}`"] for k, v in figures_of(doc).items() if not any(k.startswith(s) for s in skip)]
    return table(["figure", "value"], rows) if rows else ""


def sign(value) -> str:
    return "-" if value is None else f"{value:+.4f}"


PREDICTION_BARS = [  # figure, comparison, bar, what the bar says (the targets the figures are held to)
    ("adapt_gain_min", ">=", -0.01, "adapted never more than 0.01 below source-only, on every target"),
    ("record_accuracy_at_coverage_0.7", ">=", 0.95, "record accuracy at 70 % coverage, the 46 records"),
    ("ece", "<=", 0.05, "expected calibration error over the records, the 46"),
]


def page_predictions(results: Path) -> str:
    doc = load(results, "predictions.json")
    parts = ["# Predictions on the CWRU records\n", GENERATED,
             "`benchmarks/predictions_cwru.py` takes one sim-trained model file and measures, on the 46 CWRU "
             "drive-end records, what [predictions](../predictions.md) describes: `faultgen adapt` with its "
             "defaults (the label-shift estimate, the class mask, the guard) on each target, beside the same model "
             "not adapted (window macro accuracy on the target's own records, except the inductive protocol: "
             "adapted on 1797 rpm, evaluated on 1772 and 1750 rpm); the calibration of the records' probabilities; "
             "the records' accuracy when the least confident are left uncalled.  The settings were chosen on the "
             "16 records at 1797 rpm only ([what was tuned on what](../predictions.md#what-was-tuned-on-what)).\n"]
    if doc is None:
        return "\n".join(parts + [missing("predictions.json")])
    f = figures_of(doc)
    words = doc.get("command", "").split()
    if "--model" in words[:-1]:
        parts.append(f"Model file `{Path(words[words.index('--model') + 1]).name}`.\n")
    parts.append("## Adaptation\n")
    targets = printed_rows(doc, "target")
    if targets:
        parts.append(table(["target", "records (adapted on -> evaluated on)", "source-only", "adapted", "gain", "kept"],
                           [[f"`{t.get('target')}`", str(t.get("records")).replace("->", " -> "), fmt(t.get("source"), 4),
                             fmt(t.get("adapted"), 4), sign(t.get("gain")), str(t.get("kept", "-"))]
                            for t, _ in targets]))
    parts.append(f"Smallest gain over the targets (`adapt_gain_min=`): **{sign(f.get('adapt_gain_min'))}**; mean "
                 f"(`adapt_gain_mean=`): {sign(f.get('adapt_gain_mean'))}.\n")
    guards = [(t.get("target"), g) for t, lines in targets for g in lines if g.startswith("guard:")]
    if guards:
        parts.append("What the guard printed on each target:\n")
        parts.append("```text\n" + "\n".join(f"{name}: {g}" for name, g in guards) + "\n```\n")
    parts.append("## Calibration\n")
    parts.append(f"Temperature {f.get('temperature', '-')}; expected calibration error over the records by the "
                 f"reported estimator (equal-mass bins, monotone sweep"
                 + (f": {f['ece_bins']} bins" if "ece_bins" in f else "") + ") and by 10 equal-width bins:\n")
    rows = []
    for label, key in (("equal-mass, monotone sweep (`ece`)", "ece"), ("10 equal-width bins", "ece_equal_width_10")):
        if key in f:
            rows.append([label, fmt(f.get(key), 4), fmt(f.get(f"{key}_1772_1750"), 4),
                         fmt(f.get(f"{key}_uncalibrated"), 4), fmt(f.get(f"{key}_temperature_2"), 4),
                         fmt(f.get(f"{key}_if_calibrated_mean"), 4)])
    parts.append(table(["estimator", "the 46 records", "the 30 at 1772 and 1750 rpm", "temperature 1 (untempered)",
                        "temperature 2 (the earlier default)",
                        "a calibrated model, same probabilities (the sampling floor)"], rows))
    if "ece_windows" in f:
        parts.append(f"Over windows (`ece_windows=`): {fmt(f['ece_windows'], 4)}.\n")
    parts.append("## Abstention\n")
    cov = sorted(((float(k.rsplit("_", 1)[1]), v) for k, v in f.items()
                  if re.fullmatch(r"record_accuracy_at_coverage_[\d.]+", k)))
    if cov:
        parts.append("Records called in order of confidence: the accuracy of those called at each share called (the "
                     "46 records):\n")
        parts.append(table(["coverage", *(f"{c:g}" for c, _ in cov)], [["record accuracy", *(fmt(v, 4) for _, v in cov)]]))
    rows = [[label, fmt(f[key], 4)] for label, key in (
        ("at 0.7 coverage, the 30 records at 1772 and 1750 rpm", "record_accuracy_at_coverage_0.7_1772_1750"),
        ("at 0.7 coverage, the majority's vote share as the confidence (baseline)",
         "record_accuracy_at_coverage_0.7_vote_share"),
        ("share of the records whose call's kinematic line is visible", "coverage_line_visible"),
        ("record accuracy of those calls", "record_accuracy_line_visible")) if key in f]
    if rows:
        parts.append(table(["figure", "value"], rows))
    parts.append("## Against the targets\n")
    rows = []
    for key, op, bar, what in PREDICTION_BARS:
        v = f.get(key)
        met = None if not isinstance(v, (int, float)) else (v >= bar if op == ">=" else v <= bar)
        rows.append([what, f"`{key}` {op} {bar:g}", "-" if v is None else f"`{key}={v}`",
                     "-" if met is None else ("**met**" if met else "**missed**")])
    parts.append(table(["target", "bar", "figure", "result"], rows))
    parts.append("The same model's adaptation protocols with `faultgen adapt`'s defaults: "
                 "[adaptation](adaptation.md).\n")
    parts.append(provenance(doc, "predictions.json"))
    parts.append("## Every figure of the run, as printed\n")
    parts.append(figure_list(doc))
    return "\n".join(parts)


def num_list(value) -> list[float]:
    """A figure printed as comma-separated numbers (``1.2,3.4``; one number reads as itself)."""
    if isinstance(value, (int, float)):
        return [float(value)]
    return [float(x) for x in str(value).split(",") if x]


def yes_no(value) -> str:
    return "-" if value is None else ("**yes**" if value in (True, "true") else "**no**")


def span(values, digits: int = 2) -> str:
    values = [v for v in values if isinstance(v, (int, float)) and math.isfinite(v)]
    return "-" if not values else f"{fmt(min(values), digits)}-{fmt(max(values), digits)}"


LIKENESS_FEATURES = [("rms", "RMS"), ("kurtosis", "kurtosis"), ("band_rms_0_1khz", "0-1 kHz"),
                     ("band_rms_1_3khz", "1-3 kHz"), ("band_rms_3_6khz", "3-6 kHz"),
                     ("band_rms_6_12.8khz", "6-12.8 kHz"), ("all", "all")]
RUL_VARIANTS = [("rul.json", "`RUL.pt`: `faultgen train --task rul` with the default options"),
                ("rul_vibration.json", "`RUL_VIBRATION.pt`: the same with `--set vibration=true`")]


def section_real_lives(results: Path) -> list[str]:
    doc = load(results, "life_real.json")
    parts = ["## The six real lives\n",
             "`benchmarks/life_real.py` reads the six PRONOSTIA learning runs and measures each life against ISO "
             "281's L10 (C = 4000 N), the failure criterion (the challenge's 20 g) in the data, and the raw RMS "
             "(both channels) as a health indicator ([prognostics](../prognostics.md#the-six-real-lives)).\n"]
    if doc is None:
        return parts + [missing("life_real.json")]
    f = figures_of(doc)
    runs = sorted(doc.get("runs", {}))
    rows = []
    for r in runs:
        row = doc["runs"][r]
        cond = row.get("condition")
        sustained = f.get(f"{r}.sustained_3of5_over_20g_life_fraction")
        rows.append([r, f"{fmt(cond[0], 0)} rpm, {fmt(cond[1], 0)} N" if cond else "-", fmt(row["life_s"], 0),
                     fmt(f.get(f"{r}.iso281_l10_s"), 0), fmt(f.get(f"{r}.life_over_l10")),
                     fmt(f.get(f"{r}.first_peak_over_20g_life_fraction")), str(row["snapshots_over_threshold"]),
                     "never" if sustained == "nan" else fmt(sustained), fmt(row["last_peak_g"], 2),
                     fmt(f.get(f"{r}.rms_both_last_snapshot")), fmt(f.get(f"{r}.rms_both_median_after_0.99_life")),
                     fmt(f.get(f"{r}.hi_rms_monotonicity"), 4), fmt(f.get(f"{r}.hi_rms_time_correlation"))])
    parts.append(table(["run", "condition", "life (s)", "ISO 281 L10 (s)", "life / L10",
                        "first peak > 20 g (fraction of life)", "snapshots > 20 g",
                        "3 of 5 consecutive > 20 g (fraction of life)", "last snapshot peak (g)",
                        "last snapshot RMS (g)", "median RMS, last 1 % of life (g)", "RMS monotonicity",
                        "\\|corr(RMS, t)\\|"], rows))
    parts.append(f"Across the six: median life / L10 `life_over_l10_median={f.get('life_over_l10_median')}`, so "
                 f"`initiation_factor_implied={f.get('initiation_factor_implied')}` (median life / L10 over ISO "
                 f"281's a1(0.5)); raw RMS as a health indicator: monotonicity "
                 f"`hi_rms_monotonicity_mean={f.get('hi_rms_monotonicity_mean')}`, trendability "
                 f"`hi_rms_trendability={f.get('hi_rms_trendability')}`.\n")
    rows = []
    for r in runs:
        row = doc["runs"][r]
        for ch in ("horizontal", "vertical"):
            if f"rms_{ch}" in row:
                rows.append([r, ch, " ".join(fmt(v, 2) for v in row[f"rms_{ch}"]),
                             f"{fmt(row[f'kurtosis_{ch}'][0], 2)} / {fmt(row[f'kurtosis_{ch}'][-1], 2)}"])
    if rows:
        parts.append("RMS (g) by tenth of life, and kurtosis in the first / last tenth, per run and channel (the "
                     "band RMS by tenth are in `docs/results/life_real.json`):\n")
        parts.append(table(["run", "channel", "RMS by tenth of life (g)", "kurtosis, first / last tenth"], rows))
    parts.append(provenance(doc, "life_real.json"))
    return parts


def section_bars(results: Path) -> list[str]:
    doc = load(results, "life_real.json")
    parts = ["## The bars a prognostic model must clear\n",
             "The truncation protocol of `generator/life/baselines.py` (each run cut at 0.1, ..., 0.9 of its life, "
             "each cut once in the mean score), and the two trivial predictors tuned on the answers, from the same "
             "run of `benchmarks/life_real.py`:\n"]
    if doc is None:
        return parts + [missing("life_real.json")]
    f = figures_of(doc)
    rows = [["constant RUL", f"{fmt(f.get('best_constant_rul_s'), 0)} s",
             f"**{fmt(f.get('best_constant_phm2012_score'), 4)}**", fmt(f.get("best_constant_mape"), 2),
             fmt(f.get("best_constant_alpha_lambda_accuracy"), 4),
             fmt(f.get("leave_one_run_out_constant_phm2012_score"), 4)],
            ["RUL = k x age", f"k = {fmt(f.get('best_proportional_factor'), 4)}",
             f"**{fmt(f.get('best_proportional_phm2012_score'), 4)}**", fmt(f.get("best_proportional_mape"), 2),
             fmt(f.get("best_proportional_alpha_lambda_accuracy"), 4),
             fmt(f.get("leave_one_run_out_proportional_phm2012_score"), 4)],
            ["exact answers (the score's top, same code)", "", fmt(f.get("perfect_predictor_phm2012_score"), 4),
             "", "", ""]]
    parts.append(f"{f.get('truncated_cases', '-')} cuts.\n")
    parts.append(table(["predictor", "tuned value", "PHM 2012 score", "MAPE (%)", "alpha-lambda accuracy (alpha 0.2)",
                        "tuned on 5 runs, scored on the 6th"], rows))
    cuts = sorted((float(k.rsplit("_", 1)[1]), v) for k, v in f.items()
                  if k.startswith("best_constant_phm2012_score_at_cut_"))
    if cuts:
        parts.append("The best constant's score at each cut:\n")
        parts.append(table(["cut", *(f"{c:g}" for c, _ in cuts)], [["PHM 2012 score", *(fmt(v, 4) for _, v in cuts)]]))
    return parts


def section_rul(results: Path) -> list[str]:
    parts = ["## The RUL model on the six learning runs\n",
             "`benchmarks/rul_pronostia.py` scores a model file on the same 54 cuts, beside the two bars "
             "computed again in the same run.  Choosing between variants on these runs makes the chosen one's "
             "figure optimistic by that choice ([what was tuned on what](../prognostics.md#what-was-tuned-on-what)).\n"]
    docs = [(name, what, load(results, name)) for name, what in RUL_VARIANTS]
    if docs[0][2] is None:
        parts.append(missing("rul.json"))
    rows = []
    for name, what, d in docs:
        if d is not None:
            rows.append([what, str(d.get("model_lives", "-")), f"**{fmt(d.get('phm2012_score'), 4)}**",
                         fmt(d.get("mape"), 2), fmt(d.get("alpha_lambda_accuracy"), 4), fmt(d.get("hi_monotonicity"), 4),
                         span([r["predicted_rul_s"] for r in d.get("rows", [])], 0),
                         yes_no(d.get("beats_best_constant")), yes_no(d.get("beats_best_proportional"))])
    ref = next((d for _, _, d in docs if d is not None), None)
    if ref is not None:
        rows.append(["best constant, tuned on the answers (same run)", "", fmt(ref.get("best_constant_phm2012_score"), 4),
                     fmt(ref.get("best_constant_mape"), 2), "", "", fmt(ref.get("best_constant_rul_s"), 0), "", ""])
        rows.append(["best RUL = k x age, tuned on the answers (same run)", "",
                     fmt(ref.get("best_proportional_phm2012_score"), 4), fmt(ref.get("best_proportional_mape"), 2), "",
                     "", "", "", ""])
        parts.append(table(["model", "training lives", "PHM 2012 score", "MAPE (%)", "alpha-lambda accuracy",
                            "HI monotonicity", "predicted RUL over the cuts (s)", "beats the best constant",
                            "beats the best RUL = k x age"], rows))
        runs_ = sorted({r["run"] for _, _, d in docs if d for r in d.get("rows", [])})
        head = ["run"] + [("default" if n == "rul.json" else n[4:-5]) for n, _, d in docs if d]
        body = []
        for run in runs_:
            body.append([run] + [fmt(mean(r["accuracy"] for r in d["rows"] if r["run"] == run), 4)
                                 for _, _, d in docs if d])
        parts.append("PHM 2012 score per run (the mean over its nine cuts):\n")
        parts.append(table(head, body))
        d = docs[0][2] or ref
        parts.append("Each cut of the default model (`rul.json`" + ("" if docs[0][2] else ": missing; the variant's")
                     + "):\n")
        parts.append(table(["run", "cut", "t_cut (s)", "actual RUL (s)", "predicted RUL (s)", "A"],
                           [[r["run"], "-" if r.get("cut_fraction") is None else fmt(r["cut_fraction"], 1),
                             fmt(r["t_cut_s"], 0), fmt(r["actual_rul_s"], 0), fmt(r["predicted_rul_s"], 0),
                             fmt(r["accuracy"], 4)] for r in d.get("rows", [])]))
    for name, _, d in docs:
        if d is not None:
            parts.append(provenance(d, name))
        elif name != "rul.json":
            parts.append(missing(name))
    return parts


LIFE_COST = [  # figure, what
    ("single_record_s_healthy", "one snapshot record, healthy (`generator.simulate`, s)"),
    ("single_record_s_spall_1mm", "the same, a 1 mm spall (s)"),
    ("kernel_record_s_healthy", "healthy, kernel and its preparation only (`simulate_raw`, s)"),
    ("kernel_record_s_spall_1mm", "1 mm spall, kernel and its preparation only (s)"),
    ("lives", "lives timed"),
    ("snapshots_per_life_mean", "snapshots per life, mean"),
    ("life_s_mean", "life, mean (s)"),
    ("trajectory_s_per_simulated_life", "seconds per simulated life"),
    ("trajectory_s_per_snapshot", "seconds per snapshot within a life"),
    ("projected_1000_lives_2_cores_min", "1,000 lives on 2 cores, projected (min)"),
    ("target_1000_lives_2_cores_min", "the target (min)"),
]


def section_rul_lobo(results: Path) -> list[str]:
    doc = load(results, "rul_lobo.json")
    parts = ["## The RUL model, one bearing left out\n",
             "The life law of `configs/pronostia.toml` is fitted to the six real lives, so the default model has "
             "seen the lives it is scored on.  `benchmarks/rul_lobo.py` refits the law on five runs, relabels the "
             "simulated lives to it (each keeps its normal draw, its condition and its simulated propagation), "
             "retrains the model with its defaults and scores the sixth run's cuts, for each run; beside it, the "
             "bars tuned on the five runs and scored on the sixth, in the same run.\n"]
    if doc is None:
        return parts + [missing("rul_lobo.json")]
    f = figures_of(doc)
    runs_ = sorted({k.split(".", 1)[0] for k in f if k.endswith(".lobo_phm2012_score")})
    parts.append(table(["run", "left out: PHM 2012 score", "law fitted on all six: PHM 2012 score"],
                       [[r, fmt(f.get(f"{r}.lobo_phm2012_score"), 4), fmt(f.get(f"{r}.relabelled_all_six_phm2012_score"), 4)]
                        for r in runs_]))
    rows = [["the model, one bearing left out", f"**{fmt(f.get('lobo_phm2012_score'), 4)}**", fmt(f.get("lobo_mape"), 2)],
            ["the model, law fitted on all six", fmt(f.get("relabelled_all_six_phm2012_score"), 4), ""],
            ["best constant, tuned on five runs", fmt(f.get("best_constant_lobo_phm2012_score"), 4), ""],
            ["best RUL = k x age, tuned on five runs", fmt(f.get("best_proportional_lobo_phm2012_score"), 4), ""]]
    parts.append(table(["predictor", "PHM 2012 score (54 cuts)", "MAPE (%)"], rows))
    lobo, c, k = (f.get(n) for n in ("lobo_phm2012_score", "best_constant_lobo_phm2012_score",
                                     "best_proportional_lobo_phm2012_score"))
    if None not in (lobo, c, k):
        answers = (load(results, "rul.json") or {}).get("best_constant_phm2012_score")
        line = f"Left out, the model {'beats' if lobo > max(c, k) else 'does not beat'} both bars left out"
        if answers is not None:
            line += (f"; it {'beats' if lobo > answers else 'does not beat'} the best constant tuned on the answers "
                     f"of all six runs ({fmt(answers, 4)}, the section above)")
        parts.append(line + ".\n")
    parts.append(provenance(doc, "rul_lobo.json"))
    return parts


def section_life_cost(results: Path) -> list[str]:
    doc = load(results, "life_cost.json")
    parts = ["## Cost of a simulated life\n",
             "`benchmarks/bench_life.py`: lives of `configs/pronostia.toml` simulated one after the other, beside "
             "the single-record times of the same run; the projection splits the lives evenly over 2 workers.  "
             "A timing depends on what else the machine runs: the load average at the start is in the line "
             "below.\n"]
    if doc is None:
        return parts + [missing("life_cost.json")]
    f = figures_of(doc)
    parts.append(table(["figure", "value", "what"], [[f"`{k}`", str(f[k]), what] for k, what in LIFE_COST if k in f]))
    parts.append(provenance(doc, "life_cost.json"))
    return parts


def section_life_likeness(results: Path) -> list[str]:
    doc = load(results, "life_likeness.json")
    parts = ["## Likeness of simulated and real lives\n",
             "`benchmarks/life_likeness.py` simulates lives of `configs/pronostia.toml` and sets them beside the "
             "six real runs: each feature reduced to its median in ten bins over the first 98 % of life and one "
             "over the last 2 %; a run's distance is the mean over bins and both channels of `|ln(real / "
             "simulated median)|` (0: the same; ln 2: a factor 2).\n"]
    if doc is None:
        return parts + [missing("life_likeness.json")]
    f = figures_of(doc)
    runs = sorted({k.split(".")[1] for k in f if k.startswith("likeness.") and not k.startswith("likeness.mean.")})
    rows = [[r, *(fmt(f.get(f"likeness.{r}.{k}_mean_abs_log_ratio")) for k, _ in LIKENESS_FEATURES)] for r in runs]
    rows.append(["mean", *(fmt(f.get(f"likeness.mean.{k}_mean_abs_log_ratio")) for k, _ in LIKENESS_FEATURES)])
    parts.append(table(["run", *(label for _, label in LIKENESS_FEATURES)], rows))
    sim = num_list(f.get("simulated_life_s", ""))
    failed = str(f.get("simulated_failed_by", "")).split(",") if "simulated_failed_by" in f else []
    parts.append(f"The {len(sim)} simulated lives lasted {', '.join(fmt(v, 0) for v in sim)} s (median "
                 f"{fmt(f.get('simulated_life_median_s'), 0)} s; the real median {fmt(f.get('real_life_median_s'), 0)} s)"
                 + (f"; {failed.count('spall')} ended at the critical spall, {failed.count('peak')} at a peak over 20 g"
                    if failed else "") + ".\n")
    rows = []
    for key in ("rms", "kurtosis"):
        for ch in ("horizontal", "vertical"):
            v = f.get(f"simulated_median.{key}_{ch}")
            if v is not None:
                rows.append([key, ch, " ".join(fmt(x, 2) for x in num_list(v))])
    if rows:
        parts.append("The simulated lives' median by bin of life (ten bins, then the last 2 %):\n")
        parts.append(table(["feature", "channel", "median by bin"], rows))
    parts.append(provenance(doc, "life_likeness.json"))
    if (FIGURES / "life_likeness.png").is_file():
        parts.append("![simulated and real lives against normalised life](../figures/life_likeness.png)\n")
    return parts


def page_prognostics(results: Path) -> str:
    parts = ["# Prognostics on the PRONOSTIA runs\n", GENERATED,
             "The figures of [prognostics](../prognostics.md): the six real run-to-failure lives of the IEEE PHM "
             "2012 learning set, the bars a model must clear, the RUL model, and the cost and likeness of "
             "simulated lives.\n"]
    for section in (section_real_lives, section_bars, section_rul, section_rul_lobo, section_life_cost,
                    section_life_likeness):
        parts += section(results)
    return "\n".join(parts)


def page_integrity(results: Path) -> str:
    doc = load(results, "integrity.json")
    parts = ["# Integrity: what the checks cost\n", GENERATED,
             "`benchmarks/bench_integrity.py` writes a corpus in the layout of `configs/default.toml` (white noise "
             "through `write_records`, with its manifest: hashing and flushing depend on the bytes only) and times "
             "the checks of [integrity](../integrity.md) against the same work without them, in the same run: the "
             "verified open (every shard's sha256) against `--no-verify` (sizes and identities), the Dataset "
             "opened on top, and the durable publish (`fsync` of each file and its folder) against the same "
             "writes without, beside the time the sweep spends simulating those records (serial, for scale).  The "
             "corpus was just written, so it is read from the page cache.\n"]
    if doc is None:
        return "\n".join(parts + [missing("integrity.json")])
    f = figures_of(doc)
    mb = f.get("corpus_bytes", 0) / 1e6
    parts.append(f"The corpus: {f.get('corpus_records', '-')} records in {f.get('corpus_shards', '-')} shards, "
                 f"{fmt(mb, 0)} MB.\n")
    rows = [["open the corpus (`open_corpus`)", f"{fmt(f.get('open_corpus_no_verify_s'), 4)} s",
             f"{fmt(f.get('open_corpus_verify_s'), 4)} s ({fmt(f.get('verify_mb_per_s'), 0)} MB/s)",
             f"{fmt(f.get('verify_cost_s'), 4)} s once per reader"],
            ["open the Dataset on it (metadata of every record)", f"{fmt(f.get('dataset_open_no_verify_s'), 4)} s",
             f"{fmt(f.get('dataset_open_verify_s'), 4)} s",
             f"{fmt(f.get('dataset_open_verify_s', math.nan) - f.get('dataset_open_no_verify_s', math.nan), 4)} s"],
            ["publish the shards (HDF5 write, rename)",
             f"{fmt(f.get('publish_shards_no_fsync_s'))} s ({fmt(f.get('publish_shard_no_fsync_ms_median'), 2)} ms a "
             "shard, median)",
             f"{fmt(f.get('publish_shards_fsync_s'))} s ({fmt(f.get('publish_shard_fsync_ms_median'), 2)} ms a shard)",
             f"{fmt(f.get('fsync_cost_total_s'))} s per corpus"],
            ["simulate the corpus (serial estimate, from "
             f"{fmt(f.get('simulate_s_per_record'))} s a record)", f"{fmt(f.get('sweep_simulation_serial_s_estimate'), 0)} s",
             "", f"fsync: {fmt(100 * f['fsync_cost_fraction_of_serial_sweep'], 2)} % of it"
             if "fsync_cost_fraction_of_serial_sweep" in f else "-"]]
    parts.append(table(["figure", "without the check (baseline, same run)", "with it", "cost"], rows))
    parts.append("A timing depends on what else the machine runs (the load average at the start is below); a hash "
                 "rate measured on a busy machine is lower.\n")
    parts.append(provenance(doc, "integrity.json"))
    return "\n".join(parts)


RIGS = ("rig_a", "rig_b", "rig_c")
STEPS = ("init", "sweep", "train", "evaluate")


def rig_summary(rig: str, spec: dict) -> str:
    b = spec.get("bearing", {})
    return (f"{b.get('n_balls')} balls of {b.get('ball_diameter_mm')} mm on {b.get('pitch_diameter_mm')} mm; "
            f"{spec.get('records')} records at {fmt(spec.get('fs_hz', 0) / 1000, 1)} kHz, "
            f"{'/'.join(str(s) for s in spec.get('speeds_rpm', []))} rpm")


def page_own_machine(results: Path) -> str:
    parts = ["# Your own machine: the path measured on three rigs\n", GENERATED,
             "`benchmarks/own_machine.py` runs the commands of [your own machine](../own-machine.md) from step 2 "
             "on, each as a process of its own, with `faultgen init`'s defaults and nothing else, on rigs made for "
             "it (`tests/own_machine_rigs.py`): records simulated by faultgen with another bearing and rate and a "
             "machine of fixed values that the corpus draws differently, the simulator's default step, other "
             "seeds, written in a foreign file layout; A and B have no ball faults and no healthy record "
             "respectively, C a sensor resonance above the range the corpus draws.  The rigs are simulated: they "
             "test the path and the window rule, not how far a real machine lies from the simulator (for that: "
             "[sim-to-real](sim-to-real.md)).  The CPU time of a command is its own and that of the workers it "
             "waited for.\n"]
    docs = [(rig, f"own_machine_{rig}.json", load(results, f"own_machine_{rig}.json")) for rig in RIGS]
    rows = []
    for rig, name, d in docs:
        if d is None:
            continue
        f = figures_of(d)
        spec = d.get("rigs", {}).get(rig, {})
        window = f.get(f"{rig}.window")
        rate = f.get(f"{rig}.model_fs_hz")
        rows.append([rig[-1].upper(), rig_summary(rig, spec), ", ".join(spec.get("classes", [])),
                     f"{window} at {fmt(rate / 1000, 1)} kHz" if isinstance(rate, (int, float)) else str(window),
                     f"{f.get(f'{rig}.corpus_records')}",
                     f"{fmt(f.get(f'{rig}.final_training_accuracy'))}",
                     f"**{fmt(f.get(f'{rig}.window_macro'))}** ({f.get(f'{rig}.windows')} windows)",
                     fmt(f.get(f"{rig}.record_accuracy")),
                     f"{fmt(f.get(f'{rig}.path_wall_s'), 0)} s", f"{fmt(f.get(f'{rig}.path_cpu_s'), 0)} s"])
    if rows:
        parts.append(table(["rig", "bearing and records", "classes", "window (init)", "corpus records",
                            "final training accuracy", "window macro", "record accuracy", "wall time, init to evaluate",
                            "CPU time"], rows))
        parts.append("Each command's wall time / CPU time (s):\n")
        parts.append(table(["rig", *STEPS], [[rig[-1].upper(), *(f"{fmt(figures_of(d).get(f'{rig}.{s}_wall_s'), 1)} / "
                                                                 f"{fmt(figures_of(d).get(f'{rig}.{s}_cpu_s'), 1)}"
                                                                 for s in STEPS)]
                                             for rig, _, d in docs if d]))
    for rig, name, d in docs:
        title = f"## Rig {rig[-1].upper()}\n"
        if d is None:
            parts += [title, missing(name)]
            continue
        f = figures_of(d)
        spec = d.get("rigs", {}).get(rig, {})
        parts.append(title)
        if spec.get("by_speed"):
            parts.append("Recall per speed and class (window recall; in brackets, records right by majority vote):\n")
            parts.append(rig_speed_table(spec["by_speed"], spec.get("classes", [])))
        if f"{rig}.baseline_window" in f:
            parts.append(f"**The window rule's baseline**: the same corpus and options with a window of "
                         f"{f[f'{rig}.baseline_window']} samples instead of init's {f.get(f'{rig}.window')}: final "
                         f"training accuracy {fmt(f.get(f'{rig}.baseline_final_training_accuracy'))} (init's window: "
                         f"{fmt(f.get(f'{rig}.final_training_accuracy'))}), window macro "
                         f"{fmt(f.get(f'{rig}.baseline_window_macro'))} (init's: {fmt(f.get(f'{rig}.window_macro'))}).\n")
            if spec.get("baseline_by_speed"):
                parts.append(rig_speed_table(spec["baseline_by_speed"], spec.get("classes", [])))
        if f"{rig}.export_npz_wall_s" in f:
            parts.append(table(["export of the corpus", "wall time", "file size"],
                               [[fmt_, f"{fmt(f.get(f'{rig}.export_{fmt_}_wall_s'), 1)} s",
                                 f"{fmt(f.get(f'{rig}.export_{fmt_}_bytes', 0) / 1e6, 0)} MB"] for fmt_ in ("npz", "parquet")])
                         + f"\n(the corpus's shards: {fmt(f.get(f'{rig}.corpus_bytes', 0) / 1e6, 0)} MB)\n")
        for label, key in (("`faultgen init` printed", "init_output"), ("`faultgen train`'s last lines", "train_output"),
                           ("`faultgen evaluate` printed", "evaluate_output")):
            if spec.get(key):
                parts.append(f"{label}:\n\n```text\n" + "\n".join(spec[key]) + "\n```\n")
        parts.append(provenance(d, name))
    return "\n".join(parts)


def rig_speed_table(tables: dict, classes: list[str]) -> str:
    speeds = list(dict.fromkeys(k.split("/", 1)[0] for k in tables))
    rows = []
    for speed in speeds:
        row = ["all records" if speed == "all" else speed]
        for c in classes:
            v = tables.get(f"{speed}/{c}")
            row.append("-" if v is None else
                       f"{fmt(v['window_recall'])} ({round(v['record_recall'] * v['records'])}/{v['records']})")
        m = tables.get(f"{speed}/macro", {})
        row.append(fmt(m.get("window_recall")))
        rows.append(row)
    return table(["speed (rpm)", *(CLASS_NAMES.get(c, c) for c in classes), "macro"], rows)


PAGE_LIST = [
    ("table2.md", "Table 2 of the paper", ["table2.json"], page_table2),
    ("likeness.md", "Likeness to real records", ["likeness.json"], page_likeness),
    ("sim-to-real.md", "Sim-to-real", ["sim2real.json", "signatures.json"], page_sim2real),
    ("adaptation.md", "Adaptation", ["adaptation.json"], page_adaptation),
    ("cost.md", "Cost", ["cost.json", "sweep.json", "dataloader.json"], page_cost),
    ("predictions.md", "Predictions on the CWRU records", ["predictions.json"], page_predictions),
    ("prognostics.md", "Prognostics on the PRONOSTIA runs",
     ["life_real.json", "rul.json", "rul_vibration.json", "rul_lobo.json", "life_cost.json", "life_likeness.json"],
     page_prognostics),
    ("integrity.md", "Integrity: what the checks cost", ["integrity.json"], page_integrity),
    ("own-machine.md", "Your own machine, on three rigs", [f"own_machine_{r}.json" for r in RIGS], page_own_machine),
]


def page_index(results: Path) -> str:
    parts = ["# Validation\n", GENERATED,
             "Every figure and table of these pages is written by `python -m benchmarks.render_docs` from the "
             "JSON results of the benchmarks under `docs/results/`; each result carries the commit, date and "
             "machine of the run that produced it.  To measure again, run the benchmark's command (below), then "
             "the renderer.\n"]
    rows = []
    for page, title, names, _ in PAGE_LIST:
        for name in names:
            doc = load(results, name)
            state = (f"`{doc.get('commit')}`, {doc.get('date')}, {doc.get('machine', {}).get('cpu')}"
                     if doc else "not measured in this tree")
            rows.append([f"[{title}]({page})", f"`{name}`", state])
    parts.append(table(["page", "result", "measured at"], rows))
    parts.append("The commands that write the results (`DIR`: the CWRU folder; `M.pt`: a model trained with "
                 "`faultgen train --data CORPUS --out M.pt --threads 1` on the corpus of "
                 "`configs/cwru_sim2real.toml`; `RUNS`: the PRONOSTIA learning runs; `RUL.pt`: a model trained with "
                 "`faultgen train --task rul --data LIVES.h5 --out RUL.pt --threads 1` on lives of "
                 "`configs/pronostia.toml`, `RUL_VIBRATION.pt` the same with `--set vibration=true`):\n")
    parts.append("```bash\n" + "\n".join(COMMANDS.values()) + "\npython -m benchmarks.render_docs\n```\n")
    return "\n".join(parts)


def render(results: Path = RESULTS) -> dict[str, str]:
    """Every validation page: file name -> Markdown text."""
    pages = {"index.md": page_index(results)}
    for page, _, _, fn in PAGE_LIST:
        pages[page] = fn(results)
    return {k: v.rstrip() + "\n" for k, v in pages.items()}


def draw_figures(results: Path, figures: Path) -> list[Path]:
    doc = load(results, "sim2real.json")
    if doc is None:
        return []
    sys.path.insert(0, str(ROOT))
    from generator.plots import confusion_figure, save_figure

    res = doc["sim2real"]
    path = figures / "sim2real_confusion.png"
    save_figure(confusion_figure(res, title=f"sim-to-real, {len(res['per_record'])} CWRU records: window accuracy "
                                            f"{100 * res['accuracy']:.1f}%, macro {100 * res['macro_accuracy']:.1f}%"),
                path)
    return [path]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=RESULTS)
    ap.add_argument("--out", type=Path, default=PAGES)
    ap.add_argument("--figures", type=Path, default=FIGURES)
    ap.add_argument("--no-figures", action="store_true", help="write the pages only")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from generator.io.atomic import atomic_path

    for name, text in render(args.results).items():
        with atomic_path(args.out / name) as tmp:
            tmp.write_text(text, encoding="utf-8")
        print(f"wrote {args.out / name}")
    if not args.no_figures:
        for path in draw_figures(args.results, args.figures):
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
