"""Notebook 11's friction compensation: a Coulomb plus viscous model identified on the nonlinear
arm, fed forward on a slew design's reference.

Beyond the paper. :func:`identify_friction` runs the classic constant-velocity experiment on
an arm (:func:`flexarm.arm_loop.simulate`): a stiff hub PD (5 N m/rad, 0.5 N m s/rad, stiff
enough that the hub follows a ramp at constant velocity, soft enough not to ring the beam)
tracks ramps of the hub angle at several velocities of either sign; once the motion is
steady the beam rides along undeformed and the applied hub torque (what the motor current
measures, after the amplifier) balances the friction. A least-squares fit of
``tau = F_c sign(v) + b v`` on the means over the steady part of each ramp gives the Coulomb
level ``F_c`` and the viscous coefficient ``b`` (the Stribeck term has died out at the
ramps' velocities, many times ``stribeck_velocity``).

:func:`friction_feedforward` is the compensation: ``tau_ff = F_c sign(v_ref) + b v_ref`` on
the velocity of the design's reference trajectory, added to the design's own feed-forward
torque (the loop's ``feedforward`` argument, so the controller is unchanged).
:func:`compensation_runs` runs a design with and without it and :func:`positioning_metrics`
measures settling, the final hub and tip errors and the hunting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import arm_loop
from .._checks import check_finite_positive, check_instance, read_only
from ..params import ArmParameters
from ..vibration import ControllerDesign, SlewTask, settling_time

__all__ = ["FrictionFit", "PositioningMetrics", "compensation_runs", "friction_feedforward",
           "identify_friction", "positioning_metrics"]

#: Hub angle and velocity gains (N m/rad, N m s/rad) of the constant-velocity experiment.
EXPERIMENT_GAINS = (5.0, 0.5)


@dataclass(frozen=True)
class FrictionFit:
    """What :func:`identify_friction` returns.

    Attributes
    ----------
    coulomb : float
        The identified Coulomb level ``F_c`` (N m).
    viscous : float
        The identified viscous coefficient ``b`` (N m s/rad).
    velocities, torques : numpy.ndarray
        The mean hub velocity (rad/s) and applied torque (N m) of each ramp's steady part.
    residual_rms : float
        RMS of the fit's residual over the ramps (N m).
    """

    coulomb: float
    viscous: float
    velocities: np.ndarray
    torques: np.ndarray
    residual_rms: float

    def torque(self, velocity) -> np.ndarray:
        """The model's friction torque ``F_c sign(v) + b v`` (N m) at ``velocity`` (rad/s)."""
        v = np.asarray(velocity, dtype=float)
        return self.coulomb * np.sign(v) + self.viscous * v


def identify_friction(params: ArmParameters, velocities=(0.1, 0.2, 0.4, 0.7, 1.0), *, duration: float = 3.0,
                      settle: float = 1.5, noise: arm_loop.SensorNoise | None = None,
                      seed: int = 0) -> FrictionFit:
    """Fit ``F_c sign(v) + b v`` to the steady torque of hub ramps at ``+-velocities``.

    Parameters
    ----------
    params : ArmParameters
        The arm, with its drive (:data:`flexarm.params.LAB_DRIVE`).
    velocities : sequence of float
        Ramp speeds (rad/s), each > 0, at least 2 distinct; each is run in both directions.
    duration : float
        Length of each ramp (s), > ``settle``.
    settle : float
        The start of the steady part averaged (s), > 0.
    noise : SensorNoise, optional
        The sensors' noise (default off: a noise-free record).
    seed : int
        The noise seed.

    Returns
    -------
    FrictionFit

    Raises
    ------
    ValueError
        Naming the argument, the value and the valid range.
    """
    check_instance("params", params, ArmParameters)
    v = np.asarray(velocities, dtype=float).ravel()
    if v.size < 2 or not np.all(np.isfinite(v)) or np.any(v <= 0) or np.unique(v).size < 2:
        raise ValueError(f"velocities must hold at least 2 distinct finite speeds > 0 (rad/s), "
                         f"got {v.tolist()!r}")
    duration = check_finite_positive("duration", duration)
    settle = check_finite_positive("settle", settle)
    if settle >= duration:
        raise ValueError(f"settle must lie in (0, duration) = (0, {duration!r}) s, got {settle!r}")
    if noise is None:
        noise = arm_loop.SensorNoise.off()
    check_instance("noise", noise, arm_loop.SensorNoise)
    settings = arm_loop.LoopSettings(noise=noise, seed=seed)
    import control

    kp, kd = EXPERIMENT_GAINS
    pd = control.ss([], [], [], [[kp, -kp, -kd]], settings.dt)
    n = round(duration / settings.dt)
    t = np.arange(n) * settings.dt
    steady = t >= settle
    speeds, torques = [], []
    for speed in np.concatenate([v, -v]):
        res = arm_loop.simulate(pd, duration, inputs=("reference", "hub_angle", "hub_velocity"),
                                reference=speed * t, params=params, settings=settings)
        speeds.append(np.mean(res.measured.hub_velocity[steady]))
        torques.append(np.mean(res.torque_applied[steady]))
    speeds, torques = np.array(speeds), np.array(torques)
    X = np.column_stack([np.sign(speeds), speeds])
    (coulomb, viscous), *_ = np.linalg.lstsq(X, torques, rcond=None)
    residual = torques - X @ np.array([coulomb, viscous])
    read_only(speeds, torques)
    return FrictionFit(float(coulomb), float(viscous), speeds, torques, float(np.sqrt(np.mean(residual**2))))


