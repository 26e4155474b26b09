"""The ``quadlab`` command line: ``main`` (``main.py``) and one module per command
(``maps``, ``plan``, ``trajectory``, ``fly``, ``certify``, ``compare``, ``export``,
``sweep``), each registering its subparser and running it on the core chain of
``quadlab.experiments``."""

from quadlab.experiments.cli.main import UsageError, build_parser, main

__all__ = ["UsageError", "build_parser", "main"]
