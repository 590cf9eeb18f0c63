"""A benchmark's results as JSON, with the provenance of the run: the commit, the date and the machine.

Every benchmark prints its figures as ``name=value`` lines.  :func:`recording` tees what a benchmark prints,
picks those lines up and, when the run ends without an error, writes them to a JSON file beside the
benchmark's own structured data (``rec.data``), the command line and :func:`provenance`.  The validation
pages of the docs are rendered from these files (``python -m benchmarks.render_docs``), never typed.

A benchmark without a ``--json`` option of its own is recorded from the outside, the same way:

    python -m benchmarks.results docs/results/signatures.json -- benchmarks/cwru_signatures.py --cwru DIR

(the command's ``name=value`` lines, and the file it writes where the command line holds ``--json FILE``).
"""

from __future__ import annotations

import datetime
import io
import json
import os
import platform
import re
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

ROOT = Path(__file__).resolve().parents[1]
FIGURE = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*=\S+")  # a name may hold dots: Bearing1_1.life_s=28030
SOURCE_FOLDERS = ("generator", "benchmarks", "configs")  # what a figure depends on


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def provenance() -> dict:
    """The commit (``+changes`` when the code, benchmarks or configs differ from it), the UTC date and time,
    and the machine: CPU model, CPU count, load average at the start, Python and the main libraries."""
    commit = _git("rev-parse", "--short=12", "HEAD") or "unknown"
    if commit != "unknown" and _git("status", "--porcelain", "--untracked-files=no", "--", *SOURCE_FOLDERS):
        commit += "+changes"
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = None
    return {"commit": commit,
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "machine": {"cpu": cpu_model(), "cpus": os.cpu_count(), "system": platform.system(),
                        "load_average": load},
            "versions": versions()}


def versions() -> dict:
    """Python's version and those of the main libraries this process has imported."""
    out = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "numba", "torch", "h5py"):
        module = sys.modules.get(name)
        if module is not None:
            out[name] = getattr(module, "__version__", "?")
    return out


def parse_figures(text: str) -> dict:
    """The ``name=value`` figures of a benchmark's output: every line made of such tokens only (values that
    read as numbers become numbers; a later line of the same name wins)."""
    out: dict = {}
    for line in text.splitlines():
        tokens = line.split()
        if tokens and all(FIGURE.fullmatch(t) for t in tokens):
            for t in tokens:
                name, value = t.split("=", 1)
                out[name] = _number(value)
    return out


def _number(value: str):
    try:
        return int(value)
    except ValueError:
        pass
    try:
        return float(value)
    except ValueError:
        return value


class _Tee(io.TextIOBase):
    def __init__(self, stream):
        self.stream, self.buffer_ = stream, io.StringIO()

    def write(self, s):
        self.buffer_.write(s)
        return self.stream.write(s)

    def flush(self):
        self.stream.flush()


class Recording:
    """What :func:`recording` yields: ``data`` is the benchmark's structured output (tables) to store."""

    def __init__(self, benchmark: str):
        self.benchmark, self.data = benchmark, {}


def document(benchmark: str, argv: list[str], text: str, data, started: dict) -> dict:
    """The JSON record: the benchmark, its command line, the provenance, the figures, the lines it printed
    (``printed``: a figure printed on several lines, such as one line per target, is read from them), then
    the benchmark's own results (a list of rows as ``rows``)."""
    data = {"rows": data} if isinstance(data, list) else dict(data)
    clash = {"benchmark", "command", "figures", "printed", *started} & set(data)
    if clash:
        raise ValueError(f"{benchmark}: its results use the record's own keys {sorted(clash)}")
    return {"benchmark": benchmark, "command": " ".join(["python", benchmark, *argv]), **started,
            "figures": parse_figures(text), "printed": text.splitlines(), **data}


@contextmanager
def recording(path: str | Path | None, benchmark: str, argv: list[str] | None = None) -> Iterator[Recording]:
    """Tee stdout; at the end write ``path`` (nothing when None) with the figures printed meanwhile."""
    rec = Recording(benchmark)
    if path is None:
        yield rec
        return
    started = provenance()
    tee = _Tee(sys.stdout)
    old, sys.stdout = sys.stdout, tee
    try:
        yield rec
    finally:
        sys.stdout = old
    from generator.io.atomic import write_json

    started["versions"] = versions()  # the libraries the run imported
    argv = sys.argv[1:] if argv is None else argv
    write_json(document(benchmark, argv, tee.buffer_.getvalue(), rec.data, started), path)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 3 or argv[1] != "--":
        raise SystemExit("usage: python -m benchmarks.results OUT.json -- BENCHMARK.py [ARGS...]")
    out, command = Path(argv[0]), argv[2:]
    started = provenance()
    proc = subprocess.Popen([sys.executable, *command], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    text = []
    for line in proc.stdout:
        sys.stdout.write(line)
        text.append(line)
    if proc.wait() != 0:
        raise SystemExit(f"{' '.join(command)}: exit {proc.returncode}; {out} not written")
    data = {}
    if "--json" in command[:-1]:
        data = json.loads((ROOT / command[command.index("--json") + 1]).read_text(encoding="utf-8"))
    from generator.io.atomic import write_json

    import numba, numpy, scipy  # noqa: E401,F401  (the versions the benchmark ran with: this interpreter's)

    started["versions"] = versions()
    write_json(document(command[0], command[1:], "".join(text), data, started), out)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
