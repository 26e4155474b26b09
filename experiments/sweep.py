"""Parameter sweeps: local processes by default, or a Dask distributed cluster.

A sweep config is a JSON object::

    {"name": "margins", "maps": ["lab_maze_1", "lab_maze_2"], "planner": "astar",
     "trajectory": "min-snap-optimized",
     "grid": {"margin": [0.25, 0.3], "thrust_fraction": [0.6, 0.8],
              "settling_time": [1.627], "seed": [0, 1]},
     "disturbances": {"gust_std": 0.2, "position_noise": 0.002},
     "engine": "local", "jobs": 2}

Every grid point flies every map (with the disturbances, seeded by the point's ``seed``);
rows are appended to ``OUT/results.jsonl`` as they finish and a rerun skips finished rows.
``engine: "dask"`` with ``scheduler: "tcp://host:port"`` runs the same jobs on an existing
Dask cluster (results are identical: every random draw is seeded by the job).

Why Dask: it is pure Python from PyPI, starts on a laptop or attaches to a lab cluster
(SSH, SLURM through dask-jobqueue) with the same futures API, and ships plain functions
and dataclasses; Ray brings its own object store and runtime, a far heavier dependency
for jobs that take milliseconds and exchange a few numbers.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from quadlab.experiments.results import ResultStore
from quadlab.maps.errors import QuadlabError

GRID_KEYS = ("margin", "thrust_fraction", "settling_time", "seed", "speed")
CONFIG_KEYS = (
    "name",
    "maps",
    "planner",
    "trajectory",
    "grid",
    "disturbances",
    "engine",
    "scheduler",
    "jobs",
)
DISTURBANCE_KEYS = (
    "wind",
    "gust_std",
    "gust_time_constant",
    "mass_error",
    "thrust_scale",
    "position_noise",
    "velocity_noise",
    "attitude_noise",
    "rate_noise",
    "latency",
)
DEFAULTS = {"margin": 0.25, "thrust_fraction": 0.8, "settling_time": 1.627, "seed": 0, "speed": 1.0}


SCHEDULER_TIMEOUT = 10.0
"""s to wait for a Dask scheduler to answer before the sweep is refused."""


class SweepConfigError(QuadlabError, ValueError):
    """A sweep config that is malformed (the message names the file and the key)."""


@dataclass(frozen=True)
class SweepConfig:
    """A parsed sweep config (see the module docstring)."""

    name: str
    maps: tuple[str, ...]
    planner: str = "astar"
    trajectory: str = "min-snap-optimized"
    grid: dict[str, tuple] = field(default_factory=dict)
    disturbances: dict[str, Any] = field(default_factory=dict)
    engine: str = "local"
    scheduler: str | None = None
    jobs: int = 2

    def points(self) -> list[dict[str, Any]]:
        """Every grid point, with defaults for the keys the grid leaves out."""
        keys = list(self.grid)
        return [
            {**DEFAULTS, **dict(zip(keys, vals, strict=True))}
            for vals in itertools.product(*self.grid.values())
        ]


def _fail(src: str, key: str, problem: str) -> SweepConfigError:
    return SweepConfigError(f"{src}: {key}: {problem}")


def parse_config(doc: Any, src: str = "<config>") -> SweepConfig:
    """Validate a sweep config document; unknown keys (typos) are errors naming them."""
    import difflib

    from quadlab.experiments.kinds import TRAJECTORIES
    from quadlab.maps import load_world
    from quadlab.planners import METHODS

    if not isinstance(doc, dict):
        raise _fail(src, "", "expected a JSON object")

    def unknown(keys, known, where):
        for k in keys:
            if k not in known:
                near = difflib.get_close_matches(k, known, 1)
                raise _fail(
                    src,
                    f"{where}{k}",
                    "unknown key"
                    + (
                        f" (did you mean {near[0]!r}?)" if near else f" (known: {', '.join(known)})"
                    ),
                )

    unknown(doc, CONFIG_KEYS, "")
    maps = doc.get("maps")
    if not isinstance(maps, list) or not maps or not all(isinstance(m, str) for m in maps):
        raise _fail(src, "maps", "expected a non-empty list of map names or paths")
    for m in maps:
        load_world(m)
    grid = doc.get("grid", {})
    if not isinstance(grid, dict):
        raise _fail(src, "grid", "expected an object of lists")
    unknown(grid, GRID_KEYS, "grid.")
    for k, v in grid.items():
        if (
            not isinstance(v, list)
            or not v
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        ):
            raise _fail(src, f"grid.{k}", "expected a non-empty list of numbers")
    dist = doc.get("disturbances", {})
    if not isinstance(dist, dict):
        raise _fail(src, "disturbances", "expected an object")
    unknown(dist, DISTURBANCE_KEYS, "disturbances.")
    planner = doc.get("planner", "astar")
    if planner not in METHODS:
        raise _fail(src, "planner", f"unknown planner {planner!r}")
    traj = doc.get("trajectory", "min-snap-optimized")
    if traj not in TRAJECTORIES:
        raise _fail(
            src,
            "trajectory",
            f"unknown trajectory kind {traj!r} (expected one of {', '.join(TRAJECTORIES)})",
        )
    engine = doc.get("engine", "local")
    if engine not in ("local", "dask"):
        raise _fail(src, "engine", f"expected 'local' or 'dask', got {engine!r}")
    if engine == "dask" and not isinstance(doc.get("scheduler"), str):
        raise _fail(
            src,
            "scheduler",
            "engine 'dask' needs the scheduler address, e.g. 'tcp://127.0.0.1:8786'",
        )
    jobs = doc.get("jobs", 2)
    if not isinstance(jobs, int) or jobs < 1:
        raise _fail(src, "jobs", f"expected an integer >= 1, got {jobs!r}")
    return SweepConfig(
        str(doc.get("name", "sweep")),
        tuple(maps),
        planner,
        traj,
        {k: tuple(v) for k, v in grid.items()},
        dict(dist),
        engine,
        doc.get("scheduler"),
        jobs,
    )


def load_config(path: str | Path) -> SweepConfig:
    """Read and validate a sweep config file."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise _fail(str(p), "", f"cannot read ({exc.strerror})") from None
    except json.JSONDecodeError as exc:
        raise _fail(str(p), "", f"not valid JSON ({exc.msg} at line {exc.lineno})") from None
    return parse_config(doc, str(p))


