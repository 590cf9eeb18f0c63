"""The ``faultgen`` command line: a thin layer over the Python API.

Exit codes: 0 success; 1 a run failed (numerical instability, failed records, verification failure,
a full disk, too little memory); 2 bad input (config, arguments, files, an output that cannot be written),
reported as one line on stderr; 130 Ctrl-C;
143 SIGTERM (handled like Ctrl-C: the same clean-up, one line).  Warnings are one line each too.

An output appears whole or not at all, and the exit status says which: a Ctrl-C or SIGTERM that comes once
every output file of the command (``--out``, ``--plot``, ``--json``) is published, or once the command's work
has returned, is too late to undo anything: the command exits as it would have (0 for a written model) with
one line saying it was interrupted after its outputs were written; one that comes before exits 130 (143)
and no output was published.  Run as ``faultgen`` (``main()`` without arguments), signals are ignored from
the moment the exit status is decided until the process ends, so none can turn into a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ._version import __version__

# subcommand -> module under generator.commands (imported only when needed, so `simulate` starts fast)
COMMANDS = {
    "simulate": "simulate",
    "keys": "keys",
    "sweep": "sweep",
    "inspect": "inspect",
    "cwru": "cwru",
    "index": "index",
    "train": "train",
    "evaluate": "evaluate",
    "adapt": "adapt",
    "compare": "compare",
    "signatures": "signatures",
    "init": "init",
    "export": "export",
    "life": "life",
}


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (a bad flag value, a missing option), exit code 2: the usage
    block is what ``--help`` prints."""

    def error(self, message: str):
        command = self.prog.partition(" ")[2]
        where = f"{command}: " if command else ""
        self.exit(2, f"faultgen: error: {where}{message} (see `{self.prog} --help`)\n")


