"""The kernels of :mod:`flexarm.drive` (numba), shared by :mod:`flexarm.fd` and :mod:`flexarm.arm_loop`.

See :mod:`flexarm.drive` for the laws and the scheme. The kernels are compiled by numba on
first use, in each process, without numba's on-disk cache, whose pickled index files would run
whatever a planted one holds (:mod:`flexarm._compile` gives the reason and the cost);
``kernel.py_func`` is the same code run by the Python interpreter.

The controller step (:func:`sense_control`) is shared by the drive's loop (:func:`loop_drive`)
and the linear loop's kernel (``flexarm.arm_loop._kernel``), which calls it across modules:
numba's on-disk cache, keyed by the source file of the function compiled and blind to a change
in a callee's file, is off, so each process compiles both from their current source.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["LAW_FIELDS", "dead_zone", "law_array", "loop_drive", "run_open_loop", "sense_control", "substep"]

_jit = numba.njit(cache=False, fastmath=False)

#: The fields of :class:`~flexarm.params.ArmParameters` packed by :func:`law_array`, in order.
LAW_FIELDS = (
    "coulomb_friction",
    "static_friction",
    "stribeck_velocity",
    "viscous_friction",
    "motor_inertia",
    "backlash",
    "gear_stiffness",
    "amplifier_dead_zone",
    "gear_damping",
    "motor_damping",
)


def law_array(params) -> np.ndarray:
    """The drive of ``params`` as the float64 array the kernels take (:data:`LAW_FIELDS`;
    the backlash as its half-width)."""
    law = np.array([float(getattr(params, name)) for name in LAW_FIELDS])
    law[5] *= 0.5
    return law


@_jit
def dead_zone(u, half_width: float):
    """The amplifier's dead zone: ``u - d sign(u)`` for ``|u| > d``, else 0 (scalar)."""
    if u > half_width:
        return u - half_width
    if u < -half_width:
        return u + half_width
    return 0.0


@_jit
def _friction_solve(p, q, fc, fs, vs, b, v_prev):
    """``(v, y)`` with ``v = p + q y`` (q > 0) and ``y`` in the friction law of ``v``."""
    if fs == 0.0:  # viscous only (or nothing)
        v = p / (1.0 + q * b)
        return v, -b * v
    y = -p / q
    if abs(y) <= fs:  # the torque that keeps the hub at rest is within break-away: it sticks
        return 0.0, y
    s = 1.0 if p > 0.0 else -1.0
    mag = fc
    if fs > fc:
        r = v_prev / vs
        mag = fc + (fs - fc) * math.exp(-r * r)
    v = (p - q * s * mag) / (1.0 + q * b)
    return v, -s * mag - b * v


@_jit
def substep(e0, e1, power, gain, hub, tau_hub, force, tau_motor, state, law, h):
    """Advance the arm and its drive over one sub-step of ``h`` seconds (in place).

    ``e0, e1``: the modal state ``(eta, eta - eta_prev)`` of :func:`flexarm.fd.modal_maps`;
    ``power, gain``: its maps over the sub-step; ``hub``: the hub angle's modal gains;
    ``tau_hub``: the load torque on the hub (N m); ``force``: the tip force (N); ``tau_motor``:
    the motor torque, after the amplifier (N m); ``state``: ``[theta_m, omega_m, v_prev,
    friction work]``; ``law``: :func:`law_array`. Returns the friction torque held (N m).
    """
    nm = e0.shape[0]
    jm = law[4]
    ext = tau_hub if jm > 0.0 else tau_hub + tau_motor
    theta_f = 0.0
    theta0 = 0.0
    g = 0.0
    for j in range(nm):
        a0 = e0[j]
        a1 = e1[j]
        n0 = power[j, 0, 0] * a0 + power[j, 0, 1] * a1 + gain[j, 0, 0] * ext + gain[j, 0, 1] * force
        e1[j] = power[j, 1, 0] * a0 + power[j, 1, 1] * a1 + gain[j, 1, 0] * ext + gain[j, 1, 1] * force
        e0[j] = n0
        theta0 += hub[j] * a0
        theta_f += hub[j] * n0
        g += hub[j] * gain[j, 0, 0]
    a = theta_f - theta0
    fc, fs, vs, b = law[0], law[1], law[2], law[3]
    if jm > 0.0:
        half, k, c_h = law[5], law[6], law[8] / h
        shrink = 1.0 / (1.0 + h * law[9] / jm)  # the motor's viscous damping, implicit
        gm = h * h / jm * shrink
        cm = state[0] + h * shrink * (state[1] + h / jm * tau_motor)
        d0 = cm - theta_f
        d_prev = state[0] - theta0  # the mesh's play at the start of the sub-step
        s_all = gm + g
        kc = k + c_h  # in contact: x = k (delta+ -+ half) + c (delta+ - d_prev) / h
        best_viol = math.inf
        x_best = 0.0
        y_best = 0.0
        v_best = 0.0
        for case in range(3):  # contact on the + flank, on the - flank, free
            if case == 2:
                al = 0.0
                ga = 0.0
            else:
                side = 1.0 if case == 0 else -1.0
                al = (kc * d0 - k * side * half - c_h * d_prev) / (1.0 + kc * s_all)
                ga = -kc * g / (1.0 + kc * s_all)
            v, y = _friction_solve((a + g * al) / h, g * (1.0 + ga) / h, fc, fs, vs, b, state[2])
            x = al + ga * y
            dp = d0 - s_all * x - g * y
            if case == 0:
                viol = max(0.0, half - dp)
            elif case == 1:
                viol = max(0.0, dp + half)
            else:
                viol = max(0.0, abs(dp) - half)
            if viol < best_viol:
                best_viol, x_best, y_best, v_best = viol, x, y, v
                if viol == 0.0:
                    break
        theta_m = cm - gm * x_best
        state[1] = (theta_m - state[0]) / h
        state[0] = theta_m
        total = x_best + y_best
    else:
        v_best, y_best = _friction_solve(a / h, g / h, fc, fs, vs, b, state[2])
        total = y_best
    for j in range(nm):
        e0[j] += gain[j, 0, 0] * total
        e1[j] += gain[j, 1, 0] * total
    state[2] = v_best
    state[3] += y_best * v_best * h
    return y_best


