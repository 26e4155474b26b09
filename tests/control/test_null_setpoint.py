"""The firmware's null setpoint in the air: found in the logs (synthetic streams and the
shared NanoBench flights), and replayed through the firmware's own controller.

Data: NanoBench (Ullah and Baca, arXiv 2603.09908, 2026; BSD 3-Clause), read from
../shared/flight-logs (skipped when absent; its licence stays there)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from quadlab.control.flightlogs import read_log
from quadlab.control.flightlogs.null_setpoint import PID_THRUST_MIN, null_setpoints
from quadlab.control.flightlogs.record import Phase

NB = "nanobench/"
RATE = 100.0


def _stream(n: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """(t (n,), setpoints (n, 3)): a 1 m circle at 1 m height, 100 Hz."""
    t = np.arange(n) / RATE
    a = 0.5 * t
    return t, np.column_stack([np.cos(a), np.sin(a), np.ones(n)])


AIR = (Phase("airborne", 0.5, 3.5),)


def _same(spans, want, tol: float = 1e-9) -> bool:
    """Whether the (start, end) spans match ``want`` to ``tol`` s."""
    a, b = np.asarray(spans, dtype=float), np.asarray(want, dtype=float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= tol))


def test_a_zero_setpoint_or_one_blended_with_zero_is_found_in_the_air():
    t, sp = _stream()
    sp[200] = 0.0  # the null itself, as a log that does not resample shows it
    sp[300] = 0.4 * sp[299]  # a resampled row between the last setpoint and the null
    sp[10] = 0.0  # before the airborne phase: not counted
    spans = null_setpoints(t, sp, AIR)
    assert _same(spans, [(t[200], t[201]), (t[300], t[301])]), spans


def test_steps_and_ordinary_rows_are_not_null_setpoints():
    t, sp = _stream()
    sp[150:] += [0.3, -0.2, -0.4]  # a go-to: a step that stays
    sp[250] = 0.5 * (sp[249] + sp[251])  # a row between its neighbours
    assert null_setpoints(t, sp, AIR) == ()
    assert null_setpoints(t, sp, ()) == ()


def test_the_pid_command_below_its_floor_is_a_zero_thrust_tick():
    t, sp = _stream()
    cmd = np.full(len(t), 58000.0)
    cmd[220:222] = [24000.0, PID_THRUST_MIN - 500.0]
    # the fall to 24000 is the reset's (RESET_DROP), the sample below the floor the zero tick
    assert _same(null_setpoints(t, sp, AIR, cmd, "pid"), [(t[220], t[222])])
    # another controller leaves the PID's log variables alone: not read
    assert null_setpoints(t, sp, AIR, cmd, "mellinger") == ()
    assert null_setpoints(t, sp, AIR, np.zeros(len(t)), "pid") == ()


SHARED = {
    "pid_B9_trefoil_slow_rep1": [(17.76, 17.78)],
    "B3_figure8_medium_rep1": [(18.78, 18.79)],
    "B2_circle_medium_rep1": [(20.77, 20.79)],  # the command's drop, then below its floor
    "B5_helix_medium_rep1": [(35.80, 35.81)],  # only the command's reset: 52056 -> 36374
    "B2_circle_fast_rep1": [(20.73, 20.74), (23.25, 23.45)],
    "B8_star_slow_rep1": [],
    "pid_B9_trefoil_slow_rep2": [],
    "mellinger_B9_trefoil_fast_rep2": [],
}
"""Spans (s from the log's first row) found in shared flights, read off the logs: at the
end of the pattern the setpoint row blends towards zero or the PID's command drops below
its 20000 floor, or restarts near its 36000 thrust base in one sample (its integrators
reset)."""


@pytest.mark.parametrize("name", sorted(SHARED))
def test_the_shared_flights_show_where_the_firmware_got_its_null_setpoint(flight_log, name):
    rec = read_log(flight_log(f"{NB}{name}.csv.gz"))
    got = [(a - rec.t[0], b - rec.t[0]) for a, b in rec.null_setpoints]
    assert _same(np.reshape(got, (-1, 2)), np.reshape(SHARED[name], (-1, 2)), 0.002), got
    air = rec.phase("airborne")
    assert all(air.start <= a < b <= air.end + 0.25 for a, b in rec.null_setpoints)
    assert rec.summary()["null_setpoints"] == [
        {"start_s": a, "end_s": b} for a, b in rec.null_setpoints
    ]


def test_the_pid_command_restarting_at_its_thrust_base_is_a_reset():
    """A one-sample fall of the PID's command from its hover to near its 36000 thrust base
    is a reset (a null setpoint too short to show); the same fall with the height setpoint
    stepping down 0.2 m (the proportional terms) is not, nor is a fall that stays above
    RESET_LEVEL."""
    t, sp = _stream()
    cmd = np.full(len(t), 52000.0)
    cmd[220:] = 36400.0
    assert _same(null_setpoints(t, sp, AIR, cmd, "pid"), [(t[220], t[221])])
    stepped = sp.copy()
    stepped[220:, 2] -= 0.2
    assert null_setpoints(t, stepped, AIR, cmd, "pid") == ()
    cmd[220:] = 43000.0
    assert null_setpoints(t, sp, AIR, cmd, "pid") == ()


def test_a_reset_alone_replays_the_drop_of_the_helix(firmware, flight_log, calibrated):
    """B5_helix_medium_rep1 (training side) shows its hand-back only by its PID's command
    restarting at the thrust base (35.80 s): replayed with the null setpoint there, the
    drone sinks as the real one did. Measured with the split's thrust curve and the
    estimate error: 0.047 m with it, 0.101 m without; bounds 0.065 m and 0.085 m."""
    from quadlab.control.replay import replay

    rec = read_log(flight_log(NB + "B5_helix_medium_rep1.csv.gz"))
    with_null = replay(rec, vehicle=calibrated, estimate_error=True)
    without = replay(
        dataclasses.replace(rec, null_setpoints=()), vehicle=calibrated, estimate_error=True
    )
    a, b = with_null.metrics["position_rmse_m"], without.metrics["position_rmse_m"]
    assert a <= 0.065 and b >= 0.085, (a, b)


def test_a_replay_gives_the_controller_the_null_setpoint_and_drops_as_the_real_drone(
    firmware, flight_log, calibrated
):
    """The held-out B3_figure8_medium_rep1, replayed with the thrust fitted on the
    official split's training flights: its PID loses its integrators at the null setpoint
    (18.78 s) and the drone sinks 0.5 m below its setpoint within a second, the real one
    as the simulated one. Measured: z RMSE 0.047 m with the null setpoint, 0.115 m
    streaming the logged row instead (max 0.20 against 0.58 m); bounds 0.065 m and 0.09
    m, and both sink 0.3 m or more by 19.8 s."""
    from quadlab.control.replay import replay

    vehicle = calibrated
    rec = read_log(flight_log(NB + "B3_figure8_medium_rep1.csv.gz"))
    with_null = replay(rec, vehicle=vehicle)
    without = replay(dataclasses.replace(rec, null_setpoints=()), vehicle=vehicle)
    z_with = with_null.metrics["position_rmse_axis_m"][2]
    z_without = without.metrics["position_rmse_axis_m"][2]
    assert z_with <= 0.065 and z_without >= 0.09, (z_with, z_without)
    t_null = rec.null_setpoints[0][0]
    before = rec.position[np.searchsorted(rec.t, t_null), 2]
    k_real = np.searchsorted(rec.t, t_null + 1.0)
    k_sim = np.searchsorted(with_null.t, t_null + 1.0)
    assert before - rec.position[k_real, 2] >= 0.3
    assert before - with_null.states[k_sim, 2] >= 0.3