def friction_feedforward(reference, dt: float, fit: FrictionFit) -> np.ndarray:
    """The compensation torque ``F_c sign(v_ref) + b v_ref`` (N m) a sample, ``v_ref`` the
    reference's velocity by central differences (one-sided at the ends), ``dt`` in s."""
    check_instance("fit", fit, FrictionFit)
    dt = check_finite_positive("dt", dt)
    r = np.asarray(reference, dtype=float).ravel()
    if r.size < 2 or not np.all(np.isfinite(r)):
        raise ValueError(f"reference must hold at least 2 finite samples (rad), got {r.size} "
                         f"({'finite' if np.all(np.isfinite(r)) else 'not all finite'})")
    return fit.torque(np.gradient(r, dt))


@dataclass(frozen=True)
class PositioningMetrics:
    """What :func:`positioning_metrics` returns; SI units.

    Attributes
    ----------
    settling_time : float
        From the slew's start until the hub stays within ``task.settle_band`` of the slew
        (s); inf if it never does.
    hub_error : float
        Mean hub angle over the last ``final_window`` minus the slew angle (rad).
    tip_error : float
        Mean tip displacement ``w(L)`` over the last ``final_window`` minus ``L`` times the slew
        angle (m).
    hub_peak_to_peak : float
        Peak-to-peak hub angle over the last ``hunting_window`` (rad): hunting if not ~0.
    torque_sign_changes : int
        Sign changes of the commanded torque over the last ``hunting_window``.
    peak_torque : float
        Largest commanded torque (N m).
    final_torque : float
        Mean commanded torque over the last ``final_window`` (N m): a hub stuck off target
        holds a torque within the break-away torque, which a PID's integral unwinds slowly.
    """

    settling_time: float
    hub_error: float
    tip_error: float
    hub_peak_to_peak: float
    torque_sign_changes: int
    peak_torque: float
    final_torque: float


def positioning_metrics(result, task, length: float, *, final_window: float = 0.5,
                        hunting_window: float = 1.0) -> PositioningMetrics:
    """The metrics of :class:`PositioningMetrics` from a :class:`flexarm.arm_loop.LoopResult`
    of ``task`` (a :class:`flexarm.vibration.SlewTask`) on an arm of ``length`` (m), from
    the noise-free sensors."""
    check_instance("result", result, arm_loop.LoopResult)
    check_instance("task", task, SlewTask)
    length = check_finite_positive("length", length)
    final_window = check_finite_positive("final_window", final_window)
    hunting_window = check_finite_positive("hunting_window", hunting_window)
    t, hub = result.t, result.clean.hub_angle
    if max(final_window, hunting_window) > t[-1]:
        raise ValueError(f"final_window and hunting_window must be at most the run's {t[-1]!r} s, "
                         f"got {final_window!r} and {hunting_window!r}")
    final = t >= t[-1] - final_window
    late = t >= t[-1] - hunting_window
    u = result.torque_commanded[late]
    return PositioningMetrics(
        settling_time=float(settling_time(t, hub, task.angle, task.settle_band * task.angle, start=task.start)
                            - task.start),
        hub_error=float(np.mean(hub[final]) - task.angle),
        tip_error=float(np.mean(result.clean.tip_displacement[final]) - length * task.angle),
        hub_peak_to_peak=float(np.ptp(hub[late])),
        torque_sign_changes=int(np.count_nonzero(np.diff(np.sign(u)) != 0)),
        peak_torque=float(np.max(np.abs(result.torque_commanded))),
        final_torque=float(np.mean(result.torque_commanded[final])),
    )


def compensation_runs(design, task, params: ArmParameters, fit: FrictionFit | None, *,
                      settings: arm_loop.LoopSettings | None = None):
    """Run ``design`` (a :class:`flexarm.vibration.ControllerDesign` with a reference) on
    ``params`` for ``task.horizon``, as designed (``fit`` None) or with
    :func:`friction_feedforward` of ``fit`` added to its feed-forward; ``task``'s disturbances
    are applied. Returns the :class:`flexarm.arm_loop.LoopResult`."""
    check_instance("design", design, ControllerDesign)
    check_instance("task", task, SlewTask)
    check_instance("params", params, ArmParameters)
    if fit is not None:
        check_instance("fit", fit, FrictionFit)
    if design.controller is None or design.reference is None:
        raise ValueError(f"design must have a controller and a reference, got {design.name!r}")
    settings = arm_loop.LoopSettings() if settings is None else check_instance(
        "settings", settings, arm_loop.LoopSettings)
    ff = np.asarray(design.feedforward, dtype=float)
    if fit is not None:
        ref = np.broadcast_to(np.asarray(design.reference, dtype=float), ff.shape)
        ff = ff + friction_feedforward(ref, settings.dt, fit)
    return arm_loop.simulate(design.controller, task.horizon, inputs=design.inputs or None,
                             reference=design.reference, feedforward=ff, disturbance=task.disturbance(),
                             params=params, settings=settings, anti_windup_gain=design.anti_windup_gain)
