"""One module per ``faultgen`` subcommand: each has ``HELP``, ``configure(parser)`` and ``run(args) -> int``.

The modules are thin: they parse, call the library and map errors to exit codes.
"""
