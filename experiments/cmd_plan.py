"""``quadlab plan MAP ...`` (added with the planners)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``plan`` command (filled in by the planners)."""
