"""``run_compare``: every map x planner x trajectory, in parallel, resumable, with figures."""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

from quadlab.control.worker_pool import worker_pool
from quadlab.experiments.combos import Combination, run_combination
from quadlab.experiments.kinds import DEFAULT_TRAJECTORIES, PLANNERS, TRAJECTORIES
from quadlab.experiments.results import ResultStore
from quadlab.maps import bundled_names, load_world
from quadlab.planners import METHODS
from quadlab.trajopt.errors import TrajoptError

FIGURE_PLANNER = "astar"
"""Flight figures are drawn for the rows of this planner (one per map and trajectory)."""


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(text).stem if text.endswith(".json") else text)


def _work(c: Combination, out: str) -> dict[str, Any]:
    keep: dict[str, Any] = {}
    row = run_combination(c, keep if c.planner == FIGURE_PLANNER else None)
    if keep:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from quadlab.experiments.figures import flight_figure, time_series_figure

        base = Path(out) / f"{_slug(c.map)}_{c.trajectory}"
        ratio = (
            f", {row['topp_ratio']:.2f}x the time-optimal bound" if row.get("topp_ratio") else ""
        )
        title = (
            f"{keep['world'].name}: {c.trajectory} via {c.planner} ({row['status']}, "
            f"flight {row['flight_time'] or float('nan'):.2f} s{ratio})"
        )
        fig = flight_figure(
            keep["world"], keep["result"].plan.path, keep["result"].trajectory, keep["log"], title
        )
        fig.savefig(f"{base}_paths.png", dpi=90)
        plt.close(fig)
        fig = time_series_figure(keep["log"], title)
        fig.savefig(f"{base}_time.png", dpi=90)
        plt.close(fig)
    return row


def combinations(
    maps: Sequence[str], planners: Sequence[str], trajectories: Sequence[str], **settings: Any
) -> list[Combination]:
    """Every combination, checking the names first (unknown ones are a clear error)."""
    for p in planners:
        if p not in METHODS:
            raise TrajoptError(f"unknown planner {p!r} (expected one of {', '.join(METHODS)})")
    for t in trajectories:
        if t not in TRAJECTORIES:
            raise TrajoptError(
                f"unknown trajectory kind {t!r} (expected one of {', '.join(TRAJECTORIES)})"
            )
    for m in maps:
        load_world(m)  # a bad map stops the run before anything is flown
    return [Combination(m, p, t, **settings) for m in maps for p in planners for t in trajectories]


