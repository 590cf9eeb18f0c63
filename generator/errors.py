"""Exceptions shared by every layer (kept import-light so the CLI starts fast)."""


class ConfigError(ValueError):
    """A bad configuration value or input file; the message is one line naming the key or file."""


class SimulationError(RuntimeError):
    """The integration went unstable; the message names the parameters to change."""
