"""quadlab: plan, generate, fly and export Crazyflie trajectories through the lab's mazes.

A typical session: check a map (maps), plan a path through it (plan), turn it into a
trajectory and write it for the drone (trajectory), fly it in simulation in the loop the
drone will use (fly), fly it across the scenario set of model errors, rates, latency, gusts
and noise to see whether it is flight-ready (certify), compare every planner and trajectory kind on many maps (compare,
sweep), and export what the lab uploads with a record of how it was made (export).

Exit codes: 0 success; 1 a well-formed request without a solution (e.g. no path, a
failed flight, an optimiser that did not converge); 2 bad input (one line on stderr naming
the file, field or value).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from quadlab.maps.errors import NoSolutionError, QuadlabError


class UsageError(QuadlabError):
    """Bad command-line arguments."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


COMPUTING = ("plan", "trajectory", "fly", "certify", "compare", "export", "sweep", "replay")
"""Commands that run the compiled kernels (compiled first, with a word, when not cached)."""


COMMANDS = (
    "maps",
    "plan",
    "trajectory",
    "fly",
    "certify",
    "compare",
    "export",
    "sweep",
    "log",
    "replay",
    "calibrate",
)
"""The subcommands, each registered by ``quadlab.experiments.cli.<name>.register``."""


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser with every subcommand registered, or with ``only`` that one in full (the
    others by name: a command line imports the modules of the command it runs, not every
    command's, so its start stays cheap)."""
    import importlib

    parser = _Parser(
        prog="quadlab",
        description=__doc__.split("\n\nExit codes")[0],
        epilog="Exit codes: 0 success; 1 a well-formed request without a solution (no path, "
        "a failed flight, an optimiser that did not converge); 2 bad input. 'quadlab COMMAND --help' for each command's options.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        if only is None or name == only:
            importlib.import_module(f"quadlab.experiments.cli.{name}").register(sub)
        else:
            sub.add_parser(name)
    return parser


def _what(exc: NoSolutionError) -> str:
    """The words before a NoSolutionError's message: which answer is missing."""
    from quadlab.experiments.flight_ready import NotFlightReadyError
    from quadlab.planners import NoPathError
    from quadlab.trajopt import ExportRefused, SolverError

    for kind, words in (
        (NoPathError, "no path"),
        (NotFlightReadyError, "not flight-ready"),
        (SolverError, "solver failed"),
        (ExportRefused, "refused"),
    ):
        if isinstance(exc, kind):
            return words
    return "no answer"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    try:
        words = list(sys.argv[1:] if argv is None else argv)
        first = next((w for w in words if not w.startswith("-")), None)
        only = first if first in COMMANDS else None
        args = build_parser(only).parse_args(words)
        if args.command in COMPUTING:
            from quadlab.control.worker_pool import one_blas_thread
            from quadlab.experiments.warmup import warm_up

            one_blas_thread()  # the run owns its process (control.worker_pool says why)
            warm_up()
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # so a cut pipe shows here, inside the handlers, not at exit
        return code
    except NoSolutionError as exc:  # a well-formed request without a (safe) answer
        print(f"quadlab: {_what(exc)}: {exc}".splitlines()[0], file=sys.stderr)
        return 1
    except QuadlabError as exc:  # bad input
        print(f"quadlab: error: {exc}".splitlines()[0], file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("quadlab: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (``quadlab log LOG | head``): no traceback
        _quiet_stdout()
        return 141  # 128 + SIGPIPE, as the shell reports a piped command it cut short


def _quiet_stdout() -> None:
    """Point stdout at the null device, so the interpreter's final flush of what the closed
    pipe did not take raises nothing more (the ``signal`` module's documented recipe); a
    stdout without a file descriptor (a caller's own stream) is left as it is."""
    try:
        fd = sys.stdout.fileno()
    except (OSError, ValueError):  # io.UnsupportedOperation is both
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


if __name__ == "__main__":
    sys.exit(main())
