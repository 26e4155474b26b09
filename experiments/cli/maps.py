"""``quadlab maps list | check MAP... | plot MAP --out PNG``."""

from __future__ import annotations

import argparse
import sys

from quadlab.maps import bundled_names, load_world, map_problems
from quadlab.maps.errors import MapError


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``maps`` command and its subcommands."""
    p = sub.add_parser("maps", help="list, check and plot maps")
    msub = p.add_subparsers(dest="maps_command", required=True, parser_class=type(p))
    msub.add_parser("list", help="bundled map names, one a line").set_defaults(func=_list)
    c = msub.add_parser("check", help="load and validate maps (exit 2 on the first bad one)")
    c.add_argument("maps", nargs="+", metavar="MAP", help="bundled name or JSON path")
    c.set_defaults(func=_check)
    pl = msub.add_parser("plot", help="draw a map to a PNG")
    pl.add_argument("map", metavar="MAP")
    pl.add_argument("--out", required=True, help="PNG file to write")
    pl.set_defaults(func=_plot)


def _list(args: argparse.Namespace) -> int:
    for name in bundled_names():
        print(name)
    return 0


def _check(args: argparse.Namespace) -> int:
    for src in args.maps:
        world = load_world(src)
        problems = map_problems(world)
        if problems:
            raise MapError(src, "start" if problems[0].startswith("start") else "goal", problems[0])
        print(f"{src}: ok ({world!r})", file=sys.stdout)
    return 0


def _plot(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from quadlab.maps import plot_world

    fig, _ = plot_world(load_world(args.map))
    fig.savefig(args.out, dpi=120, bbox_inches="tight")
    print(args.out)
    return 0
