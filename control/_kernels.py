"""Compiled (numba, cached) rigid-body dynamics, RK4, the SE(3) controller, allocation and
the simulation loop. Python-facing wrappers live in dynamics.py, controller.py and
simulator.py; this module only computes.

State vector s (17,): position x (0:3), velocity v (3:6), unit quaternion q = [i, j, k, w]
(6:10, scalar last), body angular velocity w (10:13), rotor speeds (13:17).
Vehicle vector p (35,): see VehicleParams.vector: mass 0, g 1, inertia 2:5, k_thrust 5,
k_moment 6, motor time constant 7, rotor speed min 8 / max 9, body drag 10:13, rotor drag
k_d 13, k_z 14, rotor positions 15:27 (4 x 3), rotor directions 27:31, thrust scale 31:35.
Controller vector c: kp 0:3, kd 3:6, kR 6:9, kw 9:12, angular-rate feedforward flag 12,
allocation 13 (0 priority, 1 direct), then the controller's (nominal) vehicle vector 14:49.
Reference row r (17,): position 0:3, velocity 3:6, acceleration 6:9, jerk 9:12, snap 12:15,
yaw 15, yaw rate 16.
"""

from __future__ import annotations

import numpy as np
from numba import njit

NP = 35  # vehicle vector length
STATUS_COMPLETED, STATUS_DIVERGED = 0, 1


