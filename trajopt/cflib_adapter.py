"""Upload to a Crazyflie with cflib (the one adapter module for ``cflib``, imported lazily):
the pieces go into the drone's trajectory memory and are defined as a trajectory of the
high-level commander, ready for ``cf.high_level_commander.start_trajectory``."""

from __future__ import annotations

from typing import Any

from quadlab.trajopt.errors import ExportError
from quadlab.trajopt.trajectory import PiecewisePolynomial
from quadlab.trajopt.trajectory_files import CRAZYFLIE_PIECE_BYTES, crazyflie_rows


def upload_trajectory(
    cf: Any,
    trajectory: PiecewisePolynomial,
    trajectory_id: int = 1,
    start_addr: int = 0,
) -> int:
    """Write ``trajectory`` (at most 31 pieces of degree <= 7: ``exports.fit_crazyflie``
    first for longer ones) into the trajectory memory of the connected Crazyflie ``cf``
    (a ``cflib.crazyflie.Crazyflie`` whose memories have been read) at ``start_addr`` and
    define it as high-level-commander trajectory ``trajectory_id``.

    Returns:
        Bytes written (132 a piece).

    Raises:
        ExportError: the pieces do not fit, the drone has no trajectory memory, the memory
            is too small from ``start_addr`` on, or the write failed.
    """
    from cflib.crazyflie.mem import MemoryElement, Poly4D

    if not (isinstance(trajectory_id, int) and 0 <= trajectory_id <= 255):
        raise ExportError(f"trajectory_id must be an integer in [0, 255], got {trajectory_id!r}")
    rows = crazyflie_rows(trajectory)
    size = len(rows) * CRAZYFLIE_PIECE_BYTES
    mems = cf.mem.get_mems(MemoryElement.TYPE_TRAJ)
    if not mems:
        raise ExportError("the Crazyflie reports no trajectory memory (is it connected?)")
    mem = mems[0]
    if not (isinstance(start_addr, int) and 0 <= start_addr and start_addr + size <= mem.size):
        raise ExportError(
            f"{len(rows)} pieces ({size} bytes) from address {start_addr} do not fit the "
            f"Crazyflie's {mem.size}-byte trajectory memory"
        )
    mem.trajectory = [
        Poly4D(
            float(r[0]),
            *(Poly4D.Poly([float(v) for v in r[1 + 8 * a : 9 + 8 * a]]) for a in range(4)),
        )
        for r in rows
    ]
    if not mem.write_data_sync(start_addr):
        raise ExportError("writing the trajectory memory failed (link lost?)")
    cf.high_level_commander.define_trajectory(trajectory_id, start_addr, len(rows))
    return size
