"""A results folder that never loses a finished row: an append-only JSON-lines journal,
rewritten atomically into results.json and results.csv after every row, and read back to
resume an interrupted run."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def json_ready(v: Any) -> Any:
    """``v`` with non-finite numbers (nan flight times, inf clearances) as None and numpy
    scalars as Python ones, nested dicts and lists included."""
    if isinstance(v, dict):
        return {k: json_ready(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_ready(x) for x in v]
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    return v


def strict_json(obj: Any) -> str:
    """``json.dumps`` of ``json_ready(obj)``: standard JSON that every parser reads."""
    return json.dumps(json_ready(obj), allow_nan=False)


class ResultStore:
    """Rows of a run in ``folder`` (results.jsonl, results.json, results.csv).

    Args:
        folder: where the files live (created).
        key_fields: the fields that identify a row (a row with a known key is done).
        columns: CSV columns (default: compare's ROW_KEYS and wall_time).
    """

    def __init__(
        self,
        folder: str | Path,
        key_fields: tuple[str, ...] = ("map", "planner", "trajectory"),
        columns: tuple[str, ...] | None = None,
    ) -> None:
        self.key_fields = key_fields
        if columns is None:
            from quadlab.experiments.combos import ROW_KEYS

            columns = (*ROW_KEYS, "wall_time")
        self.columns = columns
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.journal = self.folder / "results.jsonl"
        self.rows: list[dict[str, Any]] = []
        if self.journal.exists():
            for line in self.journal.read_text(encoding="utf-8").splitlines():
                try:
                    self.rows.append(json.loads(line))
                except json.JSONDecodeError:
                    continue  # a line cut by an interruption: that row runs again

    def key(self, row: dict[str, Any]) -> tuple:
        """The key of a row (or of a job description with the same fields)."""
        return tuple(json.dumps(row.get(k), sort_keys=True) for k in self.key_fields)

    def done(self) -> set[tuple]:
        """Keys already finished."""
        return {self.key(r) for r in self.rows}

    def add(self, row: dict[str, Any]) -> None:
        """Append a finished row and rewrite the summaries atomically."""
        clean = json_ready(row)
        with open(self.journal, "a", encoding="utf-8") as f:
            f.write(json.dumps(clean) + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.rows.append(clean)
        self.write_summaries()

    def write_summaries(self) -> None:
        _atomic_write(self.folder / "results.json", json.dumps(self.rows, indent=1) + "\n")
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(self.columns), extrasaction="ignore")
        w.writeheader()
        for r in self.rows:
            w.writerow(r)
        _atomic_write(self.folder / "results.csv", buf.getvalue())
