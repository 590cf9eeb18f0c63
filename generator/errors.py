"""Exceptions shared by every layer (kept import-light so the CLI starts fast)."""


class ConfigError(ValueError):
    """A bad configuration value or input file; the message is one line naming the key or file."""


class SimulationError(RuntimeError):
    """The integration went unstable; the message names the parameters to change."""


class TrainingDiverged(RuntimeError):
    """The training loss became NaN or infinite (a learning rate or decay far too large); no model is written."""


class FetchError(RuntimeError):
    """A download that did not give a verified file (network, server, content); exit code 1 like a full disk."""


class DiskFullError(OSError):
    """The disk filled up while writing a corpus; the message is one line naming the folder and what to do."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (a batch scheduler, ``timeout``, a container stop), raised like Ctrl-C's KeyboardInterrupt
    so that the same clean-up runs (``except KeyboardInterrupt`` catches it too)."""


ENDS_AFTER_A_STOP = [False]
"""True in the ``faultgen`` process (:func:`generator.cli.main` as the program): once a signal has stopped
the work, the process only says so and exits, so the code that held the signals during its clean-up
(:class:`generator.corpus.run._StopSignals`) ignores further ones from then on instead of handing them back
to handlers that a repeated Ctrl-C would meet before the command line ignores them itself.  False in a
library caller's process, whose handlers are given back as they were."""


def one_line(exc: BaseException) -> str:
    """The one-line message of ``exc``.  An exception raised in a torch DataLoader worker comes back to the
    main process re-raised with the worker's whole traceback in its message ("Caught ConfigError in
    DataLoader worker process 0. Original Traceback ..."): its last line holds the original message."""
    text = str(exc)
    if text.startswith("Caught ") and "Original Traceback" in text:
        last = text.rstrip().splitlines()[-1]
        text = last.split(f"{type(exc).__name__}: ", 1)[-1]
    return " ".join(text.split())


def warn(message: str) -> None:
    """A warning for the user: one line (the command line prints it as ``faultgen: warning: ...``, once per
    run; a library caller gets a :class:`UserWarning`)."""
    import warnings

    warnings.warn(message, stacklevel=2)
