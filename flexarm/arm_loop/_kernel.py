"""The per-sample loop: a numba kernel and its numpy reference."""

from __future__ import annotations

import numpy as np

from .._compile import compile_once
from .._drive_kernel import loop_drive, sense_control
from ._settings import INPUTS, SENSORS

__all__ = ["loop_numpy", "run", "run_drive"]


def loop_numpy(maps, ctrl, r, ff, d_hub, f_tip, noise, limit):
    """The reference per-sample loop, vectorised over the modes."""
    n = len(r)
    p00, p01 = maps.power[:, 0, 0].copy(), maps.power[:, 0, 1].copy()
    p10, p11 = maps.power[:, 1, 0].copy(), maps.power[:, 1, 1].copy()
    gt0, gt1 = maps.gain[:, 0, 0].copy(), maps.gain[:, 1, 0].copy()
    gf0, gf1 = maps.gain[:, 0, 1].copy(), maps.gain[:, 1, 1].copy()
    read0, read1 = maps.read[:, 0, :], maps.read[:, 1, :]
    e0 = np.zeros(len(p00))
    e1 = np.zeros(len(p00))
    x = np.zeros(ctrl.A.shape[0])
    clean = np.empty((n, len(SENSORS)))
    measured = np.empty((n, len(SENSORS)))
    u_cmd = np.empty(n)
    u_app = np.empty(n)
    w = np.empty(len(INPUTS))
    has_ctrl = ctrl.select.shape[0] > 0
    clamped = bool(ctrl.clamp.any())
    for k in range(n):
        y = read0 @ e0 + read1 @ e1
        clean[k] = y
        meas = y + noise[k]
        measured[k] = meas
        u = ff[k]
        if has_ctrl:
            w[0] = r[k]
            w[1:] = meas
            v = ctrl.select @ w
            u += ctrl.C @ x + ctrl.D @ v
            ua = min(max(u, -limit), limit)
            x_new = ctrl.A @ x + ctrl.B @ v + ctrl.L * (ua - u)
            if clamped and ua != u:
                push = ctrl.clamp & (ctrl.C * (x_new - x) * (u - ua) > 0.0)
                x_new[push] = x[push]
            x = x_new
        else:
            ua = min(max(u, -limit), limit)
        u_cmd[k] = u
        u_app[k] = ua
        tau = ua + d_hub[k]
        force = f_tip[k]
        e0, e1 = (
            p00 * e0 + p01 * e1 + gt0 * tau + gf0 * force,
            p10 * e0 + p11 * e1 + gt1 * tau + gf1 * force,
        )
    return clean, measured, u_cmd, u_app


@compile_once
def _numba_kernel():
    """The per-sample loop compiled by numba, or None without numba. Compiled in each process,
    without numba's on-disk cache, whose pickled index files would run whatever a planted one
    holds (see :mod:`flexarm._compile` for the reason and the cost)."""
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is pinned in requirements.txt
        return None
    return numba.njit(cache=False, fastmath=False)(_loop_scalar)


def _loop_scalar(power, gain, read, A, B, C, D, select, L, clamp, r, ff, d_hub, f_tip, noise, limit,
                 clean, measured, u_cmd, u_app):  # fmt: skip
    """The per-sample loop in scalar form, for numba (same arithmetic as loop_numpy); the
    controller step is the drive loop's (:func:`flexarm._drive_kernel.sense_control`)."""
    n, ns = noise.shape
    nm = power.shape[0]
    nx = A.shape[0]
    ni = select.shape[0]
    e0 = np.zeros(nm)
    e1 = np.zeros(nm)
    x = np.zeros(nx)
    x_new = np.zeros(nx)
    w = np.zeros(ns + 1)
    v = np.zeros(ni)
    for k in range(n):
        u, ua = sense_control(k, read, e0, e1, noise, r, ff, A, B, C, D, select, L, clamp, limit, x, x_new,
                              w, v, clean, measured)  # fmt: skip
        u_cmd[k] = u
        u_app[k] = ua
        tau = ua + d_hub[k]
        force = f_tip[k]
        for j in range(nm):
            a = e0[j]
            b = e1[j]
            e0[j] = power[j, 0, 0] * a + power[j, 0, 1] * b + gain[j, 0, 0] * tau + gain[j, 0, 1] * force
            e1[j] = power[j, 1, 0] * a + power[j, 1, 1] * b + gain[j, 1, 0] * tau + gain[j, 1, 1] * force


