"""The firmware loops' tick compiled (numba, cached): the state and setpoints written into
the firmware's own structs, its controller and power distribution called by address, the
motor stage and quadlab's plant, with no Python between ticks.

The firmware's code stays the firmware's: ``control.firmware`` (the one adapter of
cffirmware) hands this module the addresses of the bindings' C functions and structs and
numpy views of the structs' memory, and checks the layout below against the bindings'
own accessors when it builds a controller. This module imports no firmware; it only
computes (the loop itself: ``control.loops``).

Struct layouts (float32 or int32 words, int16 halves; ``stabilizer_types.h``, firmware
2a18fc2): ``STATE_*``, ``SETPOINT_*``, ``MODE_*``, ``CONTROL_*``, ``GYRO``.

Handles ``h`` (int64, (9,)): the controller's C function, its struct (0: the controller
keeps its state in globals and takes none: PID, Brescianini), whether it takes one, the
control, setpoint, sensor and state structs, ``powerDistribution`` and its output.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core.extending import intrinsic, register_jitable
from quadlab.control import _kernels as K
from quadlab.control import battery_compensation as bc
from quadlab.control import firmware
from quadlab.control.firmware import PWM_MAX, ROTOR_MOTORS, THRUST_MAX_PER_MOTOR
from quadlab.maps._kernel_cache import refresh_cache

# the loops inline the plant, the motor stage and the adapter's constants: a change there
# recompiles them
refresh_cache(__file__, [K.__file__, bc.__file__, firmware.__file__])

# -- layouts (word indices) ----------------------------------------------------------------
STATE_RPY = 1
"""state_t: attitude roll, pitch, yaw (deg) at 1..3, after its timestamp."""
STATE_QUAT = 4
"""state_t: attitudeQuaternion x, y, z, w at 4..7 (no timestamp)."""
STATE_POS = 9
"""state_t: position x, y, z at 9..11 (timestamp at 8)."""
STATE_VEL = 13
"""state_t: velocity x, y, z at 13..15."""
STATE_WORDS = 20
GYRO = 3
"""sensorData_t: gyro x, y, z (deg/s) at 3..5 (after acc)."""
SENSOR_WORDS = 6
SETPOINT_RPY = 2
SETPOINT_RATE = 6
SETPOINT_THRUST = 13
SETPOINT_POS = 15
SETPOINT_VEL = 19
SETPOINT_ACC = 23
SETPOINT_JERK = 27
SETPOINT_MODE = 31
"""setpoint_t: attitude roll, pitch, yaw (deg) at 2..4, attitudeRate at 6..8, thrust at 13,
position, velocity, acceleration, jerk x, y, z at 15, 19, 23, 27 (each after a timestamp),
mode x, y, z, roll, pitch, yaw, quat (int32) at 31..37."""
SETPOINT_WORDS = 38
CONTROL_LEGACY_THRUST = 2
"""control_t: legacy roll, pitch, yaw as int16 halves 0..2 and thrust (float) at word 2;
force-torque thrustSi and torques (float) at words 0..3; controlMode (int32) at word 4."""
CONTROL_MODE = 4
CONTROL_WORDS = 5
MODE_DISABLE, MODE_ABS = 0, 1
"""stab_mode_t's modeDisable and modeAbs."""
CONTROL_MODE_FORCE_TORQUE = 1
"""control_mode_t's controlModeForceTorque."""
THRUST_PER_COUNT = THRUST_MAX_PER_MOTOR / PWM_MAX
"""N per power-distribution count."""
HANDLES = 9
"""Length of the handle vector."""

for _f in (bc._cbrt, bc._voltage, bc._cap4, bc._duty4, bc.full_speed):
    register_jitable(_f)
_motor_stage = njit(cache=True)(bc.motor_stage)


# -- calls by address ------------------------------------------------------------------------
def _caller(pointers: int, tick: bool):
    """The code of a call fn(``pointers`` pointers[, a uint32 tick]) to the C function at
    the address fn (every argument an int64: the addresses, then the tick)."""

    def codegen(context, builder, signature, args):
        p8, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [p8] * pointers + ([i32] if tick else []))
        values = [builder.inttoptr(a, p8) for a in args[1 : 1 + pointers]]
        if tick:
            values.append(builder.trunc(args[1 + pointers], i32))
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), values)
        return context.get_dummy_value()

    return codegen


