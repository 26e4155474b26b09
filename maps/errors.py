"""The exception hierarchy of quadlab.

Every error quadlab raises on bad input derives from :class:`QuadlabError`, so a script or
the command line can catch one type; a well-formed request without an answer raises a
:class:`NoSolutionError` (also a QuadlabError), which the command line tells apart. Later packages (planners, trajopt, control,
experiments) add subclasses of their own; they live here because ``quadlab.maps`` is the
leftmost package of the data flow and every other package may import it.
"""

from __future__ import annotations


class QuadlabError(Exception):
    """Base class of every error quadlab raises for bad input or an impossible request."""


class NoSolutionError(QuadlabError):
    """A well-formed request without a (safe) answer: no path, an optimiser that did not
    converge, a trajectory that is not flight-ready or that cannot be exported safely. Not
    bad input: the command line exits 1 on it, and 2 on every other QuadlabError."""


class MapError(QuadlabError, ValueError):
    """A world file or World that is malformed.

    Attributes:
        source: the file path or bundled map name the problem was found in ("<dict>" for
            in-memory data).
        field: the JSON field concerned, e.g. ``"bounds.extents"`` or ``"blocks[3].extents"``
            (empty when the problem concerns the whole document).
        problem: what is wrong and what was expected.
    """

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = source
        self.field = field
        self.problem = problem
        where = f"{source}: {field}" if field else source
        super().__init__(f"{where}: {problem}")


class CollisionError(QuadlabError, ValueError):
    """Bad input to the clearance or collision layer (wrong shapes, non-finite points)."""