def run_compare(
    out: str | Path,
    maps: Sequence[str] | None = None,
    planners: Sequence[str] = PLANNERS,
    trajectories: Sequence[str] = DEFAULT_TRAJECTORIES,
    jobs: int = 2,
    progress: Callable[[dict[str, Any]], None] | None = None,
    **settings: Any,
) -> list[dict[str, Any]]:
    """Run (or resume) a comparison into ``out``; returns all rows (old and new).

    Rows already in ``out/results.jsonl`` are not run again. Results are written as they
    complete. ``jobs`` worker processes run the combinations (1: in this process).
    """
    combos = combinations(list(maps or bundled_names()), planners, trajectories, **settings)
    store = ResultStore(out)
    done = store.done()
    todo = [
        c
        for c in combos
        if store.key({"map": c.map, "planner": c.planner, "trajectory": c.trajectory}) not in done
    ]
    if jobs <= 1:
        for c in todo:
            row = _work(c, str(out))
            store.add(row)
            if progress:
                progress(row)
    else:
        with worker_pool(jobs) as pool:
            futures = [pool.submit(_work, c, str(out)) for c in todo]
            for f in as_completed(futures):
                row = f.result()
                store.add(row)
                if progress:
                    progress(row)
    order = {c.key: i for i, c in enumerate(combos)}
    rows = [r for r in store.rows if (r["map"], r["planner"], r["trajectory"]) in order]
    return sorted(rows, key=lambda r: order[(r["map"], r["planner"], r["trajectory"])])


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """A fixed-width table, one line per row."""
    cols = [
        ("map", 16, "s"),
        ("planner", 10, "s"),
        ("trajectory", 21, "s"),
        ("success", 7, "s"),
        ("flight_time", 8, ".2f"),
        ("flight_distance", 8, ".2f"),
        ("planning_time", 8, ".3f"),
        ("trajectory_time", 8, ".3f"),
        ("min_clearance", 8, ".3f"),
        ("max_tracking_error", 8, ".3f"),
        ("rms_tracking_error", 8, ".3f"),
        ("peak_thrust_ratio", 7, ".2f"),
        ("topp_ratio", 6, ".2f"),
        ("certified_for", 14, "s"),
    ]
    heads = [
        "map",
        "planner",
        "trajectory",
        "ok",
        "flight s",
        "dist m",
        "plan s",
        "traj s",
        "clear m",
        "err max",
        "err rms",
        "thrust",
        "/TOPP",
        "certified for",
    ]
    lines = [
        " ".join(
            f"{h:>{w}s}" if 3 < i < len(cols) - 1 else f"{h:{w}s}"
            for i, ((_, w, _), h) in enumerate(zip(cols, heads, strict=True))
        )
    ]
    for r in rows:
        cells = []
        for k, w, f in cols:
            v = r.get(k)
            if k == "map":
                v = _slug(str(v))
            if v is None:
                cells.append(f"{'-':>{w}s}")
            elif f == "s":
                cells.append(f"{str(v)[:w]:{w}s}")
            else:
                cells.append(f"{v:{w}{f}}")
        lines.append(" ".join(cells))
    return "\n".join(lines)


def summary_line(rows: Sequence[dict[str, Any]]) -> str:
    """How many combinations succeeded, in all and per trajectory kind, each kind with what
    it is (``combos.KIND_NOTES``: the naive baselines fail where they cut corners, which is
    expected, not a broken install), and the set the flight-ready rows were certified for."""
    from quadlab.experiments.combos import KIND_NOTES

    kinds = list(dict.fromkeys(r["trajectory"] for r in rows))
    parts = []
    for k in kinds:
        sel = [r for r in rows if r["trajectory"] == k]
        note = KIND_NOTES.get(k, "")
        sets = sorted({r["certified_for"] for r in sel if r.get("certified_for")})
        if sets:
            note = f"certified for {' / '.join(sets)} only (another loop or controller: quadlab certify)"
        parts.append(
            f"{k} {sum(r['success'] for r in sel)}/{len(sel)}" + (f" ({note})" if note else "")
        )
    ok = sum(r["success"] for r in rows)
    return f"{ok}/{len(rows)} combinations succeeded: " + "; ".join(parts)


def bar_chart(
    rows: Sequence[dict[str, Any]], path: str | Path, planner: str = FIGURE_PLANNER
) -> None:
    """Flight time per trajectory type per map (failed rows drawn hatched at zero)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    sel = [r for r in rows if r["planner"] == planner]
    maps = list(dict.fromkeys(_slug(r["map"]) for r in sel))
    kinds = list(dict.fromkeys(r["trajectory"] for r in sel))
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(maps)), 4))
    width = 0.8 / max(len(kinds), 1)
    for j, k in enumerate(kinds):
        vals = []
        for m in maps:
            r = next((r for r in sel if _slug(r["map"]) == m and r["trajectory"] == k), None)
            vals.append(r["flight_time"] if r and r["success"] and r["flight_time"] else 0.0)
        ax.bar(np.arange(len(maps)) + j * width, vals, width, label=k)
    ax.set_xticks(
        np.arange(len(maps)) + width * (len(kinds) - 1) / 2, maps, rotation=30, ha="right"
    )
    ax.set_ylabel("flight time (s), 0 = failed")
    ax.set_title(f"flight time per trajectory type ({planner})")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
