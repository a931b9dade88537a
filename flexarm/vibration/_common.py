"""Helpers the modules of :mod:`flexarm.vibration` share (not public API)."""

from __future__ import annotations

import numpy as np

from .. import arm_loop, ident
from .._checks import as_signal, check_finite_positive, check_int
from ..params import ArmParameters
from ._task import SlewTask, bang_bang_command, rigid_trajectory

__all__ = [
    "FEEDBACK",
    "MODEL_OUTPUTS",
    "PAYLOADS",
    "block",
    "controller_parts",
    "frequency_response",
    "loop_matrix",
    "output_rows",
    "predicted_hub_trajectory",
    "unit_slew",
]

#: Tip payloads of the robustness study (kg): 0, 25, 50 and 100 g.
PAYLOADS = (0.0, 0.025, 0.05, 0.1)

#: The feedback designs of :func:`flexarm.vibration.design_controllers` (the rest are
#: feed-forward); ``"pid_narx"`` is designed only when a NARX network is given.
FEEDBACK = ("pid_tip", "pd_deflection_rate", "lqg", "pid_optimised", "pid_narx")

#: The plant outputs of the identified MIMO model, in order.
MODEL_OUTPUTS = ("hub_angle", "tip_deflection")


def block(a, b):
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    out = np.zeros((a.shape[0] + b.shape[0], a.shape[1] + b.shape[1]))
    out[: a.shape[0], : a.shape[1]] = a
    out[a.shape[0] :, a.shape[1] :] = b
    return out


def unit_slew(g_theta, ts):
    """The identified hub model's angle after a unit bang-bang, and the inertia it implies."""
    task = SlewTask()
    u = bang_bang_command(task, 1.0, ts)
    theta = ident.free_run(g_theta, u)
    t = np.arange(len(u)) * ts
    end = task.start + task.duration
    angle = float(np.mean(theta[(t >= end) & (t < end + 0.5)]))  # the vibration averages out
    half = task.duration / 2
    return angle, half * half / angle  # theta_end = a (T/2)^2 / J


def output_rows(models) -> dict:
    """The identified model's output rows per sensor name (on its common states).

    The hub velocity is the derivative of the hub model's output, ``C_theta A_c`` with ``A_c
    = logm(A) / Ts`` its continuous-time equivalent (the hub angle has relative degree two,
    so no input term): the tachometer the model has no record of.
    """
    from scipy.linalg import logm

    c_th, c_d = np.asarray(models.plant.C)
    a_c = np.real(logm(np.asarray(models.plant.A))) / models.dt
    rows = {"hub_angle": c_th, "hub_velocity": c_th @ a_c, "tip_deflection": c_d}
    length = getattr(models, "length", None)
    if length is None and models.tip_displacement is not None:  # the workbook's arm, by its payload
        length = ArmParameters(payload=models.payload).length
    if length is not None:
        rows["tip_displacement"] = c_d + length * c_th
    return rows


def controller_parts(controller, inputs, ts):
    """``(Ac, Bc, Cc, Dc)`` of the linear controller the loop runs, columns in ``inputs`` order."""
    lin = arm_loop.linear_controller(controller, inputs, ts)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (lin.A, lin.B, lin.C, lin.D))
    # drop states that stay at rest (no input, driven by no other state): a PD's idle integral
    off = A - np.diag(np.diag(A))
    inert = np.all(B == 0, axis=1) & np.all(off == 0, axis=1)
    keep = ~inert
    return A[np.ix_(keep, keep)], B[keep], C[:, keep], D


def loop_matrix(controller, inputs, ts, A, B, rows):
    """The closed-loop state matrix of plant ``(A, B, rows[name])`` and controller, r = 0."""
    Ac, Bc, Cc, Dc = controller_parts(controller, inputs, ts)
    sensors = [i for i, name in enumerate(inputs) if name != "reference"]
    Cy = np.array([rows[inputs[i]] for i in sensors]).reshape(len(sensors), A.shape[0])
    By, Dy = Bc[:, sensors], Dc[:, sensors]
    B = B.reshape(-1, 1)
    top = np.hstack([A + B @ Dy @ Cy, B @ Cc])
    bottom = np.hstack([By @ Cy, Ac])
    return np.vstack([top, bottom])