@_jit
def run_open_loop(power, gain, hub, rows, torque, law, h, out, friction, motor):
    """Run the arm and its drive from rest under the commanded ``torque`` (one per sub-step).

    Writes ``out[k] = rows @ eta^k`` (the requested coordinates), the friction torque held
    over ``[k h, (k+1) h)`` and the motor angle ``theta_m^k``.
    """
    nm = power.shape[0]
    e0 = np.zeros(nm)
    e1 = np.zeros(nm)
    state = np.zeros(4)
    for k in range(torque.shape[0]):
        for r in range(rows.shape[0]):
            acc = 0.0
            for j in range(nm):
                acc += rows[r, j] * e0[j]
            out[k, r] = acc
        motor[k] = state[0]
        tau_m = dead_zone(torque[k], law[7])
        friction[k] = substep(e0, e1, power, gain, hub, 0.0, 0.0, tau_m, state, law, h)


@_jit
def sense_control(k, read, e0, e1, noise, r, ff, A, B, C, D, select, L, clamp, limit, x, x_new, w, v,
                   clean, measured):  # fmt: skip
    """Sample ``k``'s sensors, controller and saturation (scalar form); returns ``(u, sat(u))``
    and advances the controller state ``x`` in place.

    The one controller step of both arm loops: the drive's (:func:`loop_drive`) and the linear
    loop's kernel (``flexarm.arm_loop._kernel``). ``clean[k]``, ``measured[k]`` (the sensors
    read from the modal state ``e0``, ``e1`` plus ``noise[k]``) are written; ``w``, ``v`` and
    ``x_new`` are work arrays of sizes ``ns + 1``, ``ni`` and ``nx``; the anti-windup adds
    ``L (sat(u) - u)`` to the state update, and a state flagged in ``clamp`` is held where its
    update would push ``u`` further into the saturation."""
    n, ns = noise.shape
    nm = e0.shape[0]
    nx = A.shape[0]
    ni = select.shape[0]
    for s in range(ns):
        acc = 0.0
        for j in range(nm):
            acc += read[s, 0, j] * e0[j] + read[s, 1, j] * e1[j]
        clean[k, s] = acc
        measured[k, s] = acc + noise[k, s]
        w[s + 1] = measured[k, s]
    w[0] = r[k]
    u = ff[k]
    for i in range(ni):
        acc = 0.0
        for q in range(ns + 1):
            acc += select[i, q] * w[q]
        v[i] = acc
        u += D[i] * acc
    for i in range(nx):
        u += C[i] * x[i]
    ua = min(max(u, -limit), limit)
    for i in range(nx):
        acc = L[i] * (ua - u)
        for q in range(nx):
            acc += A[i, q] * x[q]
        for q in range(ni):
            acc += B[i, q] * v[q]
        x_new[i] = acc
    for i in range(nx):
        if clamp[i] and ua != u and C[i] * (x_new[i] - x[i]) * (u - ua) > 0.0:
            x_new[i] = x[i]
        x[i] = x_new[i]
    return u, ua


@_jit
def loop_drive(power, gain, read, hub, A, B, C, D, select, L, clamp, r, ff, d_hub, f_tip, noise,
                       limit, law, n_sub, h_sub, clean, measured, u_cmd, u_app, friction, motor):  # fmt: skip
    """The arm loop with the drive's nonlinearities (:func:`flexarm.arm_loop.simulate`): the
    controller as in the linear loop's kernel (``flexarm.arm_loop._kernel``), the
    amplifier's dead zone after the saturation, and the arm advanced over each sample by
    ``n_sub`` sub-steps of the drive's kernel (:mod:`flexarm.drive`) (maps ``power``, ``gain`` over one
    sub-step). ``friction``: the mean friction torque over each sample; ``motor``: the motor
    angle at each sample."""
    nm, nx, ni = power.shape[0], A.shape[0], select.shape[0]
    n, ns = noise.shape
    e0 = np.zeros(nm)
    e1 = np.zeros(nm)
    x = np.zeros(nx)
    x_new = np.zeros(nx)
    w = np.zeros(ns + 1)
    v = np.zeros(ni)
    state = np.zeros(4)
    for k in range(n):
        u, ua = sense_control(k, read, e0, e1, noise, r, ff, A, B, C, D, select, L, clamp, limit, x, x_new,
                               w, v, clean, measured)  # fmt: skip
        ua = dead_zone(ua, law[7])
        u_cmd[k] = u
        u_app[k] = ua
        motor[k] = state[0]
        acc = 0.0
        for _ in range(n_sub):
            acc += substep(e0, e1, power, gain, hub, d_hub[k], f_tip[k], ua, state, law, h_sub)
        friction[k] = acc / n_sub
