"""The official split of the shared NanoBench flights (``../shared/flight-logs/nanobench``)
into the flights a model is fitted on and those it is judged on: every second repetition
(``_rep2``: both controllers, every speed of the trefoil, the linear ramp) and two whole
patterns it never sees (``B3_figure8_*``, ``B8_star_*``) are held out; the rest train. The
six unprefixed files that repeat a prefixed file's flight (``nanobench.TWINS``) are on
neither side, so no flight is both fitted on and judged on, or counted twice (by the name
rule alone three would have leaked: e.g. ``B9_trefoil_slow_rep2``, held out, is
``mellinger_B9_trefoil_slow_rep1``, trained on). A figure quoted for a model says which side
it is on; none is quoted on its training side alone."""

from __future__ import annotations

from pathlib import Path

from quadlab.control.flightlogs.nanobench import TWINS

HELD_OUT_PATTERNS = ("B3_figure8_", "B8_star_")
HELD_OUT_REPETITION = "_rep2"


def _stem(path: str | Path) -> str:
    name = Path(path).name
    return name.split(".csv")[0]


def is_held_out(path: str | Path) -> bool:
    """Whether a NanoBench flight is on the held-out (test) side of the split."""
    stem = _stem(path)
    return stem.endswith(HELD_OUT_REPETITION) or any(
        stem.startswith(p) or stem.split("_", 1)[-1].startswith(p) for p in HELD_OUT_PATTERNS
    )


def split(folder: str | Path) -> tuple[list[Path], list[Path]]:
    """(train, test): the NanoBench flights (``*.csv.gz`` and ``*.csv``) in ``folder``,
    without the repeated recordings (``nanobench.TWINS``)."""
    files = sorted(
        p
        for p in Path(folder).iterdir()
        if p.name.endswith((".csv.gz", ".csv")) and _stem(p) not in TWINS
    )
    return [p for p in files if not is_held_out(p)], [p for p in files if is_held_out(p)]