@intrinsic
def _call_self(typingctx, fn, me, control, setpoint, sensors, state, tick):
    """fn(me, control, setpoint, sensors, state, (uint32) tick): Mellinger's and Lee's."""
    return types.void(fn, me, control, setpoint, sensors, state, tick), _caller(5, True)


@intrinsic
def _call_globals(typingctx, fn, control, setpoint, sensors, state, tick):
    """fn(control, setpoint, sensors, state, (uint32) tick): PID's and Brescianini's."""
    return types.void(fn, control, setpoint, sensors, state, tick), _caller(4, True)


@intrinsic
def _call_two(typingctx, fn, a, b):
    """fn(a, b): ``powerDistribution(control, motorThrustUncapped)``."""
    return types.void(fn, a, b), _caller(2, False)


# -- writers and the controller's step -------------------------------------------------------
@njit(cache=True)
def write_state(state, gyro, s):
    """The state estimate the firmware sees, from a quadlab state s (17,) (x, v, q [i, j, k,
    w], body rates): position, velocity, quaternion, roll / pitch / yaw in degrees with the
    legacy inverted pitch, gyro in deg/s."""
    for i in range(3):
        state[STATE_POS + i] = s[i]
        state[STATE_VEL + i] = s[3 + i]
    for i in range(4):
        state[STATE_QUAT + i] = s[6 + i]
    qx, qy, qz, qw = s[6], s[7], s[8], s[9]
    roll = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (qw * qy - qz * qx))))
    yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    state[STATE_RPY] = math.degrees(roll)
    state[STATE_RPY + 1] = -math.degrees(pitch)
    state[STATE_RPY + 2] = math.degrees(yaw)
    for i in range(3):
        gyro[GYRO + i] = math.degrees(s[10 + i])


TRAJ_EVAL_WORDS = 16
"""struct traj_eval (``pptraj.h``): pos, vel, acc, jerk, omega (3 floats each), yaw."""


@njit(cache=True)
def write_full_state(sp, mode, ev):
    """A full-state setpoint as the high-level commander writes it from ev (16,), a
    ``traj_eval``'s words: position, velocity, acceleration, jerk (3 each, SI), body rates
    (3,) rad/s, yaw (rad)."""
    for i in range(3):
        sp[SETPOINT_POS + i] = ev[i]
        sp[SETPOINT_VEL + i] = ev[3 + i]
        sp[SETPOINT_ACC + i] = ev[6 + i]
        sp[SETPOINT_JERK + i] = ev[9 + i]
        sp[SETPOINT_RATE + i] = math.degrees(ev[12 + i])
    sp[SETPOINT_RPY + 2] = math.degrees(ev[15])
    for i in range(3):
        mode[SETPOINT_MODE + i] = MODE_ABS
    mode[SETPOINT_MODE + 3] = MODE_DISABLE
    mode[SETPOINT_MODE + 4] = MODE_DISABLE
    mode[SETPOINT_MODE + 5] = MODE_ABS
    mode[SETPOINT_MODE + 6] = MODE_DISABLE


@njit(cache=True)
def write_attitude(sp, mode, thrust, rotation, rates, max_thrust):
    """An attitude setpoint as an offboard controller sends it: collective thrust (N, as a
    share of ``max_thrust`` N in counts), rotation (3, 3) body to world (roll, pitch, yaw
    ZYX, pitch inverted), body rates (3,) rad/s as feedforward."""
    r = rotation
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    roll = math.atan2(r[2, 1], r[2, 2])
    yaw = math.atan2(r[1, 0], r[0, 0])
    sp[SETPOINT_THRUST] = max(0.0, min(thrust / max_thrust, 1.0)) * PWM_MAX
    sp[SETPOINT_RPY] = math.degrees(roll)
    sp[SETPOINT_RPY + 1] = -math.degrees(pitch)
    sp[SETPOINT_RPY + 2] = math.degrees(yaw)
    for i in range(3):
        sp[SETPOINT_RATE + i] = math.degrees(rates[i])
        mode[SETPOINT_MODE + i] = MODE_DISABLE
        mode[SETPOINT_MODE + 3 + i] = MODE_ABS
    mode[SETPOINT_MODE + 6] = MODE_DISABLE


