"""faultgen: synthetic rolling-bearing fault vibration data from a physics model (import name ``generator``)."""

__version__ = "0.1.0"
