"""What the command line costs before it computes anything: the wall time of a fresh
``quadlab`` process for commands that compute nothing (``maps list``, ``--help``, a
command's ``--help``) against Python starting with numpy alone and with nothing, in the
same run. Medians of --repeats.

    python -m quadlab.experiments.benchmarks.bench_cli_start [--repeats N]
"""

from __future__ import annotations

import argparse
import subprocess
import sys

from quadlab.experiments.benchmarks.timing import median_time

CASES = (
    ("quadlab maps list", ["-m", "quadlab.experiments.cli", "maps", "list"]),
    ("quadlab --help", ["-m", "quadlab.experiments.cli", "--help"]),
    ("quadlab trajectory --help", ["-m", "quadlab.experiments.cli", "trajectory", "--help"]),
)
PEERS = (("python -c 'import numpy'", ["-c", "import numpy"]), ("python -c pass", ["-c", "pass"]))


def _run(args: list[str]) -> None:
    subprocess.run([sys.executable, *args], check=True, capture_output=True)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    numpy_start = median_time(lambda: _run(PEERS[0][1]), args.repeats)
    print(f"{'process':32s} {'median s':>9s} {'/ numpy start':>14s}")
    for name, cmd in (*CASES, *PEERS):
        t = median_time(lambda cmd=cmd: _run(cmd), args.repeats)
        print(f"{name:32s} {t:9.3f} {t / numpy_start:14.2f}")


if __name__ == "__main__":
    main()