def run_point(job: dict[str, Any]) -> dict[str, Any]:
    """Fly one map at one grid point; returns the row (never raises for a failed flight)."""
    from dataclasses import replace

    from quadlab.control import Disturbances, SE3Controller, report_gains, simulate
    from quadlab.experiments.pipeline import AGGRESSIVE_LIMITS, flight_problem, make_trajectory
    from quadlab.maps import load_world

    p = job["point"]
    row = {
        "map": job["map"],
        "point": p,
        "success": False,
        "flight_time": None,
        "min_clearance": None,
        "reason": None,
    }
    try:
        w = load_world(job["map"])
        limits = replace(AGGRESSIVE_LIMITS, thrust_fraction=p["thrust_fraction"])
        opt = job["trajectory"] == "min-snap-optimized"
        res = make_trajectory(
            w,
            "min-snap" if opt else job["trajectory"],
            method=job["planner"],
            speed=p["speed"],
            margin=p["margin"],
            optimize_time=opt,
            limits=limits,
            seed=int(p["seed"]),
        )
        dist = Disturbances(
            **{k: tuple(v) if isinstance(v, list) else v for k, v in job["disturbances"].items()},
            seed=int(p["seed"]),
        )
        ctrl = SE3Controller(gains=report_gains(settling_time=p["settling_time"]))
        log = simulate(
            res.trajectory, w, controller=ctrl, disturbances=dist, robot_radius=p["margin"]
        )
        s = log.summary()
        problem = flight_problem(s, p["margin"])
        row.update(
            success=problem is None,
            flight_time=s["flight_time"],
            min_clearance=s["min_clearance"],
            reason=problem,
        )
    except QuadlabError as exc:
        row["reason"] = str(exc).splitlines()[0]
    return row