def build_parser(commands=COMMANDS) -> argparse.ArgumentParser:
    parser = _Parser(prog="faultgen", description="Synthetic rolling-bearing fault vibration data.")
    parser.add_argument("--version", action="version", version=f"faultgen {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, module_name in commands.items():
        module = importlib.import_module(f".commands.{module_name}", __package__)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.configure(p)
        p.set_defaults(_run=module.run)
    return parser


def _innermost(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.ArgumentParser:
    """The (sub)command parser ``args`` was parsed by (``faultgen life simulate``'s for that command line)."""
    while True:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        name = getattr(args, subs[0].dest, None) if subs else None
        if name not in (subs[0].choices if subs else {}):
            return parser
        parser = subs[0].choices[name]


def _terminate(signum, frame):
    from .errors import Terminated

    raise Terminated()


_WARNED: set[str] = set()


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    text = " ".join(str(message).split())
    if text not in _WARNED:  # once per run, whichever code path warns again
        _WARNED.add(text)
        print(f"faultgen: warning: {text}", file=sys.stderr if file is None else file)


FILE_OUTPUTS = {"out": "--out", "plot": "--plot", "json": "--json"}
"""Output options that name one file in every subcommand that has them (``sweep --out`` names a folder)."""


INPUTS = {"config": "the config", "data": "--data", "finetune": "--finetune", "index": "--index",
          "model": "--model", "sim": "the simulated record", "cwru": "the CWRU records", "dir": "DIR",
          "path": "the corpus"}
"""Options and arguments that name what a subcommand reads (a file, or a folder of records or shards)."""
READ_IN_FOLDERS = (".h5", ".mat", ".npz")
"""Files of an input folder an output must not replace: shards and records (and a corpus's manifest.json)."""


def _clobbers(args: argparse.Namespace, outputs: list[tuple[str, str]]) -> str | None:
    """Why writing ``outputs`` ((flag, path) pairs) would destroy what the command reads or another of
    its outputs, or None: two outputs on one file, an output that is an input file, or an output onto a
    shard, record or manifest in an input folder."""
    import os

    real = [(flag, value, os.path.realpath(value)) for flag, value in outputs]
    for i, (flag, value, path) in enumerate(real):
        for other, _, other_path in real[:i]:
            if path == other_path:
                return f"{flag} {value}: the same file as {other} (each output needs its own file)"
    for attr, name in INPUTS.items():
        given = getattr(args, attr, None)
        for item in (given if isinstance(given, list) else [given]):
            if item is None or not os.path.exists(item):
                continue
            source = os.path.realpath(item)
            for flag, value, path in real:
                if path == source:
                    return f"{flag} {value}: is {name} this command reads; write it to another file"
                if os.path.isdir(source) and os.path.dirname(path) == source and os.path.isfile(path) and (
                        os.path.basename(path) == "manifest.json" or path.endswith(READ_IN_FOLDERS)):
                    return f"{flag} {value}: would replace a file of {name} {item}, which this command reads"
    return None


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse, before any work, an output file that cannot be written as asked: a path that is a folder or
    lies under a file, a ``--plot`` whose format matplotlib cannot write here (so no other output is
    written before the plot fails on those), and an output that would replace an input or another output
    (:func:`_clobbers`).  One ConfigError naming the option and the file."""
    from pathlib import Path

    from .errors import ConfigError

    outputs = []
    for attr, flag in FILE_OUTPUTS.items():
        value = getattr(args, attr, None)
        if value is None or (attr == "out" and args.command == "sweep"):
            continue
        outputs.append((flag, str(value)))
        path = Path(value)
        if path.is_dir() and not (attr == "plot" and getattr(args, "runs", None)):  # a RUL model's figures
            raise ConfigError(f"{flag} {value}: is a folder (give a file name)")
        above = next((p for p in path.parents if p.exists()), None)
        if above is not None and not above.is_dir():
            raise ConfigError(f"{flag} {value}: {above} is a file, not a folder")
        if attr == "plot":
            from .plots import figure_format, figure_formats

            if figure_format(path) not in figure_formats():
                raise ConfigError(f"--plot {value}: cannot draw a {figure_format(path)!r} file (use one of "
                                  f"{', '.join(sorted(figure_formats()))}; no suffix: png)")
    problem = _clobbers(args, outputs)
    if problem:
        raise ConfigError(problem)


def os_error_line(exc: OSError) -> str:
    """One line for an OSError that reached the command line: the file and the system's reason."""
    from .errors import one_line

    name = exc.filename if exc.filename is not None else ""
    reason = exc.strerror or one_line(exc)
    return f"{name}: {reason}" if name else reason


def main(argv: list[str] | None = None) -> int:
    import signal
    import warnings

    from .errors import (ConfigError, DiskFullError, FetchError, SimulationError, Terminated, TrainingDiverged,
                         one_line)
    from .io.atomic import is_disk_full

    from .io import atomic
    from .io.hooks import hook

    standalone = argv is None  # the process ends when main returns (the faultgen command)
    if standalone:
        from .errors import ENDS_AFTER_A_STOP

        ENDS_AFTER_A_STOP[0] = True
    try:
        parser = build_parser()
        args, extra = parser.parse_known_args(argv)
        if extra:  # the subcommand's own error: its help, not the top-level one, lists its flags
            _innermost(parser, args).error(f"unrecognized arguments: {' '.join(extra)}")
    except KeyboardInterrupt:
        _settle(standalone)
        print("faultgen: interrupted", file=sys.stderr)
        return 130
    previous_term = signal.signal(signal.SIGTERM, _terminate)  # like Ctrl-C: the same clean-up runs
    previous_show = warnings.showwarning
    catching = warnings.catch_warnings()  # entering resets Python's once-per-code-line registry: each warning
    catching.__enter__()  # once per run (_WARNED), also when main() runs again in the same process
    warnings.showwarning = _one_line_warning
    _WARNED.clear()
    mark = len(atomic.PUBLISHED)
    status = None  # the command's exit status once its work returned
    try:
        check_outputs(args)
        status = int(args._run(args) or 0)
        hook("returned")
        _settle(standalone)  # the outputs are published and the status decided: no signal can change either
        return status
    except KeyboardInterrupt as exc:
        _settle(standalone)
        written = _outputs_written(args, atomic.PUBLISHED[mark:])
        what = "terminated (SIGTERM)" if isinstance(exc, Terminated) else "interrupted"
        if status is not None or written is True:  # too late to undo: the outputs are whole
            done = f": {written_line(args)} written whole" if written is True else ""
            print(f"faultgen: {what} after the command finished{done}", file=sys.stderr)
            return status if status is not None else 0
        if written:  # some published (outputs not written together), some not
            print(f"faultgen: {what}; written whole before that: {', '.join(written)}; the others were not written",
                  file=sys.stderr)
        else:
            print(f"faultgen: {what}", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    except ConfigError as exc:
        print(f"faultgen: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except (SimulationError, DiskFullError, FetchError, TrainingDiverged) as exc:
        print(f"faultgen: error: {one_line(exc)}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. `faultgen inspect ... | head`: the reader left, nothing to report
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:  # writing an output: a full disk (1, as the sweep says it), any other refusal (2)
        full = is_disk_full(exc)
        note = " (no space left on device)" if full and exc.strerror is None else ""  # a library's own text
        print(f"faultgen: error: {os_error_line(exc)}{note}", file=sys.stderr)
        return 1 if full else 2
    except MemoryError as exc:  # an allocation the machine (or `ulimit -v`) refused
        detail = f": {one_line(exc)}" if str(exc) else ""
        print(f"faultgen: error: out of memory{detail}", file=sys.stderr)
        return 1
    finally:
        _settle(standalone)
        if not standalone:
            signal.signal(signal.SIGTERM, previous_term)
        catching.__exit__(None, None, None)
        warnings.showwarning = previous_show
        hook("exit")


def _settle(standalone: bool) -> None:
    """In the faultgen process: ignore Ctrl-C and SIGTERM from now on (the exit status is decided; what is
    left is printing it and the interpreter's exit)."""
    import signal

    if standalone:
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, signal.SIG_IGN)


def _file_outputs(args: argparse.Namespace) -> list[tuple[str, str]]:
    return [(flag, str(getattr(args, attr))) for attr, flag in FILE_OUTPUTS.items()
            if getattr(args, attr, None) is not None and not (attr == "out" and args.command == "sweep")]


def written_line(args: argparse.Namespace) -> str:
    return ", ".join(f"{flag} {value}" for flag, value in _file_outputs(args))


def _outputs_written(args: argparse.Namespace, published) -> bool | list[str]:
    """True when the command has output files and every one was published in this run; else the list of
    those that were ("--out X")."""
    import os

    outputs = _file_outputs(args)
    done = {os.path.realpath(p) for p in published}
    written = [f"{flag} {value}" for flag, value in outputs if os.path.realpath(value) in done]
    return True if outputs and len(written) == len(outputs) else written


if __name__ == "__main__":
    sys.exit(main())
