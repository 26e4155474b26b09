"""Reading and writing worlds in the flightsim / RotorPy JSON format.

The format::

    {"bounds": {"extents": [xmin, xmax, ymin, ymax, zmin, zmax]},
     "blocks": [{"extents": [...], "color": [r, g, b]}, ...],
     "start": [x, y, z], "goal": [x, y, z]}

Files written by others do odd things; all of these load: axis pairs given max first
(sorted here), ``color`` missing, as 0-1 floats, 0-255 integers or a name, the bare token
``Infinity`` in an extra field, blocks outside the bounds, duplicate or zero-size blocks,
a missing ``blocks`` list, and fields quadlab does not know (kept for the round trip).
"""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from quadlab.maps.errors import MapError
from quadlab.maps.world import World

MAX_FILE_BYTES = 20_000_000
"""Largest world file read, in bytes; larger files are refused before reading."""

_KNOWN = {"bounds", "blocks", "start", "goal", "resolution", "margin"}


def bundled_names() -> list[str]:
    """Names of the maps shipped with quadlab, sorted."""
    data = resources.files("quadlab.maps") / "data"
    return sorted(p.name[:-5] for p in data.iterdir() if p.name.endswith(".json"))


def _number_list(src: str, fld: str, value: Any, n: int) -> np.ndarray:
    if not isinstance(value, (list, tuple)):
        raise MapError(src, fld, f"expected a list of {n} numbers, got {type(value).__name__}")
    if len(value) != n:
        raise MapError(src, fld, f"expected {n} numbers, got {len(value)}")
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise MapError(src, f"{fld}[{i}]", f"expected a number, got {v!r}")
        if not math.isfinite(v):
            raise MapError(src, f"{fld}[{i}]", f"expected a finite number, got {v!r}")
        out.append(float(v))
    return np.array(out, dtype=float)


def _sorted_extents(e: np.ndarray) -> np.ndarray:
    pairs = np.sort(e.reshape(3, 2), axis=1)
    return pairs.reshape(6)


def world_from_dict(doc: Any, source: str = "<dict>", name: str | None = None) -> World:
    """Build a World from a parsed JSON document, raising MapError naming the bad field."""
    if not isinstance(doc, dict):
        raise MapError(source, "", f"expected a JSON object at the top, got {type(doc).__name__}")
    if "bounds" not in doc:
        raise MapError(source, "bounds", "missing (expected {'extents': [6 numbers]})")
    bounds = doc["bounds"]
    if not isinstance(bounds, dict) or "extents" not in bounds:
        raise MapError(source, "bounds", "expected an object with an 'extents' list")
    b = _sorted_extents(_number_list(source, "bounds.extents", bounds["extents"], 6))
    if np.any(b[1::2] - b[0::2] <= 0):
        raise MapError(source, "bounds.extents", f"zero-volume bounds {b.tolist()}")

    raw_blocks = doc.get("blocks", [])
    if not isinstance(raw_blocks, list):
        raise MapError(source, "blocks", f"expected a list, got {type(raw_blocks).__name__}")
    blocks, colors, bextras = [], [], []
    for i, blk in enumerate(raw_blocks):
        if not isinstance(blk, dict) or "extents" not in blk:
            raise MapError(source, f"blocks[{i}]", "expected an object with an 'extents' list")
        blocks.append(
            _sorted_extents(_number_list(source, f"blocks[{i}].extents", blk["extents"], 6))
        )
        colors.append(blk.get("color"))
        bextras.append({k: v for k, v in blk.items() if k not in ("extents", "color")})

    def point(key: str) -> np.ndarray | None:
        return None if doc.get(key) is None else _number_list(source, key, doc[key], 3)

    res = doc.get("resolution")
    if res is not None:
        if isinstance(res, (int, float)) and not isinstance(res, bool):
            res = [res] * 3
        res = _number_list(source, "resolution", res, 3)
    margin = doc.get("margin")
    if margin is not None:
        if isinstance(margin, bool) or not isinstance(margin, (int, float)):
            raise MapError(source, "margin", f"expected a number, got {margin!r}")
        margin = float(margin)

    try:
        return World(
            bounds=b,
            blocks=np.array(blocks, dtype=float).reshape(-1, 6),
            colors=tuple(colors),
            start=point("start"),
            goal=point("goal"),
            resolution=res,
            margin=margin,
            name=name or source,
            extras={k: v for k, v in doc.items() if k not in _KNOWN},
            block_extras=tuple(bextras),
        )
    except MapError as exc:  # a field check inside World: name this source
        raise MapError(source, exc.field, exc.problem) from None


def world_from_json(text: str, source: str = "<string>", name: str | None = None) -> World:
    """Parse JSON text into a World (MapError on any problem, naming ``source``)."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MapError(source, "", f"not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except RecursionError:
        raise MapError(source, "", "JSON nested too deeply") from None
    return world_from_dict(doc, source=source, name=name)


def load_world(source: str | Path) -> World:
    """Load a bundled map by name or a world file by path.

    Args:
        source: a bundled name (see :func:`bundled_names`) or a path to a JSON file.

    Raises:
        MapError: the name is unknown, the file is missing, too large, or malformed.
    """
    src = str(source)
    path = Path(src)
    if not path.suffix and not path.exists():
        data = resources.files("quadlab.maps") / "data" / f"{src}.json"
        if not data.is_file():
            raise MapError(
                src,
                "",
                f"no such bundled map (known: {', '.join(bundled_names())}) and no such file",
            )
        return world_from_json(data.read_text(encoding="utf-8"), source=src, name=src)
    if not path.is_file():
        raise MapError(src, "", "no such file")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise MapError(src, "", f"file is {size} bytes, more than the {MAX_FILE_BYTES} accepted")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise MapError(src, "", "not UTF-8 text") from None
    return world_from_json(text, source=src, name=path.stem)


def world_to_dict(w: World) -> dict[str, Any]:
    """The JSON document of a World (inverse of :func:`world_from_dict`)."""
    doc: dict[str, Any] = {"bounds": {"extents": w.bounds.tolist()}}
    blocks = []
    for ext, color, extra in zip(w.blocks, w.colors, w.block_extras, strict=True):
        blk: dict[str, Any] = {"extents": ext.tolist()}
        if color is not None:
            blk["color"] = color
        blk.update(extra)
        blocks.append(blk)
    doc["blocks"] = blocks
    if w.start is not None:
        doc["start"] = w.start.tolist()
    if w.goal is not None:
        doc["goal"] = w.goal.tolist()
    if w.resolution is not None:
        doc["resolution"] = w.resolution.tolist()
    if w.margin is not None:
        doc["margin"] = w.margin
    doc.update(w.extras)
    return doc
