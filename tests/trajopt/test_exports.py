"""Exports: the exchange CSV and the Crazyflie format (checked with cflib's Poly4D)."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from quadlab.trajopt import ExportError, constant_velocity, min_snap
from quadlab.trajopt.trajectory_files import (
    CRAZYFLIE_MAX_PIECES,
    CSV_HEADER,
    read_crazyflie,
    read_csv,
    write_crazyflie,
    write_csv,
)

WAYPOINTS = np.array([[0, 0, 1], [1, 0.5, 1.2], [2, 0, 1], [2.5, 1, 0.8], [1, 1.5, 1]], dtype=float)


def test_csv_round_trip(tmp_path):
    tr = min_snap(WAYPOINTS, speed=1.0)
    f = tmp_path / "traj.csv"
    n = write_csv(tr, f, rate=200.0)
    assert f.read_text().splitlines()[0] == CSV_HEADER
    table = read_csv(f)
    assert table.shape == (n, 18)
    np.testing.assert_allclose(np.diff(table[:, 0]), 1 / 200.0, atol=1e-9)
    t = table[:, 0]
    for k, cols in enumerate(
        [slice(1, 4), slice(4, 7), slice(7, 10), slice(10, 13), slice(13, 16)]
    ):
        np.testing.assert_allclose(table[:, cols], tr(t, k), rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(table[-1, 1:4], WAYPOINTS[-1], atol=1e-8)
    np.testing.assert_allclose(table[-1, 4:16], 0.0, atol=1e-8)


def test_csv_of_constant_velocity_ends_at_rest(tmp_path):
    tr = constant_velocity(WAYPOINTS, 1.0)
    write_csv(tr, tmp_path / "cv.csv")
    table = read_csv(tmp_path / "cv.csv")
    assert table[-1, 0] > tr.duration
    np.testing.assert_allclose(table[-1, 1:4], WAYPOINTS[-1])
    np.testing.assert_array_equal(table[-1, 4:7], 0.0)
    with pytest.raises(ExportError, match="100 Hz"):
        write_csv(tr, tmp_path / "slow.csv", rate=50.0)


def test_crazyflie_round_trip_through_cflib_poly4d(tmp_path):
    import cflib.crazyflie.mem as mem

    tr = min_snap(WAYPOINTS, speed=1.0)
    f = tmp_path / "cf.csv"
    assert write_crazyflie(tr, f) == 4
    back = read_crazyflie(f)
    np.testing.assert_allclose(back.coeffs, tr.coeffs, rtol=1e-8)
    rows = np.loadtxt(f, delimiter=",", skiprows=1, ndmin=2)
    pieces = [
        mem.Poly4D(row[0], *(mem.Poly4D.Poly(list(row[1 + 8 * a : 9 + 8 * a])) for a in range(4)))
        for row in rows
    ]
    blob = b"".join(p.pack() for p in pieces)
    assert len(blob) == 132 * len(pieces) <= 4096
    # what the Crazyflie stores: float32 values, 8 per axis then the duration
    t_total = 0.0
    for i, piece in enumerate(struct.iter_unpack("<33f", blob)):
        coef = np.array(piece[:32], dtype=np.float32).reshape(4, 8)
        dur = piece[32]
        tau = np.linspace(0, dur, 25)
        pos = np.stack(
            [np.polynomial.polynomial.polyval(tau, coef[a].astype(float)) for a in range(3)], axis=1
        )
        np.testing.assert_allclose(pos, tr(t_total + tau), atol=2e-4)
        assert dur == pytest.approx(tr.durations[i], rel=1e-6)
        t_total += tr.durations[i]


def test_too_many_pieces_are_refused(tmp_path):
    pts = np.column_stack([np.linspace(0, 5, 40), np.zeros(40), np.ones(40)])
    pts[::2, 1] = 0.1
    tr = constant_velocity(pts, 1.0)
    assert tr.num_segments > CRAZYFLIE_MAX_PIECES == 31
    with pytest.raises(ExportError, match="at most 31"):
        write_crazyflie(tr, tmp_path / "big.csv")
    assert not (tmp_path / "big.csv").exists()