def frequency_response(A, B, C, D, dt: float, omega, *, blocks: int = 0) -> np.ndarray:
    """``C (z I - A)^-1 B + D`` at ``z = exp(j omega dt)``: shape ``(len(omega), n_out, n_in)``.

    The package's one frequency response of a discrete state space from its matrices (loop
    margins, the optimiser's sensitivity bound, the disturbance responses, the explorer's
    loop FRF). A direct solve per frequency, batched: :meth:`control.StateSpace.
    frequency_response` gives the same to rounding (``tests/test_vibration.py`` checks it) but
    builds a system object per call and loops in Python; the loops here evaluate thousands of
    frequencies on 50-state loops for every design and payload.

    Parameters
    ----------
    A, B, C, D : array_like
        The state space (``n`` states; ``n = 0`` is a static gain ``D``).
    dt : float
        Sampling period (s), > 0.
    omega : array_like
        Angular frequencies (rad/s), finite; a scalar or 1-D.
    blocks : int
        0 (the default), or the size of ``A``'s diagonal blocks: ``A`` is then block-diagonal
        in square blocks of that size (the FD arm's modes in
        :func:`flexarm.arm_loop.arm_state_space`, 2 by 2), and each block is solved on its own,
        a batch of small solves instead of one ``n`` by ``n`` solve per frequency.

    Returns
    -------
    numpy.ndarray
        Complex, ``(len(omega), n_outputs, n_inputs)``.

    Raises
    ------
    ValueError
        For ``dt`` not finite and positive, non-finite ``omega``, ``blocks`` not an integer
        >= 0, a ``blocks`` that does not divide ``n`` or an ``A`` not block-diagonal in it.
    """
    dt = check_finite_positive("dt", dt)
    blocks = check_int("blocks", blocks, low=0)
    omega = as_signal("omega", np.ravel(omega))
    A, D = np.atleast_2d(np.asarray(A, dtype=float)), np.atleast_2d(np.asarray(D, dtype=float))
    n = A.shape[0] if A.size else 0
    if n == 0:  # a static gain
        return np.broadcast_to(D.astype(complex), (len(omega), *D.shape)).copy()
    B = np.asarray(B, dtype=float).reshape(n, -1)
    C = np.asarray(C, dtype=float).reshape(-1, n)
    out = np.empty((len(omega), C.shape[0], B.shape[1]), dtype=complex)
    z = np.exp(1j * omega * dt)
    if blocks:
        if n % blocks:
            raise ValueError(f"blocks must divide the number of states {n}, got {blocks}")
        idx = np.arange(n // blocks)[:, None] * blocks + np.arange(blocks)
        off = np.ones((n, n), dtype=bool)
        off[idx[:, :, None], idx[:, None, :]] = False
        if np.any(A[off]):
            raise ValueError(f"A must be block-diagonal in {blocks} by {blocks} blocks for blocks={blocks}")
        a = A[idx[:, :, None], idx[:, None, :]]  # (n/blocks, blocks, blocks)
        b = B[idx]  # (n/blocks, blocks, n_in)
        eye, order = np.eye(blocks), np.argsort(idx.ravel())
    else:
        eye = np.eye(n)
    for lo in range(0, len(omega), 256):  # chunks keep the stacked matrices small
        zz = z[lo : lo + 256]
        if blocks:
            m = zz[:, None, None, None] * eye - a[None]
            x = np.linalg.solve(m, np.broadcast_to(b[None], (len(zz), *b.shape)))
            x = x.reshape(len(zz), n, B.shape[1])[:, order]  # (zI - A)^-1 B, states in their order
        else:
            x = np.linalg.solve(zz[:, None, None] * eye - A, np.broadcast_to(B, (len(zz), *B.shape)))
        out[lo : lo + 256] = C @ x + D
    return out


def predicted_hub_trajectory(
    models, weights, torque, ts: float, inertia: float, end: float, fade: float = 0.1
):
    """The hub angle the identified hub model(s) predict under ``torque``: the 2-DOF reference.

    The rigid body of ``inertia`` (exact, :func:`rigid_trajectory`) plus each model's flexible
    departure from its own rigid body (``ident.free_run`` minus the rigid trajectory of its
    identified inertia), weighted by ``weights`` and faded out linearly over ``fade`` s after
    ``end``: the identified rigid pair is not exactly a double integrator (a pole 1e-6 off the
    unit circle drifts by about 1 % a second), and a shaped slew leaves the hub at rest.
    """
    t = np.arange(len(torque)) * ts
    taper = np.clip((end + fade - t) / fade, 0.0, 1.0)
    flex = sum(
        wi * (ident.free_run(m.hub_angle, torque) - rigid_trajectory(torque, ts, m.inertia))
        for wi, m in zip(weights, models, strict=True)
    )
    return rigid_trajectory(torque, ts, inertia) + taper * flex
