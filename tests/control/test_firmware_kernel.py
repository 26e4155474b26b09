"""The compiled firmware tick (``control._firmware_kernel``) against the firmware's bindings
called the slow way, through SWIG's accessors (``firmware.AccessorController``): the same controller outputs on random
states and setpoints, the same flights, and a clear error where the bindings' structs are
not laid out as the kernel expects."""

from __future__ import annotations

import numpy as np
import pytest
from quadlab.control import CRAZYFLIE, ControlError, Disturbances
from quadlab.control import _firmware_kernel as FK
from quadlab.control import _kernels as K
from quadlab.control.firmware import (
    FIRMWARE_CONTROLLERS,
    AccessorController,
    FirmwareController,
)
from quadlab.control.flight_setup import FlightSetup
from quadlab.control.loops import fly
from quadlab.control.scenarios import Link
from quadlab.control.simulator import RUNAWAY_SPEED
from quadlab.control.state import State
from quadlab.trajopt import min_snap


def _rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (np.cos, np.sin))
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@pytest.mark.parametrize("name", FIRMWARE_CONTROLLERS)
def test_the_compiled_tick_gives_what_the_bindings_give_called_through_swig(firmware, name):
    """60 ticks of random states (within 0.3 m and 0.3 rad of a hover) and setpoints, full
    state on two ticks in four and attitude on the others, through the compiled tick and
    then (the controller made afresh: PID and Brescianini keep their state in globals)
    through SWIG: every motor command the same to 1e-12 N (both cast the same doubles to
    the same float32 fields)."""
    rng = np.random.default_rng(7)
    ticks = []
    for tick in range(60):
        s = State.hover(rng.normal(0, 0.3, 3) + np.array([0, 0, 1.0]), CRAZYFLIE.hover_rotor_speed)
        s = s.pack()
        q = rng.normal(0, 0.15, 4) + np.array([0, 0, 0, 1.0])
        s[6:10] = q / np.linalg.norm(q)
        s[3:6], s[10:13] = rng.normal(0, 0.5, 3), rng.normal(0, 1.0, 3)
        ev = rng.normal(0, 0.5, 16)
        ev[2] += 1.0
        att = (0.3 + 0.1 * rng.random(), _rotation(*rng.normal(0, 0.2, 3)), rng.normal(0, 0.5, 3))
        ticks.append((s, ev if tick % 4 < 2 else None, att))

    def run(controller) -> list[np.ndarray]:  # made afresh each: PID keeps globals
        out = []
        for tick, (s, ev, att) in enumerate(ticks):
            controller.set_state(s)
            if ev is not None:
                controller.set_full_state(ev[0:3], ev[3:6], ev[6:9], ev[9:12], ev[15], ev[12:15])
            else:
                controller.set_attitude(*att)
            out.append(controller.step(tick))
        return out

    ours = run(FirmwareController(name, CRAZYFLIE))
    theirs = run(AccessorController(name, CRAZYFLIE))
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12)
    assert np.ptp(np.array(ours)) > 0.01  # the commands moved


def test_a_flight_with_another_plant_steps_the_same_compiled_control(firmware):
    """The onboard Mellinger loop and the offboard one (20 ms link, 10 % drops, gusts)
    flown with quadlab's compiled plant and with the same plant stepped from Python
    (``plant=``: the path RotorPy's dynamics take): the same states to 1e-12."""

    class Stepped:
        def __init__(self) -> None:
            self.p = CRAZYFLIE.vector(np.ones(4))

        def step(self, s, thrusts, wind, dt):
            s, code = K.plant_step(s, thrusts, self.p, wind, dt, 1, RUNAWAY_SPEED)
            return s, code == K.STATUS_DIVERGED

    tr = min_snap(np.array([[0.0, 0.0, 1.0], [1.0, 0.5, 1.2], [2.0, 0.0, 1.0]]), speed=1.0)
    for setup, dist in (
        (FlightSetup("onboard", "mellinger"), Disturbances()),
        (
            FlightSetup.parse("offboard:report", Link(latency=0.02, drop_rate=0.1)),
            Disturbances(gust_std=0.3, seed=4),
        ),
    ):
        a = fly(tr, None, setup, disturbances=dist, settle_time=1.0)
        b = fly(tr, None, setup, disturbances=dist, settle_time=1.0, plant=Stepped())
        assert a.states.shape == b.states.shape
        np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-12)
        assert a.info.get("dropped_packets") == b.info.get("dropped_packets")
    assert a.info["dropped_packets"] > 0  # the drops were exercised


@pytest.mark.parametrize("name", FIRMWARE_CONTROLLERS)
def test_every_flight_of_a_controller_starts_as_the_first_in_a_process(firmware, name):
    """Two flights of one controller in one process fly the same, to the last bit: PID's
    globals, which its init does not reset (its attitude loop's init returns once done),
    used to carry the first flight's integrators and filters into the second (3.6 cm apart
    on a line), until the idle tick of ``FirmwareController`` made the firmware reset them
    on the first real tick, as it does at take-off."""
    tr = min_snap(np.array([[0.0, 0.0, 1.0], [1.5, 0.5, 1.3], [3.0, 0.0, 1.0]]), speed=1.5)
    a, b = (fly(tr, None, FlightSetup("onboard", name), settle_time=0.5) for _ in range(2))
    np.testing.assert_array_equal(a.states, b.states)


def test_bindings_of_another_layout_are_refused_by_name(firmware, monkeypatch):
    """Where a field is not where the kernel expects it, building a controller fails and
    names the field, instead of driving the firmware with misplaced values."""
    monkeypatch.setattr(FK, "STATE_POS", FK.STATE_POS + 1)
    with pytest.raises(ControlError, match=r"state\.position\.x is not where"):
        FirmwareController("mellinger", CRAZYFLIE)
