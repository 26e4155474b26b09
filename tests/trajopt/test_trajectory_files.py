"""Trajectory files as the lab's tools write them, read by ``read_trajectory`` and flown.

The fixtures are two real files re-typed here with their source named (MIT licence):
- ``FIGURE8``: Crazyswarm2's example ``crazyflie_examples/crazyflie_examples/data/figure8.csv``
  (IMRCLab/crazyswarm2 at f6154e2d), written by uav_trajectories: a lower-case ``duration``
  header and every line ending in a trailing comma, 10 pieces, lying at z = 0 (flown with
  ``relative=True``).
- ``TAKEOFF``: Crazyswarm's ``ros_ws/src/crazyswarm/scripts/takeoff.csv`` (same commit), as
  uav_trajectories' genTrajectory writes it: a ``Duration`` header, no trailing comma.
The other variants are made from them the way the tools make them: CRLF line ends, and
numpy.savetxt's ``# `` before the header (uav_trajectories' ``uav_trajectory.py``).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from quadlab.experiments.cli import main
from quadlab.trajopt.trajectory_files import read_trajectory

FIGURE8 = """\
duration,x^0,x^1,x^2,x^3,x^4,x^5,x^6,x^7,y^0,y^1,y^2,y^3,y^4,y^5,y^6,y^7,z^0,z^1,z^2,z^3,z^4,z^5,z^6,z^7,yaw^0,yaw^1,yaw^2,yaw^3,yaw^4,yaw^5,yaw^6,yaw^7,
1.050000,0.000000,-0.000000,0.000000,-0.000000,0.830443,-0.276140,-0.384219,0.180493,-0.000000,0.000000,-0.000000,0.000000,-1.356107,0.688430,0.587426,-0.329106,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,
0.710000,0.396058,0.918033,0.128965,-0.773546,0.339704,0.034310,-0.026417,-0.030049,-0.445604,-0.684403,0.888433,1.493630,-1.361618,-0.139316,0.158875,0.095799,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,
0.620000,0.922409,0.405715,-0.582968,-0.092188,-0.114670,0.101046,0.075834,-0.037926,-0.291165,0.967514,0.421451,-1.086348,0.545211,0.030109,-0.050046,-0.068177,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,
0.700000,0.923174,-0.431533,-0.682975,0.177173,0.319468,-0.043852,-0.111269,0.023166,0.289869,0.724722,-0.512011,-0.209623,-0.218710,0.108797,0.128756,-0.055461,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,
0.560000,0.405364,-0.834716,0.158939,0.288175,-0.373738,-0.054995,0.036090,0.078627,0.450742,-0.385534,-0.954089,0.128288,0.442620,0.055630,-0.060142,-0.076163,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,
0.560000,0.001062,-0.646270,-0.012560,-0.324065,0.125327,0.119738,0.034567,-0.063130,0.001593,-1.031457,0.015159,0.820816,-0.152665,-0.130729,-0.045679,0.080444,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,
0.700000,-0.402804,-0.820508,-0.132914,0.236278,0.235164,-0.053551,-0.088687,0.031253,-0.449354,-0.411507,0.902946,0.185335,-0.239125,-0.041696,0.016857,0.016709,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,
0.620000,-0.921641,-0.464596,0.661875,0.286582,-0.228921,-0.051987,0.004669,0.038463,-0.292459,0.777682,0.565788,-0.432472,-0.060568,-0.082048,-0.009439,0.041158,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,
0.710000,-0.923935,0.447832,0.627381,-0.259808,-0.042325,-0.032258,0.001420,0.005294,0.288570,0.873350,-0.515586,-0.730207,-0.026023,0.288755,0.215678,-0.148061,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,
1.053185,-0.398611,0.850510,-0.144007,-0.485368,-0.079781,0.176330,0.234482,-0.153567,0.447039,-0.532729,-0.855023,0.878509,0.775168,-0.391051,-0.713519,0.391628,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,
"""

TAKEOFF = """\
Duration,x^0,x^1,x^2,x^3,x^4,x^5,x^6,x^7,y^0,y^1,y^2,y^3,y^4,y^5,y^6,y^7,z^0,z^1,z^2,z^3,z^4,z^5,z^6,z^7,yaw^0,yaw^1,yaw^2,yaw^3,yaw^4,yaw^5,yaw^6,yaw^7
1.15839,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,1.06614,-1.57474,0.868105,-0.172428,0,0,0,0,0,0,0,0
1.13522,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0.25,0.399333,3.03717e-14,-0.0697493,0.0551273,-0.643041,0.742072,-0.234074,0,0,0,0,0,0,0,0
"""


def _figure8_pieces() -> np.ndarray:
    rows = [r.rstrip(",").split(",") for r in FIGURE8.splitlines()[1:]]
    return np.array(rows, dtype=float)


@pytest.mark.parametrize(
    "variant",
    ["as-is", "crlf", "savetxt-header", "upper-case", "blank-lines-and-comments"],
)
def test_every_variant_of_figure8_reads_as_its_pieces(variant, tmp_path):
    text = FIGURE8
    if variant == "crlf":
        text = text.replace("\n", "\r\n")
    elif variant == "savetxt-header":
        text = "# " + text
    elif variant == "upper-case":
        text = text.replace("duration", "Duration", 1).replace("yaw^", "YAW^")
    elif variant == "blank-lines-and-comments":
        text = "# made by uav_trajectories\n\n" + text.replace("\n", "\n\n")
    f = tmp_path / "figure8.csv"
    f.write_bytes(text.encode())
    tr = read_trajectory(f)
    rows = _figure8_pieces()
    assert tr.num_segments == 10 and tr.degree == 7
    np.testing.assert_allclose(tr.durations, rows[:, 0], rtol=0, atol=1e-12)
    assert tr.duration == pytest.approx(rows[:, 0].sum(), abs=1e-9)
    # each piece's coefficients, column for column (x^0..x^7 of piece 2, say)
    np.testing.assert_allclose(tr.coeffs[1, :, 0], rows[1, 1:9], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr.coeffs[4, :, 1], rows[4, 9:17], rtol=0, atol=1e-12)
    # the figure 8 is flat and starts and ends at the origin
    np.testing.assert_allclose(tr.evaluate(0.0)[:3], 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.evaluate(tr.duration)[:3], 0.0, atol=2e-6)
    assert np.abs(tr.evaluate(np.linspace(0, tr.duration, 200))[:, 2]).max() == 0.0


def test_the_takeoff_file_with_its_duration_header_reads(tmp_path):
    f = tmp_path / "takeoff.csv"
    f.write_text(TAKEOFF)
    tr = read_trajectory(f)
    assert tr.num_segments == 2
    assert tr.duration == pytest.approx(1.15839 + 1.13522, abs=1e-9)
    # it climbs from the ground to 0.5 m (z^0 of the second piece is 0.25 m)
    assert tr.evaluate(0.0)[2] == 0.0
    assert tr.evaluate(tr.duration)[2] == pytest.approx(0.5, abs=1e-5)


def test_figure8_flies_onboard_relative_to_the_start(firmware, tmp_path, capsys):
    """The issue's command with --relative: the pieces begin where the vehicle waits (here
    --start, 2 m up in the middle of the empty room), are uploaded as they are (10 pieces)
    and tracked by Mellinger; the flight completes within 0.1 m of the moved pieces' end."""
    f = tmp_path / "figure8.csv"
    f.write_text(FIGURE8)
    args = ["fly", "empty_room", "--trajectory", str(f), "--loop", "onboard", "--relative"]
    assert main([*args, "--start", "2.5", "2.5", "1.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "completed" and out["uploaded_pieces"] == 10
    assert out["relative"] and out["max_tracking_error"] < 0.1
    assert out["flight_time"] == pytest.approx(_figure8_pieces()[:, 0].sum(), abs=1.0)


def test_certify_takes_relative_files_too(tmp_path, capsys):
    """certify --relative flies the moved pieces (figure8 from 1.5 m up in the empty room:
    every flight of the report controller's set stays in the room and settles at the end);
    without --relative the same file lies at z = 0, on the floor, and is not flight-ready."""
    f = tmp_path / "figure8.csv"
    f.write_text(FIGURE8)
    (tmp_path / "set.json").write_text(json.dumps({"setups": ["report"], "samples": 0}))
    args = [
        "certify",
        "empty_room",
        "--trajectory",
        str(f),
        "--scenarios",
        str(tmp_path / "set.json"),
    ]
    assert main([*args, "--relative", "--start", "2.5", "2.5", "1.5", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["flight_ready"] and all(r["inside_room"] for r in doc["rows"])
    assert main([*args, "--json"]) == 1
    assert not json.loads(capsys.readouterr().out)["flight_ready"]
