"""One design's task on the FD arm (the run :mod:`._metrics` measures and :mod:`._schedule` estimates
on), and the same slew on the identified model itself."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import arm_loop
from .._checks import check_instance
from ..params import ArmParameters
from ._common import controller_parts, output_rows
from ._design import ControllerDesign
from ._models import IdentifiedModels
from ._task import SlewTask

__all__ = ["ModelRun", "run_task", "simulate_on_model"]


def run_task(
    design: ControllerDesign,
    task: SlewTask | None = None,
    *,
    payload: float = 0.0,
    damping_ratio: float = 0.01,
    settings: arm_loop.LoopSettings | None = None,
):
    """Run one design's slew and the disturbances on the FD arm (:func:`flexarm.arm_loop.simulate`)."""
    check_instance("design", design, ControllerDesign)
    task = SlewTask() if task is None else check_instance("task", task, SlewTask)
    settings = arm_loop.LoopSettings() if settings is None else settings
    params = ArmParameters(payload=payload, damping_ratio=damping_ratio)
    return arm_loop.simulate(
        design.controller,
        task.horizon,
        inputs=design.inputs or None,
        reference=design.reference,
        feedforward=design.feedforward,
        disturbance=task.disturbance(),
        params=params,
        settings=settings,
        anti_windup_gain=design.anti_windup_gain,
    )


@dataclass(frozen=True)
class ModelRun:
    """What :func:`simulate_on_model` returns, one value per sample.

    Attributes
    ----------
    t : numpy.ndarray
        Times (s).
    hub_angle, tip_deflection : numpy.ndarray
        The identified model's outputs (rad, m).
    torque : numpy.ndarray
        The commanded torque (N m): feed-forward plus feedback, no limit applied.
    reference : numpy.ndarray
        The design's reference.
    """

    t: np.ndarray
    hub_angle: np.ndarray
    tip_deflection: np.ndarray
    torque: np.ndarray
    reference: np.ndarray


def simulate_on_model(design: ControllerDesign, models: IdentifiedModels) -> ModelRun:
    """The design's slew on the identified model: the linear loop, no noise, no disturbance.

    The plant is ``models.plant`` with the sensors of :func:`output_rows` (the hub velocity
    from the hub model's derivative); the controller is the realisation the arm's loop steps
    (:func:`flexarm.arm_loop.linear_controller`), so ``u_k = feedforward_k + C_c x_c + D_c
    [r_k; y_k]``. The torque limit is not applied (a linear model has none): compare the
    returned torque with the drive's.

    Raises
    ------
    ValueError
        For a design of no feedback, or one whose sensors the model does not give (naming
        them).
    """
    check_instance("design", design, ControllerDesign)
    check_instance("models", models, IdentifiedModels)
    if design.controller is None:
        raise ValueError(f"design must have a controller to simulate on the model, got {design.name!r} "
                         "(open loop: simulate its feedforward with flexarm.ident.free_run)")
    ts = models.dt
    rows = output_rows(models)
    inputs = tuple(design.inputs)
    missing = [n for n in inputs if n != "reference" and n not in rows]
    if missing:
        raise ValueError(f"design {design.name!r} reads {missing}, which the identified model does not give "
                         f"(it gives {sorted(rows)})")
    Ac, Bc, Cc, Dc = controller_parts(design.controller, inputs, ts)
    A, B = np.asarray(models.plant.A, dtype=float), np.asarray(models.plant.B, dtype=float)[:, 0]
    C_out = np.asarray(models.plant.C, dtype=float)
    sensor_rows = np.array([rows[n] if n != "reference" else np.zeros(A.shape[0]) for n in inputs])
    is_ref = np.array([n == "reference" for n in inputs])
    ff = np.asarray(design.feedforward, dtype=float)
    ref = np.asarray(design.reference, dtype=float)
    n = len(ff)
    x, xc = np.zeros(A.shape[0]), np.zeros(Ac.shape[0])
    y_out, torque = np.empty((n, 2)), np.empty(n)
    for k in range(n):
        v = sensor_rows @ x
        v[is_ref] = ref[k] if k < len(ref) else ref[-1]
        u = ff[k] + (Cc @ xc).item() + (Dc @ v).item()
        y_out[k], torque[k] = C_out @ x, u
        x = A @ x + B * u
        xc = Ac @ xc + Bc @ v
    t = np.arange(n) * ts
    return ModelRun(t, y_out[:, 0], y_out[:, 1], torque, ref[:n])
