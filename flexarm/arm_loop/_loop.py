"""The loop itself: :func:`simulate` and its result."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import fd
from .._checks import (
    as_signal,
    check_bool,
    check_choice,
    check_finite,
    check_finite_positive,
    check_instance,
    check_memory,
    read_only,
)
from .._drive_kernel import law_array
from ..errors import DivergenceError
from ..params import ArmParameters
from ..pid.loops import DIVERGENCE_FACTOR
from ._controllers import loop_controller
from ._kernel import run, run_drive
from ._plant import arm_maps, fine_step
from ._settings import SENSORS, SIMULATE_METHODS, Disturbance, LoopSettings, check_names

__all__ = ["LoopResult", "Sensors", "simulate"]


@dataclass(frozen=True)
class Sensors:
    """The five sensor signals at the controller samples (read-only arrays, SI units).

    Attributes
    ----------
    hub_angle : numpy.ndarray
        ``theta`` (rad).
    hub_velocity : numpy.ndarray
        ``(theta^k - theta^k-1) / h`` (rad/s).
    tip_deflection : numpy.ndarray
        ``w(L) - L theta`` (m).
    tip_displacement : numpy.ndarray
        ``w(L)`` (m).
    tip_acceleration : numpy.ndarray
        Tip acceleration (m/s^2), see the module docstring.
    """

    hub_angle: np.ndarray
    hub_velocity: np.ndarray
    tip_deflection: np.ndarray
    tip_displacement: np.ndarray
    tip_acceleration: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        """The signal named ``name`` (one of :data:`SENSORS`)."""
        check_names("name", (name,), SENSORS)
        return getattr(self, name)


@dataclass(frozen=True)
class LoopResult:
    """What :func:`simulate` returns; arrays are read-only, SI units.

    Attributes
    ----------
    t : numpy.ndarray
        Controller sample times ``k dt`` (s).
    reference : numpy.ndarray
        The reference ``r_k`` (units of what the controller compares it with).
    clean : Sensors
        The sensor signals at ``t`` without noise.
    measured : Sensors
        The same with the sensor noise: what the controller saw.
    torque_commanded : numpy.ndarray
        Controller output plus feed-forward, before the saturation (N m).
    torque_applied : numpy.ndarray
        The motor torque, saturated at ``+-torque_limit``, held over ``[t_k, t_k+1)`` (N m).
    feedforward : numpy.ndarray
        The feed-forward torque (N m; zeros if none).
    hub_disturbance : numpy.ndarray
        Load torque on the hub (N m), added to ``torque_applied`` on the arm.
    tip_force : numpy.ndarray
        Transverse force on the tip (N).
    inputs : tuple of str
        The controller's input signals, in order (empty with the controller off).
    settings : LoopSettings
        The loop.
    params : ArmParameters
        The arm simulated.
    fd_step : float
        The fine step ``h`` (s).
    steps_per_sample : int
        ``m = dt / h``.
    friction_torque : numpy.ndarray or None
        With a nonlinear drive (``not params.is_linear``): the hub friction torque, averaged
        over each sample (N m); else None.
    motor_angle : numpy.ndarray or None
        With a gearbox (``params.motor_inertia > 0``): the motor angle on the hub side at
        ``t`` (rad); else None.
    t_fine : numpy.ndarray or None
        With ``fine_output``: the fine-step times ``i h`` (s), else None; likewise for:
    hub_angle_fine, tip_deflection_fine, tip_displacement_fine : numpy.ndarray or None
        The hub angle (rad), tip deflection and tip displacement (m) at every fine step.
    """

    t: np.ndarray
    reference: np.ndarray
    clean: Sensors
    measured: Sensors
    torque_commanded: np.ndarray
    torque_applied: np.ndarray
    feedforward: np.ndarray
    hub_disturbance: np.ndarray
    tip_force: np.ndarray
    inputs: tuple[str, ...]
    settings: LoopSettings
    params: ArmParameters
    fd_step: float
    steps_per_sample: int
    t_fine: np.ndarray | None = None
    hub_angle_fine: np.ndarray | None = None
    tip_deflection_fine: np.ndarray | None = None
    tip_displacement_fine: np.ndarray | None = None
    friction_torque: np.ndarray | None = None
    motor_angle: np.ndarray | None = None

    @property
    def saturated(self) -> np.ndarray:
        """Samples where the drive saturated (``torque_applied != torque_commanded``)."""
        return self.torque_applied != self.torque_commanded


def _per_sample(name, value, n, *, scalar_ok):
    if value is None:
        return np.zeros(n)
    if scalar_ok and np.ndim(value) == 0:
        v = check_finite(name, value)
        return np.full(n, v)
    arr = as_signal(name, value)
    if len(arr) != n:
        raise ValueError(f"{name} must hold one sample per controller sample, {n}, got {len(arr)}")
    return arr.copy()


def _peaks(*signals):
    return [float(np.max(np.abs(x))) for x in signals]


def _check_bounded(u_cmd, clean, scale, ts):
    """Raise :class:`DivergenceError` at the first sample where the commanded torque leaves
    ``DIVERGENCE_FACTOR * scale`` or a sensor is not finite. A stable loop's torque is a
    bounded response to its bounded inputs; a torque a million times the largest of them means
    an unstable loop (all of the arm's motion comes from the torques, so bounding them bounds
    it, the rigid body's polynomial drift aside)."""
    bound = DIVERGENCE_FACTOR * scale
    bad_u = ~(np.abs(u_cmd) <= bound)
    bad_y = ~np.isfinite(clean).all(axis=1)
    if not (bad_u.any() or bad_y.any()):
        return
    k = int(np.argmax(bad_u | bad_y))
    if bad_u[k]:
        value = float(u_cmd[k])
        what = (
            f"the commanded torque is {value:.3g} N m, beyond {bound:.3g} "
            f"({DIVERGENCE_FACTOR:g} times {scale:.3g} N m)"
        )
    else:
        s = int(np.argmax(~np.isfinite(clean[k])))
        value = float(clean[k, s])
        what = f"the {SENSORS[s]} is {value!r}"
    raise DivergenceError(
        f"the loop diverged at sample {k} of {len(u_cmd)} (t = {k * ts:.6g} s): {what}; the loop is "
        "unstable, or its controller winds up without bound",
        sample=k, value=value, bound=bound, partial=None,
    )  # fmt: skip


def simulate(
    controller=None,
    duration: float = 3.0,
    *,
    inputs=None,
    reference=0.0,
    feedforward=None,
    disturbance: Disturbance | None = None,
    params: ArmParameters = ArmParameters(),
    settings: LoopSettings | None = None,
    anti_windup_gain=None,
    fine_output: bool = False,
    method: str = "auto",
) -> LoopResult:
    """Run the FD arm from rest in the digital loop of :mod:`flexarm.arm_loop`.

    Parameters
    ----------
    controller : None, DiscretePID, control.StateSpace or control.TransferFunction
        ``None``: off, the torque is the feed-forward alone. A state space or transfer
        function must be discrete with ``dt == settings.dt`` and have one output, the
        torque (N m), and one input per name of ``inputs`` (a transfer function: SISO). A
        :class:`~flexarm.pid.DiscretePID` (``dt == settings.dt``) acts on
        ``reference - sensor``.
    duration : float
        Simulated time (s): ``round(duration / dt)`` controller samples, at least 1.
    inputs : tuple of str
        The controller's inputs, in order, from :data:`INPUTS` (``"reference"`` and the
        :data:`SENSORS`, in rad, rad/s, m, m, m/s^2). For a DiscretePID exactly
        ``("reference", sensor)``. None or ``()`` with the controller off.
    reference : float or array_like
        The reference ``r_k``, a constant or one finite value per sample.
    feedforward : array_like, optional
        A torque per sample (N m), added to the controller output before the saturation
        (bang-bang or input-shaped open-loop slews).
    disturbance : Disturbance, optional
        Load disturbances on the hub and the tip.
    params : ArmParameters
        The arm; its ``damping_ratio`` is the modal damping of every flexible mode.
    settings : LoopSettings, optional
        Sampling, saturation, fine step, noise and its seed, anti-windup; default
        ``LoopSettings()``.
    anti_windup_gain : array_like, optional
        ``L`` of the observer-form anti-windup of a state-space controller (one per state of
        ``control.ss(controller)``), e.g. from :func:`tracking_gain`; default:
        self-conditioning, see Notes.
    fine_output : bool
        Also return the hub angle, tip deflection and tip displacement at every fine step.
    method : {"auto", "numba", "numpy"}
        The per-sample loop: compiled by numba (``"auto"``, when numba imports) or the
        vectorised numpy reference; both give the same loop to rounding.

    Returns
    -------
    LoopResult

    Raises
    ------
    ValueError
        Naming the argument, the value received and the valid range: a fine step that does
        not divide ``dt`` or breaks the FD stability limit, a controller of another
        ``dt`` or with a non-finite matrix, an unknown or repeated input name, a non-finite
        reference, and so on.
    DivergenceError
        (an ``OverflowError``) if the loop diverges, never a silent inf or NaN: once the
        commanded torque leaves ``|u| <= 1e6 s`` (:data:`flexarm.pid.DIVERGENCE_FACTOR`, as
        :func:`flexarm.pid.closed_loop` bounds its output), ``s`` the largest of 1 N m,
        a finite ``torque_limit``, ``max|reference|``, ``max|feedforward|`` and the largest
        hub load torque (an unstable loop, or a controller that winds up without bound), or a
        sensor leaves the float range. Its ``sample``, ``value`` and ``bound`` give the first such sample.

    Notes
    -----
    Per sample ``k``: the sensors read ``y_k`` from the state, the noise is added, the
    controller computes ``u_k = C x_k + D v_k`` from ``v_k`` (its inputs: ``r_k`` and measured
    sensors), the feed-forward is added, the drive saturates it to
    ``sat(u_k) = min(max(u_k, -torque_limit), torque_limit)``, and the arm advances over the
    sample under ``sat(u_k) + d_k`` and the tip force.

    Anti-windup (``settings.anti_windup``):

    * a state-space controller runs in the *observer form*
      ``x_k+1 = A x_k + B v_k + L (sat(u_k) - u_k)``: unsaturated it is the controller itself;
      saturated, its state is corrected towards what the applied torque implies. By default
      ``L = B D' / (D D')`` (Hanus' self-conditioning; for a PI, back-calculation with
      tracking time ``T_i``) when that makes ``A - L C`` stable; otherwise a stable controller
      runs uncorrected and an unstable one needs ``anti_windup_gain``. Self-conditioning
      tracks a PID with derivative filter far too slowly (``T_t = D / K_i``, with the large
      ``K_d / T_f`` in ``D``): give it :func:`tracking_gain` instead. With
      ``torque_limit=inf`` the drive never saturates, and none is needed;
    * a DiscretePID keeps its own scheme, clamping (conditional integration): the integral
      holds while the drive saturates and the error would push it further, exactly as
      :meth:`DiscretePID.step` with ``u_limits = (-torque_limit, torque_limit)`` (its own
      ``u_limits`` must be those or None).

    With ``anti_windup=False`` the controller runs as if unsaturated (it winds up).

    Examples
    --------
    >>> import control
    >>> from flexarm import arm_loop
    >>> pd = control.ss([], [], [], [[20.0, -20.0]], 1e-3)  # tau = 20 (r - theta)
    >>> res = arm_loop.simulate(pd, 2.0, inputs=("reference", "hub_angle"), reference=0.1)
    >>> bool(abs(res.torque_applied).max() <= 1.0)
    True
    """
    check_instance("params", params, ArmParameters)
    settings = LoopSettings() if settings is None else settings
    check_instance("settings", settings, LoopSettings)
    check_choice("method", method, SIMULATE_METHODS)
    ts, limit = settings.dt, settings.torque_limit
    duration = check_finite_positive("duration", duration)
    n = round(duration / ts)
    if n < 1:
        raise ValueError(f"duration must hold at least 1 sample of {ts!r} s, got {duration!r} s")
    fine_output = check_bool("fine_output", fine_output)
    h, m = fine_step(settings, params)
    # about 40 float64 a controller sample (sensors clean and measured, noise, loads, torques),
    # 25 a fine step with fine_output
    what = f"{n} controller samples" + (f" of {m} fine steps (fine_output=True)" if fine_output else "")
    check_memory("duration", duration, 8.0 * n * (40 + (25 * m if fine_output else 0)), what)
    ctrl, inputs = loop_controller(controller, inputs, ts, limit, settings.anti_windup, anti_windup_gain)
    r = _per_sample("reference", reference, n, scalar_ok=True)
    ff = _per_sample("feedforward", feedforward, n, scalar_ok=False)
    if disturbance is None:
        disturbance = Disturbance()
    check_instance("disturbance", disturbance, Disturbance, "a Disturbance or None")
    d_hub, f_tip = disturbance.signals(n, ts)
    rng = np.random.default_rng(settings.seed)
    noise = rng.standard_normal((n, len(SENSORS))) * settings.noise.as_array()
    if not params.is_linear:
        return _simulate_drive(method, params, settings, h, m, n, ctrl, inputs, r, ff, d_hub, f_tip, noise,
                               fine_output)  # fmt: skip
    maps = arm_maps(params, settings.n_segments, h, m)
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging loop is reported below
        clean, measured, u_cmd, u_app = run(method, maps, ctrl, r, ff, d_hub, f_tip, noise, limit)
    _check_bounded(u_cmd, clean, max(1.0, limit if math.isfinite(limit) else 0.0, *_peaks(r, ff, d_hub)), ts)
    fine = {}
    if fine_output:  # the same kernel at the fine step (m = 1), replaying the applied loads
        fine_maps = arm_maps(params, settings.n_segments, h, 1)
        n_fine = n * m
        loads = (np.repeat(u_app + d_hub, m), np.repeat(f_tip, m))
        off = loop_controller(None, None, ts, limit, False, None)[0]
        zero = np.zeros(n_fine)
        y = run(method, fine_maps, off, zero, loads[0], zero, loads[1], np.zeros((n_fine, 5)), math.inf)[0]
        fine = _fine_signals(y, h)
    cols = [np.ascontiguousarray(a) for a in (*clean.T, *measured.T)]
    t = np.arange(n) * ts
    read_only(t, r, u_cmd, u_app, ff, d_hub, f_tip, *cols, *fine.values())
    return LoopResult(
        t=t, reference=r, clean=Sensors(*cols[:5]), measured=Sensors(*cols[5:]),
        torque_commanded=u_cmd, torque_applied=u_app, feedforward=ff, hub_disturbance=d_hub,
        tip_force=f_tip, inputs=inputs, settings=settings, params=params, fd_step=h,
        steps_per_sample=m, **fine,
    )  # fmt: skip


def _fine_signals(y, h):
    """The fine-step fields of :class:`LoopResult` from the sensors ``y`` read at every step."""
    return {
        "t_fine": np.arange(len(y)) * h,
        "hub_angle_fine": np.ascontiguousarray(y[:, 0]),
        "tip_deflection_fine": np.ascontiguousarray(y[:, 2]),
        "tip_displacement_fine": np.ascontiguousarray(y[:, 3]),
    }


def _simulate_drive(method, params, settings, h, m, n, ctrl, inputs, r, ff, d_hub, f_tip, noise, fine_output):
    """:func:`simulate` with the drive's nonlinearities (:mod:`flexarm.drive`)."""
    s = m if settings.drive_substeps is None else settings.drive_substeps
    if m % s:
        raise ValueError(
            f"settings.drive_substeps must divide the {m} fine steps of a sample (a divisor of {m}), got {s}"
        )
    if fine_output and s != m:
        raise ValueError(
            f"fine_output needs settings.drive_substeps = None or {m} (the drive stepped at every fine "
            f"step) with a nonlinear drive, got {s}"
        )
    sub = arm_maps(params, settings.n_segments, h, m // s)
    hub = fd.assemble(params, settings.n_segments).output_gains([0])[0]
    law = law_array(params)
    limit = settings.torque_limit
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging loop is reported below
        clean, measured, u_cmd, u_app, friction, motor = run_drive(
            method, sub, hub, ctrl, r, ff, d_hub, f_tip, noise, limit, law, s, h * (m // s)
        )
    _check_bounded(u_cmd, clean, max(1.0, limit if math.isfinite(limit) else 0.0, *_peaks(r, ff, d_hub)),
                   settings.dt)  # fmt: skip
    fine = {}
    if fine_output:  # the same kernel, a fine step a "sample", replaying the motor torque
        n_fine = n * m
        off = loop_controller(None, None, settings.dt, limit, False, None)[0]
        zero = np.zeros(n_fine)
        nolaw = law.copy()
        nolaw[7] = 0.0  # the replayed torque is already past the amplifier
        y = run_drive(method, sub, hub, off, zero, np.repeat(u_app, m), np.repeat(d_hub, m),
                      np.repeat(f_tip, m), np.zeros((n_fine, 5)), math.inf, nolaw, 1, h)[0]  # fmt: skip
        fine = _fine_signals(y, h)
    cols = [np.ascontiguousarray(a) for a in (*clean.T, *measured.T)]
    t = np.arange(n) * settings.dt
    motor = motor if params.motor_inertia > 0 else None
    extra = [a for a in (friction, motor) if a is not None]
    read_only(t, r, u_cmd, u_app, ff, d_hub, f_tip, *cols, *fine.values(), *extra)
    return LoopResult(
        t=t, reference=r, clean=Sensors(*cols[:5]), measured=Sensors(*cols[5:]),
        torque_commanded=u_cmd, torque_applied=u_app, feedforward=ff, hub_disturbance=d_hub,
        tip_force=f_tip, inputs=inputs, settings=settings, params=params, fd_step=h,
        steps_per_sample=m, friction_torque=friction, motor_angle=motor, **fine,
    )  # fmt: skip