@njit(cache=True, inline="always")
def quat_to_rot(q):
    """Rotation matrix of the unit quaternion q = [x, y, z, w]."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    r = np.empty((3, 3))
    r[0, 0] = 1 - 2 * (y * y + z * z)
    r[0, 1] = 2 * (x * y - z * w)
    r[0, 2] = 2 * (x * z + y * w)
    r[1, 0] = 2 * (x * y + z * w)
    r[1, 1] = 1 - 2 * (x * x + z * z)
    r[1, 2] = 2 * (y * z - x * w)
    r[2, 0] = 2 * (x * z - y * w)
    r[2, 1] = 2 * (y * z + x * w)
    r[2, 2] = 1 - 2 * (x * x + y * y)
    return r


@njit(cache=True)
def derivative(s, cmd, p, wind):
    """ds/dt for rotor-speed commands cmd (4,) (already within the rotor speed limits)."""
    d = np.empty(17)
    _derivative_into(s, cmd, p, wind, d)
    return d


@njit(cache=True, inline="always")
def _derivative_into(s, cmd, p, wind, d):
    """``derivative`` written into d (17,), in scalars, no arrays made: the body-frame wrench
    of the rotors (thrust, rotor drag at each hub's airspeed, yaw moment), body drag and
    wind, then the rigid body and the motor lag (``quat_to_rot``'s rotation)."""
    qx, qy, qz, qw = s[6], s[7], s[8], s[9]
    r00 = 1 - 2 * (qy * qy + qz * qz)
    r01 = 2 * (qx * qy - qz * qw)
    r02 = 2 * (qx * qz + qy * qw)
    r10 = 2 * (qx * qy + qz * qw)
    r11 = 1 - 2 * (qx * qx + qz * qz)
    r12 = 2 * (qy * qz - qx * qw)
    r20 = 2 * (qx * qz - qy * qw)
    r21 = 2 * (qy * qz + qx * qw)
    r22 = 1 - 2 * (qx * qx + qy * qy)
    ax, ay, az = s[3] - wind[0], s[4] - wind[1], s[5] - wind[2]
    vb0 = r00 * ax + r10 * ay + r20 * az  # the airspeed in the body frame, r^T (v - wind)
    vb1 = r01 * ax + r11 * ay + r21 * az
    vb2 = r02 * ax + r12 * ay + r22 * az
    wx, wy, wz = s[10], s[11], s[12]
    f0 = f1 = f2 = m0 = m1 = m2 = 0.0
    kd, kz = p[13], p[14]
    for i in range(4):
        om = s[13 + i]
        rx, ry, rz = p[15 + 3 * i], p[16 + 3 * i], p[17 + 3 * i]
        # local airspeed at the hub: vb + w x r
        lx = vb0 + wy * rz - wz * ry
        ly = vb1 + wz * rx - wx * rz
        lz = vb2 + wx * ry - wy * rx
        fx = -om * kd * lx
        fy = -om * kd * ly
        fz = p[5] * p[31 + i] * om * om - om * kz * lz
        f0 += fx
        f1 += fy
        f2 += fz
        m0 += ry * fz - rz * fy
        m1 += rz * fx - rx * fz
        m2 += rx * fy - ry * fx + p[27 + i] * p[6] * om * om
    speed = np.sqrt(vb0**2 + vb1**2 + vb2**2)
    f0 -= speed * p[10] * vb0
    f1 -= speed * p[11] * vb1
    f2 -= speed * p[12] * vb2
    mass = p[0]
    d[0], d[1], d[2] = s[3], s[4], s[5]
    d[3] = (r00 * f0 + r01 * f1 + r02 * f2) / mass  # (r f) / m
    d[4] = (r10 * f0 + r11 * f1 + r12 * f2) / mass
    d[5] = (r20 * f0 + r21 * f1 + r22 * f2) / mass
    d[5] -= p[1]
    d[6] = 0.5 * (qw * wx + qy * wz - qz * wy)
    d[7] = 0.5 * (qw * wy + qz * wx - qx * wz)
    d[8] = 0.5 * (qw * wz + qx * wy - qy * wx)
    d[9] = -0.5 * (qx * wx + qy * wy + qz * wz)
    ix, iy, iz = p[2], p[3], p[4]
    d[10] = (m0 - (wy * iz * wz - wz * iy * wy)) / ix
    d[11] = (m1 - (wz * ix * wx - wx * iz * wz)) / iy
    d[12] = (m2 - (wx * iy * wy - wy * ix * wx)) / iz
    for i in range(4):
        d[13 + i] = (cmd[i] - s[13 + i]) / p[7]


@njit(cache=True)
def rk4_step(s, cmd, p, wind, dt):
    """One RK4 step of length dt with the command held; renormalises the quaternion and
    keeps rotor speeds within their limits."""
    h = 0.5 * dt
    k = np.empty((5, 17))  # the four slopes and each stage's state (no temporaries)
    k1, k2, k3, k4, x = k[0], k[1], k[2], k[3], k[4]
    _derivative_into(s, cmd, p, wind, k1)
    for i in range(17):
        x[i] = s[i] + h * k1[i]
    _derivative_into(x, cmd, p, wind, k2)
    for i in range(17):
        x[i] = s[i] + h * k2[i]
    _derivative_into(x, cmd, p, wind, k3)
    for i in range(17):
        x[i] = s[i] + dt * k3[i]
    _derivative_into(x, cmd, p, wind, k4)
    out = np.empty(17)
    w = dt / 6.0
    for i in range(17):
        out[i] = s[i] + w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    n = np.sqrt(out[6] ** 2 + out[7] ** 2 + out[8] ** 2 + out[9] ** 2)
    for i in range(6, 10):
        out[i] /= n
    for i in range(13, 17):
        out[i] = min(max(out[i], p[8]), p[9])
    return out


@njit(cache=True)
def _max_step(a, b, lo, hi):
    """Largest alpha in [0, 1] with lo <= a + alpha b <= hi componentwise (a within)."""
    alpha = 1.0
    for i in range(a.shape[0]):
        if b[i] > 1e-15:
            alpha = min(alpha, (hi - a[i]) / b[i])
        elif b[i] < -1e-15:
            alpha = min(alpha, (lo - a[i]) / b[i])
    return max(alpha, 0.0)


@njit(cache=True)
def mixer(p):
    """(4, 4) A with [u1, moment] = A @ rotor thrusts for the vehicle vector p."""
    kt, km = p[5], p[6]
    a = np.empty((4, 4))
    for i in range(4):
        a[0, i] = 1.0
        a[1, i] = p[16 + 3 * i]
        a[2, i] = -p[15 + 3 * i]
        a[3, i] = km / kt * p[27 + i]
    return a


@njit(cache=True)
def allocate(u1, moment, p):
    """Rotor-speed commands (4,) for collective thrust u1 (N) and body moment (3,).

    When the rotors cannot produce the request, collective thrust is kept first (clipped
    into what four rotors can give), then roll and pitch moments (scaled down together),
    then yaw (scaled down); rotor thrusts are never negative.
    """
    return allocate_with(u1, moment, p, np.linalg.inv(mixer(p)))


@njit(cache=True)
def allocate_with(u1, moment, p, ainv):
    """``allocate`` with the mixer's inverse ainv (4, 4) given (a loop inverts it once)."""
    kt = p[5]
    fmin, fmax = kt * p[8] ** 2, kt * p[9] ** 2
    u1c = min(max(u1, 4 * fmin), 4 * fmax)
    base = ainv[:, 0] * u1c
    rp = ainv[:, 1] * moment[0] + ainv[:, 2] * moment[1]
    yaw = ainv[:, 3] * moment[2]
    beta = _max_step(base, rp, fmin, fmax)
    f = base + beta * rp
    if beta >= 1.0:
        f = f + _max_step(f, yaw, fmin, fmax) * yaw
    cmd = np.empty(4)
    for i in range(4):
        cmd[i] = np.sqrt(min(max(f[i], fmin), fmax) / kt)
    return cmd


@njit(cache=True)
def allocate_direct(u1, moment, p):
    """Rotor-speed commands (4,) by the plain inverse of the mixer, as RotorPy's SE3Control
    does: rotor thrusts f = A^-1 [u1, moment], speeds sign(f) sqrt(|f| / k_thrust), no
    priority (the plant clips them to its speed range)."""
    kt = p[5]
    f = np.linalg.solve(mixer(p), np.array([u1, moment[0], moment[1], moment[2]]))
    cmd = np.empty(4)
    for i in range(4):
        cmd[i] = np.sign(f[i]) * np.sqrt(abs(f[i]) / kt)
    return cmd


@njit(cache=True)
def se3_outer(s, ref, c):
    """The position loop of the report's controller (eqs. 1-9 and the flatness feedforward)
    -> (u1 N, desired rotation R_des (3, 3), desired body rate w_des (3,) rad/s)."""
    p = c[14:]
    mass, g = p[0], p[1]
    r = quat_to_rot(s[6:10])
    fdes = np.empty(3)
    for a in range(3):
        acc = ref[6 + a] - c[3 + a] * (s[3 + a] - ref[3 + a]) - c[a] * (s[a] - ref[a])
        fdes[a] = mass * acc
    fdes[2] += mass * g
    b3 = r[:, 2]
    u1 = b3[0] * fdes[0] + b3[1] * fdes[1] + b3[2] * fdes[2]
    nf = np.sqrt(fdes[0] ** 2 + fdes[1] ** 2 + fdes[2] ** 2)
    b3d = fdes / nf if nf > 1e-9 else np.array([0.0, 0.0, 1.0])
    apsi = np.array([np.cos(ref[15]), np.sin(ref[15]), 0.0])
    b2d = np.cross(b3d, apsi)
    nb2 = np.sqrt(b2d[0] ** 2 + b2d[1] ** 2 + b2d[2] ** 2)
    b2d = b2d / nb2 if nb2 > 1e-9 else np.array([0.0, 1.0, 0.0])
    b1d = np.cross(b2d, b3d)
    rd = np.empty((3, 3))
    rd[:, 0] = b1d
    rd[:, 1] = b2d
    rd[:, 2] = b3d
    wdes = np.zeros(3)
    if c[12] != 0.0 and u1 > 1e-6:
        j = ref[9:12]
        proj = j[0] * b3d[0] + j[1] * b3d[1] + j[2] * b3d[2]
        hw = (mass / u1) * (j - proj * b3d)
        wdes[0] = -(hw[0] * b2d[0] + hw[1] * b2d[1] + hw[2] * b2d[2])
        wdes[1] = hw[0] * b1d[0] + hw[1] * b1d[1] + hw[2] * b1d[2]
    wdes[2] = ref[16] * b3d[2]
    return u1, rd, wdes


@njit(cache=True)
def se3_control(s, ref, c):
    """The report's geometric controller (eqs. 1-17) -> (rotor-speed commands, u1, moment)."""
    return se3_control_with(s, ref, c, np.linalg.inv(mixer(c[14:])))


@njit(cache=True)
def se3_control_with(s, ref, c, ainv):
    """``se3_control`` with the nominal mixer's inverse ainv (4, 4) given (a loop inverts
    it once)."""
    p = c[14:]
    u1, rd, wdes = se3_outer(s, ref, c)
    r = quat_to_rot(s[6:10])
    er = np.empty(3)  # the vee of 0.5 (rd^T r - r^T rd) (loops: no BLAS call)
    for a, (i, j) in enumerate(((2, 1), (0, 2), (1, 0))):
        e = 0.0
        for k in range(3):
            e += rd[k, i] * r[k, j] - r[k, i] * rd[k, j]
        er[a] = 0.5 * e
    w = s[10:13]
    inertia = np.array([p[2], p[3], p[4]])
    m = np.empty(3)
    iw = inertia * w
    gyro = np.cross(w, iw)
    for a in range(3):
        m[a] = inertia[a] * (-c[6 + a] * er[a] - c[9 + a] * (w[a] - wdes[a])) + gyro[a]
    cmd = allocate_with(u1, m, p, ainv) if c[13] == 0.0 else allocate_direct(u1, m, p)
    return cmd, u1, m


@njit(cache=True)
def first_order_filter(x, a):
    """y (n, m) with y[k] = a y[k - 1] + x[k] from y[-1] = 0, over the rows of x (n, m): a
    first-order Gauss-Markov process driven by the shocks x."""
    y = np.empty_like(x)
    for j in range(x.shape[1]):
        g = 0.0
        for k in range(x.shape[0]):
            g = a * g + x[k, j]
            y[k, j] = g
    return y


@njit(cache=True)
def measured(states, k, latency, noise):
    """The state a controller sees at period k: states[k - latency] (held at states[0]
    before) plus noise (13,) on (x, v, q, w), quaternion renormalised."""
    meas = states[max(k - latency, 0)].copy()
    for i in range(13):
        meas[i] += noise[i]
    qn = np.sqrt(meas[6] ** 2 + meas[7] ** 2 + meas[8] ** 2 + meas[9] ** 2)
    for i in range(6, 10):
        meas[i] /= qn
    return meas


@njit(cache=True, inline="always")
def _status(s, vmax):
    for i in range(17):
        if not np.isfinite(s[i]):
            return STATUS_DIVERGED
    r22 = 1 - 2 * (s[6] ** 2 + s[7] ** 2)
    speed = np.sqrt(s[3] ** 2 + s[4] ** 2 + s[5] ** 2)
    if r22 < 0.0 or speed > vmax:
        return STATUS_DIVERGED
    return STATUS_COMPLETED


@njit(cache=True)
def plant_step(s, thrusts, p, wind, dt, substeps, vmax):
    """Advance the plant by substeps RK4 steps of dt with per-rotor thrust commands (4,) N
    (quadlab's rotor order; the motors reach ``sqrt(thrust / k_thrust)`` through their lag).

    Returns:
        (new state (17,), status code: STATUS_DIVERGED when the state is not finite, the
        vehicle is upside down or faster than vmax m/s).
    """
    cmd = np.empty(4)
    for i in range(4):
        f = max(thrusts[i], 0.0)
        cmd[i] = min(max(np.sqrt(f / p[5]), p[8]), p[9])
    for _ in range(substeps):
        s = rk4_step(s, cmd, p, wind, dt)
    return s, _status(s, vmax)


@njit(cache=True, nogil=True)
def simulate_loop(s0, refs, c, p, winds, noise, latency, dt, substeps, vmax):
    """Fly the reference rows refs (N, 17), one per control period of dt * substeps.

    Args:
        s0: (17,) initial state. refs: (N, 17). c: controller vector. p: plant vector.
        winds: (N, 3) wind velocity per control period, m/s. noise: (N, 13) noise added
            to the measured state (x, v, q, w). latency: control periods of measurement
            delay. dt: physics step, s. substeps: physics steps per control period.
        vmax: speed (m/s) above which the run counts as diverged.

    Returns:
        (states (N + 1, 17), commands (N, 4), periods completed, status code).
    """
    n = refs.shape[0]
    states = np.empty((n + 1, 17))
    cmds = np.zeros((n, 4))
    states[0] = s0
    s = s0.copy()
    status = STATUS_COMPLETED
    done = n
    ainv = np.linalg.inv(mixer(c[14:]))
    for k in range(n):
        meas = measured(states, k, latency, noise[k])
        cmd, _, _ = se3_control_with(meas, refs[k], c, ainv)
        for i in range(4):
            cmd[i] = min(max(cmd[i], p[8]), p[9])
        cmds[k] = cmd
        for _ in range(substeps):
            s = rk4_step(s, cmd, p, winds[k], dt)
        states[k + 1] = s
        if _status(s, vmax) == STATUS_DIVERGED:
            status = STATUS_DIVERGED
            done = k + 1
            break
    return states[: done + 1], cmds[:done], done, status