@njit(cache=True)
def controller_step(h, control, control32, motors, tick, last):
    """Run the controller at firmware tick ``tick`` and the power distribution; ``last``
    (4,) becomes its uncapped commands, N per motor in quadlab's rotor order. Returns False
    (``last`` kept) when the controller's output is not finite."""
    if h[2]:
        _call_self(h[0], h[1], h[3], h[4], h[5], h[6], tick)
    else:
        _call_globals(h[0], h[3], h[4], h[5], h[6], tick)
    if control32[CONTROL_MODE] == CONTROL_MODE_FORCE_TORQUE:
        for i in range(4):
            if not math.isfinite(control[i]):
                return False
    elif not math.isfinite(control[CONTROL_LEGACY_THRUST]):
        return False
    _call_two(h[7], h[3], h[8])
    for i in range(4):
        last[i] = motors[ROTOR_MOTORS[i]] * THRUST_PER_COUNT
    return True


# -- the loop ---------------------------------------------------------------------------------
@njit(cache=True)
def control_tick(
    k, states, thrusts, refs, noise, winds, p, dt, vmax, meas_delay,
    h, st, sensors, sp, sp32, control, control32, motors, every_tick,
    stage_vbat, stage_cubic, stage_freewheel, stage_full, stage_exact, carry,
    offboard, cvec, send_every, delay, drops, drop_rate, max_thrust, queue,
    hl_every, hl_evals, hl_valid,
):  # fmt: skip
    """Tick k of a firmware loop up to the plant (``loops._fly_firmware``): the measured
    state (``states`` up to k), the high-level commander's setpoint every ``hl_every`` ticks
    (onboard: ``hl_evals`` (m, 16) the planner's ``traj_eval`` words at those ticks, kept
    where ``hl_valid`` is False), the offboard link (a ground controller's attitude setpoint
    every ``send_every`` ticks, arriving ``delay`` ticks later unless its ``drops`` draw is
    below ``drop_rate``), the controller on its computing ticks (every tick if
    ``every_tick``, else the even ones) and the motor stage: ``thrusts[k]``, N per rotor.

    ``carry`` (10,) holds from tick to tick the last motor commands (0..3), the last
    thrusts (4..7), the non-finite outputs (8) and the dropped packets (9); ``queue``
    (``empty_queue``) the packets on their way: arrival tick, u1 (N), rotation (9), rates
    (3), with ``queue[-1, :2]`` its head and tail. (refs, noise, winds, p, dt, vmax: as
    ``fly_ticks``.)"""
    computes = every_tick or k % 2 == 0
    sends = offboard and k % send_every == 0
    if not offboard and k % hl_every == 0 and hl_valid[k // hl_every]:
        write_full_state(sp, sp32, hl_evals[k // hl_every])
    meas = states[k]
    if computes or sends:
        meas = K.measured(states, k, meas_delay, noise[k])
    if sends:
        u1, rd, wd = K.se3_outer(meas, refs[k], cvec)
        if k == 0:  # the link streamed before take-off: the first one is in place
            write_attitude(sp, sp32, u1, rd, wd, max_thrust)
        elif drops[k // send_every] >= drop_rate:
            tail = int(queue[-1, 1])
            queue[tail, 0] = k + delay
            queue[tail, 1] = u1
            queue[tail, 2:11] = rd.ravel()
            queue[tail, 11:14] = wd
            queue[-1, 1] = tail + 1
        else:
            carry[9] += 1
    if offboard:
        head = int(queue[-1, 0])
        while head < queue[-1, 1] and queue[head, 0] <= k:
            rot = queue[head, 2:11].copy().reshape(3, 3)
            write_attitude(sp, sp32, queue[head, 1], rot, queue[head, 11:14], max_thrust)
            head += 1
        queue[-1, 0] = head
    if computes:
        write_state(st, sensors, meas)
        last = carry[0:4]
        if not controller_step(h, control, control32, motors, k, last):
            carry[8] += 1
        _motor_stage(
            last, stage_vbat, stage_cubic, stage_freewheel, stage_full, stage_exact, carry[4:8]
        )
    thrusts[k] = carry[4:8]


@njit(cache=True)
def fly_ticks(
    states, thrusts, refs, noise, winds, p, dt, vmax, meas_delay,
    h, st, sensors, sp, sp32, control, control32, motors, every_tick,
    stage_vbat, stage_cubic, stage_freewheel, stage_full, stage_exact, carry,
    offboard, cvec, send_every, delay, drops, drop_rate, max_thrust, queue,
    hl_every, hl_evals, hl_valid,
):  # fmt: skip
    """Every tick of a firmware loop with quadlab's plant: ``control_tick``, then one
    RK4 step of dt (s) with the wind ``winds[k]`` (m/s) on the plant vector ``p``;
    ``states`` (n + 1, 17) and ``thrusts`` (n, 4) fill in place, the measured state taking
    ``noise`` (n, 13) and ``meas_delay`` ticks of latency; ``refs`` (n + 1, 17) are the
    reference rows the offboard controller tracks. Returns the ticks done: n, or the tick
    after one whose state diverged (not finite, upside down or faster than ``vmax`` m/s)."""
    n = thrusts.shape[0]
    for k in range(n):
        control_tick(
            k, states, thrusts, refs, noise, winds, p, dt, vmax, meas_delay,
            h, st, sensors, sp, sp32, control, control32, motors, every_tick,
            stage_vbat, stage_cubic, stage_freewheel, stage_full, stage_exact, carry,
            offboard, cvec, send_every, delay, drops, drop_rate, max_thrust, queue,
            hl_every, hl_evals, hl_valid,
        )  # fmt: skip
        s, code = K.plant_step(states[k], thrusts[k], p, winds[k], dt, 1, vmax)
        states[k + 1] = s
        if code == K.STATUS_DIVERGED:
            return k + 1
    return n


@njit(cache=True)
def replay_ticks(
    states, thrusts, sp, ff, new, null, yaw, vbat, err, first_tick, p, dt, vmax,
    h, st, sensors, setpoint, sp32, control, control32, motors, every_tick,
    cubic, freewheel, rotor_max, gain, last,
):  # fmt: skip
    """A logged flight replayed (``control.replay``): tick k streams the position setpoint
    ``sp[k]`` (n, 3) m with the feed-forward ``ff[k]`` (n, 6: velocity m/s, acceleration
    m/s^2; the take-off's, else zero) and ``yaw`` (rad) where ``new[k]`` (and on the first
    tick after a null one), or the firmware's null setpoint (every word zero) where
    ``null[k]``, runs the controller (firmware tick ``first_tick + k``) on the state
    ``states[k]`` plus the logged estimate error ``err[k]`` (13,) on its computing ticks and
    on the first, and turns its commands into thrust on the logged battery ``vbat[k]`` V
    through the drone's ``cubic`` (c0..c3, N in motor volts) and freewheel drop
    ``freewheel`` (V; ``battery_compensation.motor_stage``); ``rotor_max`` > 0 (N per
    motor) caps the duty where the firmware's own drone reaches its rotors' full speed
    (``battery_compensation.full_speed``), 0 at full duty; motor i then makes ``gain[i]``
    (4,) times that (the flight's motor trim, ``flightlogs.trim.motor_trim``: its speed,
    so its thrust and its drag torque). One RK4 step of dt (s) on the plant vector ``p``
    follows. ``states`` (n, 17) and ``thrusts`` (n, 4, what the motors make) fill in
    place; ``last`` (4,) carries the controller's last commands.

    Returns (the samples done, whether it diverged): (n, False), or (the sample after the
    one that diverged: faster than ``vmax`` m/s, upside down or not finite, True)."""
    n = states.shape[0]
    ev = np.zeros(TRAJ_EVAL_WORDS)
    ev[15] = yaw
    f = np.zeros(4)
    wind = np.zeros(3)
    resume = False
    for k in range(n - 1):
        if null[k]:
            setpoint[:] = 0.0
            resume = True
        elif new[k] or resume:
            ev[0], ev[1], ev[2] = sp[k, 0], sp[k, 1], sp[k, 2]
            for i in range(6):
                ev[3 + i] = ff[k, i]
            write_full_state(setpoint, sp32, ev)
            resume = False
        tick = first_tick + k
        if k == 0 or every_tick or tick % 2 == 0:
            write_state(st, sensors, K.measured(states, k, 0, err[k]))
            controller_step(h, control, control32, motors, tick, last)
            full = bc.full_speed(rotor_max, vbat[k])[1] if rotor_max > 0.0 else 1.0
            _motor_stage(last, vbat[k], cubic, freewheel, full, 0.0, f)
            for i in range(4):
                f[i] *= gain[i]
        thrusts[k] = f
        s, code = K.plant_step(states[k], f, p, wind, dt, 1, vmax)
        states[k + 1] = s
        if code == K.STATUS_DIVERGED:
            return k + 2, True
    return n, False


def empty_queue(ticks: int, send_every: int) -> np.ndarray:
    """The packet queue ``fly_ticks`` fills for a flight of ``ticks`` ticks."""
    return np.zeros((ticks // max(send_every, 1) + 2, 14))
