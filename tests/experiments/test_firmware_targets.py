"""The lab's question, will the drone fly it: the trajectory of ``quadlab trajectory MAP
--kind min-snap --optimize-time --crazyflie cf.csv`` (flight-ready) on a lab leg and the
over-and-under course fits the Crazyflie, and that file, as uploaded, is flown keeping 0.25 m inside the room
by the firmware's onboard Mellinger and Lee controllers (in quadlab's dynamics and, on one
leg, in RotorPy's under the same firmware code, agreeing), by the report's controller
offboard at 100 Hz through 15 ms of latency, and in the direct loop. test_over_under's
trajectory (75 pieces once, too long for the memory) now has one piece per corridor box,
at most 31."""

from __future__ import annotations

import pytest
from quadlab.experiments.scripts.firmware_report import report_map

MAPS = ["maze_2022_1", "maze_2022_3", "test_over_under"]
"""maze_2022_2's trajectory ends 1.2 cm above its goal, which lacks the room for the
report controller's hover (tests/experiments/test_flight_ready.py); test_maze's is certified in the lab's loops by test_cli_trajectory's
lab_maze_1 case's chain and by tests/experiments/test_flight_ready.py in the direct loop.
maze_2022_3 is flight-ready across the lab's loops (the default set since RotorPy's
SE3Control left it; 3.06 s, 19 pieces, every loop here keeping 0.286 m or more)."""


@pytest.mark.slow
@pytest.mark.parametrize("name", MAPS)
def test_the_lab_command_gives_a_file_every_loop_flies(firmware, shared_map, name):
    row = report_map(str(shared_map(f"{name}.json")), rotorpy=name == "maze_2022_1")
    assert "error" not in row, row
    # the default set: the lab's loops
    assert set(row["trackable_by"]) == {"report", "onboard:mellinger", "offboard:report"}
    cf = row["crazyflie"]
    assert cf["pieces"] <= 31 and cf["bytes"] <= 4096 and cf["keeps_margin"]
    assert cf["max_fit_error"] <= 0.01
    if name == "test_over_under":  # 75 pieces once; one per corridor box now, <= 31
        assert not cf["refit"]
    assert row["peak_thrust_ratio"] <= 0.8 + 1e-9  # of the firmware's 16.0 m/s^2
    expected = {"onboard:mellinger", "onboard:lee", "offboard:report", "direct:report"}
    if name == "maze_2022_1":
        expected |= {"onboard:mellinger (RotorPy)", "onboard:lee (RotorPy)"}
    assert set(row["flights"]) == expected
    for loop, f in row["flights"].items():
        assert f["status"] == "completed", loop
        assert f["min_clearance"] >= 0.25, (loop, f["min_clearance"])
        assert f["inside_room"], loop
        if "RotorPy" in loop:
            assert f["max_distance_to_quadlab"] < 1e-4, loop
    assert row["keeps_margin_everywhere"]