def run_sweep(
    config: SweepConfig, out: str | Path, progress: Callable[[dict], None] | None = None
) -> list[dict]:
    """Run (or resume) a sweep into ``out``; returns every row of it."""
    store = ResultStore(
        out,
        key_fields=("map", "point"),
        columns=("map", "point", "success", "flight_time", "min_clearance", "reason"),
    )
    jobs = [
        {
            "map": m,
            "point": p,
            "planner": config.planner,
            "trajectory": config.trajectory,
            "disturbances": config.disturbances,
        }
        for p in config.points()
        for m in config.maps
    ]
    done = store.done()
    todo = [j for j in jobs if store.key(j) not in done]
    if config.engine == "dask":
        from distributed import Client, as_completed

        try:
            client = Client(config.scheduler, timeout=SCHEDULER_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:  # unreachable or not an address
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise SweepConfigError(
                f"scheduler: cannot connect to the Dask scheduler {config.scheduler!r} ({msg})"
            ) from None
        with client:
            for fut in as_completed(client.map(run_point, todo, pure=False)):
                row = fut.result()
                store.add(row)
                if progress:
                    progress(row)
    elif config.jobs > 1 and len(todo) > 1:
        from concurrent.futures import as_completed

        from quadlab.control.worker_pool import worker_pool

        with worker_pool(config.jobs) as pool:
            for fut in as_completed([pool.submit(run_point, j) for j in todo]):
                row = fut.result()
                store.add(row)
                if progress:
                    progress(row)
    else:
        for j in todo:
            row = run_point(j)
            store.add(row)
            if progress:
                progress(row)
    keys = {store.key(j) for j in jobs}
    return [r for r in store.rows if store.key(r) in keys]


def best_point(rows: list[dict], maps: tuple[str, ...]) -> dict[str, Any] | None:
    """The parameter set (seed aside) that flies every map under every seed without failure,
    with the shortest total mean flight time; None when no set does."""
    groups: dict[str, list[dict]] = {}
    for r in rows:
        params = {k: v for k, v in r["point"].items() if k != "seed"}
        groups.setdefault(json.dumps(params, sort_keys=True), []).append(r)
    best = None
    for params, rs in groups.items():
        if not all(r["success"] for r in rs) or {r["map"] for r in rs} != set(maps):
            continue
        total = sum(
            sum(r["flight_time"] for r in rs if r["map"] == m) / sum(r["map"] == m for r in rs)
            for m in maps
        )
        kept = min(r["min_clearance"] for r in rs)
        if best is None or total < best["total_flight_time"]:
            best = {
                "params": json.loads(params),
                "total_flight_time": total,
                "min_clearance": kept,
                "flights": len(rs),
            }
    return best


REPORT_QUESTION = {
    "name": "one-parameter-set-for-every-leg",
    "maps": ["lab_maze_1", "lab_maze_2", "lab_maze_3"],
    "planner": "astar",
    "trajectory": "min-snap-optimized",
    "grid": {
        "margin": [0.25, 0.3],
        "thrust_fraction": [0.6, 0.7, 0.8],
        "settling_time": [1.2, 1.627],
        "seed": [0, 1, 2],
    },
    "disturbances": {"gust_std": 0.3, "position_noise": 0.002, "latency": 0.01, "mass_error": 0.05},
    "engine": "local",
    "jobs": 2,
}
"""The report found parameters that passed each map but differed from map to map: this preset
looks for one set (margin, thrust budget, controller settling time) that flies every leg of
the lab maze under gusts, noise, latency and a mass error, with the shortest total time."""
