"""The upload writes the expected bytes through cflib's own memory classes, over a fake link
that answers like a Crazyflie's memory port (no drone)."""

from __future__ import annotations

import struct
import threading

import numpy as np
import pytest
from quadlab.trajopt import ExportError, min_snap
from quadlab.trajopt.cflib_adapter import upload_trajectory
from quadlab.trajopt.trajectory_files import crazyflie_rows


class FakeCrazyflie:
    """The parts of ``cflib.crazyflie.Crazyflie`` the upload uses (cflib's own ``Memory``
    and ``HighLevelCommander`` on it), over a fake link that answers the memory port like a
    Crazyflie with one trajectory memory: cflib discovers it (memory refresh), and each
    written chunk is stored and acknowledged from another thread, as the radio does."""

    def __init__(self, memory_size: int = 4096, trajectory_memory: bool = True) -> None:
        from cflib.crazyflie.high_level_commander import HighLevelCommander
        from cflib.crazyflie.mem import Memory
        from cflib.utils.callbacks import Caller, Syncer

        self.disconnected = Caller()
        self._callbacks: dict[int, list] = {}
        self.sent: list = []
        self.memory = bytearray(memory_size)
        self._memories = 1 if trajectory_memory else 0
        self.mem = Memory(self)
        self.high_level_commander = HighLevelCommander(self)
        done = Syncer()
        self.mem.refresh(done.success_cb, done.failure_cb)  # as cflib does on connecting
        done.wait()

    def add_port_callback(self, port, cb):
        self._callbacks.setdefault(port, []).append(cb)

    def _reply(self, channel: int, data: bytes) -> None:
        from cflib.crtp.crtpstack import CRTPPacket, CRTPPort

        pk = CRTPPacket()
        pk.set_header(CRTPPort.MEM, channel)
        pk.data = data
        for cb in self._callbacks.get(CRTPPort.MEM, []):
            threading.Timer(0.0, cb, (pk,)).start()

    def send_packet(self, pk, expected_reply=(), resend=False, timeout=0.2):
        from cflib.crazyflie.mem import MemoryElement
        from cflib.crtp.crtpstack import CRTPPort

        data = bytes(pk.data)
        self.sent.append((pk.port, pk.channel, data))
        if pk.port != CRTPPort.MEM:
            return
        if pk.channel == 0 and data[0] == 1:  # how many memories
            self._reply(0, bytes([1, self._memories]))
        elif pk.channel == 0 and data[0] == 2:  # details of memory 0: the trajectory memory
            info = struct.pack("<BBI8s", 0, MemoryElement.TYPE_TRAJ, len(self.memory), bytes(8))
            self._reply(0, bytes([2]) + info)
        elif pk.channel == 2:  # a write: store, then acknowledge
            mem_id, addr = struct.unpack("<BI", data[:5])
            self.memory[addr : addr + len(data) - 5] = data[5:]
            self._reply(2, struct.pack("<BIB", mem_id, addr, 0))


def _traj():
    pts = np.array([[0, 0, 1.0], [1.0, 0.5, 1.2], [1.5, -0.5, 1.0], [0.5, -1.0, 1.3]])
    return min_snap(pts, speed=1.0)


def test_upload_writes_the_pieces_as_float32_and_defines_the_trajectory():
    cf = FakeCrazyflie()
    tr = _traj()
    n = upload_trajectory(cf, tr, trajectory_id=3, start_addr=264)
    rows = crazyflie_rows(tr)
    assert n == 132 * len(rows) == 396
    # the firmware's struct poly4d: x, y, z, yaw coefficients (8 float32 each), then duration
    expected = b"".join(
        struct.pack("<32f", *np.concatenate([r[1:9], r[9:17], r[17:25], r[25:33]]))
        + struct.pack("<f", r[0])
        for r in rows
    )
    assert bytes(cf.memory[264 : 264 + n]) == expected
    assert cf.memory[:264] == bytes(264) and cf.memory[264 + n :] == bytes(4096 - 264 - n)
    # the define packet of the high-level commander: command 6, id, location mem (1),
    # type poly4d (0), offset, pieces
    port, _, data = cf.sent[-1]
    assert port == 8 and data == struct.pack("<BBBBIB", 6, 3, 1, 0, 264, len(rows))


def test_upload_refuses_what_does_not_fit():
    cf = FakeCrazyflie(memory_size=300)
    with pytest.raises(ExportError, match="do not fit the Crazyflie's 300-byte"):
        upload_trajectory(cf, _traj())
    with pytest.raises(ExportError, match="trajectory_id"):
        upload_trajectory(FakeCrazyflie(), _traj(), trajectory_id=300)
    cf = FakeCrazyflie(trajectory_memory=False)
    with pytest.raises(ExportError, match="no trajectory memory"):
        upload_trajectory(cf, _traj())
