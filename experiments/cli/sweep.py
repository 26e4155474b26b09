"""``quadlab sweep CONFIG --out DIR`` (CONFIG: a JSON file, or the preset name ``report-question``)."""

from __future__ import annotations

import argparse
import json
import sys


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` command."""
    p = sub.add_parser("sweep", help="parameter sweeps, local or on a Dask cluster")
    p.add_argument("config", metavar="CONFIG", help="sweep JSON file, or 'report-question'")
    p.add_argument("--out", required=True, help="results folder (resumes if it holds results)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (sets engine 'dask')")
    p.set_defaults(func=_sweep)


def _sweep(args: argparse.Namespace) -> int:
    from quadlab.experiments.sweep import REPORT_QUESTION, best_point, load_config, parse_config
    from tqdm import tqdm

    if args.config == "report-question":
        doc = dict(REPORT_QUESTION)
        if args.scheduler:
            doc.update(engine="dask", scheduler=args.scheduler)
        cfg = parse_config(doc, "report-question")
    else:
        cfg = load_config(args.config)
        if args.scheduler:
            cfg = parse_config(
                {
                    **json.loads(open(args.config, encoding="utf-8").read()),
                    "engine": "dask",
                    "scheduler": args.scheduler,
                },
                args.config,
            )
    from quadlab.experiments.sweep import run_sweep

    bar = tqdm(total=len(cfg.points()) * len(cfg.maps), unit="flight", file=sys.stderr)
    try:
        rows = run_sweep(cfg, args.out, progress=lambda r: bar.update(1))
    finally:  # the bar's line ends before any error is said
        bar.close()
    ok = sum(r["success"] for r in rows)
    print(f"{cfg.name}: {ok}/{len(rows)} flights succeeded; rows in {args.out}/results.json")
    best = best_point(rows, cfg.maps)
    if best is None:
        print("no single parameter set flies every map under every seed")
        return 1
    print(
        f"best single set: {best['params']}: total flight time {best['total_flight_time']:.2f} s over "
        f"{len(cfg.maps)} maps, smallest flown clearance {best['min_clearance']:.3f} m"
    )
    return 0