def _loop_compiled(kernel, maps, ctrl, r, ff, d_hub, f_tip, noise, limit):
    n = len(r)
    clean = np.empty((n, len(SENSORS)))
    measured = np.empty((n, len(SENSORS)))
    u_cmd = np.empty(n)
    u_app = np.empty(n)
    kernel(
        np.ascontiguousarray(maps.power), np.ascontiguousarray(maps.gain), np.ascontiguousarray(maps.read),
        np.ascontiguousarray(ctrl.A, dtype=float).reshape(ctrl.A.shape[0], ctrl.A.shape[0]),
        np.ascontiguousarray(ctrl.B, dtype=float).reshape(ctrl.A.shape[0], ctrl.select.shape[0]),
        np.ascontiguousarray(ctrl.C, dtype=float), np.ascontiguousarray(ctrl.D, dtype=float),
        np.ascontiguousarray(ctrl.select), np.ascontiguousarray(ctrl.L, dtype=float),
        np.ascontiguousarray(ctrl.clamp, dtype=np.bool_), r, ff, d_hub, f_tip, noise, float(limit),
        clean, measured, u_cmd, u_app,
    )  # fmt: skip
    return clean, measured, u_cmd, u_app


def run(method, maps, ctrl, r, ff, d_hub, f_tip, noise, limit):
    """The per-sample loop by ``method``: numba's (``"auto"`` when it imports) or numpy's.

    ``maps``: a :class:`~flexarm.arm_loop._plant.ArmMaps`; ``ctrl``: a
    :class:`~flexarm.arm_loop._controllers.LoopController`; ``r``, ``ff``, ``d_hub``, ``f_tip``:
    reference, feed-forward, hub load torque and tip force per sample; ``noise``: (n, 5).
    Returns ``(clean, measured, u_commanded, u_applied)``.
    """
    kernel = _numba_kernel() if method in ("auto", "numba") else None
    if method == "numba" and kernel is None:  # pragma: no cover
        raise ValueError("method='numba' needs numba, which does not import here")
    if kernel is not None:
        return _loop_compiled(kernel, maps, ctrl, r, ff, d_hub, f_tip, noise, limit)
    return loop_numpy(maps, ctrl, r, ff, d_hub, f_tip, noise, limit)


def run_drive(method, maps, hub, ctrl, r, ff, d_hub, f_tip, noise, limit, law, n_sub, h_sub):
    """The loop with a nonlinear drive (``flexarm._drive_kernel.loop_drive``), compiled by numba, or
    (``method="numpy"``) the same code run by the interpreter. Returns ``(clean, measured,
    u_commanded, u_applied, friction, motor)``."""
    kernel = loop_drive if method in ("auto", "numba") else loop_drive.py_func
    n = len(r)
    out = [np.empty((n, len(SENSORS))), np.empty((n, len(SENSORS))), np.empty(n), np.empty(n),
           np.empty(n), np.empty(n)]  # fmt: skip
    kernel(
        np.ascontiguousarray(maps.power), np.ascontiguousarray(maps.gain), np.ascontiguousarray(maps.read),
        np.ascontiguousarray(hub, dtype=float),
        np.ascontiguousarray(ctrl.A, dtype=float).reshape(ctrl.A.shape[0], ctrl.A.shape[0]),
        np.ascontiguousarray(ctrl.B, dtype=float).reshape(ctrl.A.shape[0], ctrl.select.shape[0]),
        np.ascontiguousarray(ctrl.C, dtype=float), np.ascontiguousarray(ctrl.D, dtype=float),
        np.ascontiguousarray(ctrl.select), np.ascontiguousarray(ctrl.L, dtype=float),
        np.ascontiguousarray(ctrl.clamp, dtype=np.bool_), r, ff, d_hub, f_tip, noise, float(limit),
        law, int(n_sub), float(h_sub), *out,
    )  # fmt: skip
    return tuple(out)
