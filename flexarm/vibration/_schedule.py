"""Designs that reach the floor: two-degree-of-freedom slews, the payload estimated online, a
family of designs scheduled on it, minimum-time slews."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import arm_loop
from .._checks import (
    as_signal,
    check_bool,
    check_finite,
    check_finite_positive,
    check_instance,
    check_real,
    same_length,
)
from .._progress import bar as progress_bar
from ..params import ArmParameters
from ._common import predicted_hub_trajectory
from ._design import ControllerDesign
from ._models import IdentifiedModels
from ._run import run_task
from ._task import SlewTask, bang_bang_command, shape, zv_shaper, zvd_shaper

__all__ = [
    "TAP_RATE_GAIN",
    "ScheduledDesign",
    "ScheduledFamily",
    "estimate_inertia",
    "hub_pid",
    "minimum_time_task",
    "rate_gain_limit",
    "scheduled_family",
    "two_dof_design",
]

#: The hub-rate gain (N m s/rad) the designs of this module stay below: the task's tap (1 N m
#: for 1 ms) kicks the light hub alone to ``impulse / I_hub`` = 1.7 rad/s, which the
#: tachometer reads at once; ``K_d`` times that must leave room in the 1 N m drive.
TAP_RATE_GAIN = 0.5


def rate_gain_limit(params: ArmParameters, dt: float) -> float:
    """The largest hub-rate gain a sampled loop can use: ``2 I_hub / T_s`` (N m s/rad).

    Between two samples the hub alone (inertia ``I_hub``; the beam's inertia acts through its
    stiffness, too slowly to help within a sample) sees the rate feedback as ``I_hub
    omega' = -K_d omega_k``: per sample ``omega_k+1 = (1 - K_d T_s / I_hub) omega_k``, which
    diverges when ``K_d T_s / I_hub > 2``. Payload does not move it: the hub is the hub.

    >>> round(rate_gain_limit(ArmParameters(), 1e-3), 3)
    1.172
    """
    check_instance("params", params, ArmParameters)
    ts = check_finite_positive("dt", dt)
    return 2.0 * params.hub_inertia / ts


def hub_pid(
    inertia: float,
    dt: float,
    *,
    bandwidth_hz: float = 2.0,
    damping: float = 0.7,
    rate_gain_max: float = TAP_RATE_GAIN,
    integral_ratio: float = 0.4,
):
    """A hub-angle PID with the rate from the tachometer, on the rigid-body ``inertia``.

    ``u = K_p (r - theta) + K_d ((r_k - r_k-1) / T_s - omega) + K_i xi``, ``xi+ = xi + T_s (r
    - theta)``. The rigid mode at ``bandwidth_hz`` with ``damping`` (``K_d = 2 zeta J
    omega_0``, ``K_p = J omega_0^2``), unless ``K_d`` would exceed ``rate_gain_max``: then
    ``omega_0`` is lowered until it does not. ``K_i = integral_ratio omega_0 K_p`` removes a
    steady load's hub error.

    Returns
    -------
    controller : control.StateSpace
        Inputs ``("reference", "hub_angle", "hub_velocity")``, states ``(r_k-1, xi)``.
    anti_windup_gain : numpy.ndarray
        ``(0, T_s / (T_t K_i))`` with ``T_t = 1 / omega_0``: saturated, the integral backs off.
    gains : dict
        ``kp``, ``ki``, ``kd``, ``bandwidth_hz``.
    """
    import control

    j = check_finite_positive("inertia", inertia)
    ts = check_finite_positive("dt", dt)
    w = 2 * math.pi * check_finite_positive("bandwidth_hz", bandwidth_hz)
    zeta = check_finite_positive("damping", damping)
    kd_max = check_finite_positive("rate_gain_max", rate_gain_max)
    ratio = check_finite_positive("integral_ratio", integral_ratio, allow_zero=True)
    w = min(w, kd_max / (2 * zeta * j))
    kp, kd = j * w * w, 2 * zeta * j * w
    ki = ratio * w * kp
    A = np.array([[0.0, 0.0], [0.0, 1.0]])
    B = np.array([[1.0, 0.0, 0.0], [ts, -ts, 0.0]])
    C = np.array([[-kd / ts, ki]])
    D = np.array([[kp + kd / ts, -kp, -kd]])
    ctrl = control.ss(A, B, C, D, ts)
    aw = np.array([0.0, ts * w / ki]) if ki > 0 else np.zeros(2)
    return ctrl, aw, {"kp": kp, "ki": ki, "kd": kd, "bandwidth_hz": w / (2 * math.pi)}


def _shaper(kind, frequencies, damping):
    maker = {"zv": zv_shaper, "zvd": zvd_shaper}[kind]
    sh = maker(frequencies[0], damping[0])
    for f, z in zip(frequencies[1:], damping[1:], strict=True):
        sh = sh.convolve(maker(f, z))
    return sh


def two_dof_design(
    models: IdentifiedModels | list,
    task: SlewTask | None = None,
    *,
    settings: arm_loop.LoopSettings | None = None,
    shaper: str | None = "zvd",
    weights=None,
    inertia: float | None = None,
    frequencies=None,
    pid_inertia: float | None = None,
    name: str | None = None,
    **pid,
) -> ControllerDesign:
    """A shaped slew whose hub PID tracks the hub angle the identified model predicts under it.

    The feed-forward torque is the bang-bang of ``task`` (amplitude ``angle J / (T / 2)^2``,
    ``J`` the identified inertia or ``inertia``) shaped by ``shaper`` (``"zv"``, ``"zvd"`` or
    None) at the identified modes 1-3 (or ``frequencies``). The reference is *not* the
    rigid-body trajectory: it is the hub angle the identified hub model predicts under that
    torque (:func:`flexarm.ident.free_run`), the hub's own flexible motion included (the hub
    of a flexible arm departs from the rigid trajectory; a PD that "corrects" the departure
    re-excites the modes with torque that is not shaped). The prediction is split into the
    rigid body of ``J`` (exact) and the model's flexible departure from its own rigid body,
    faded out within 0.1 s after the command (the identified rigid pair drifts slowly;
    :func:`predicted_hub_trajectory`). With a list of ``models`` and ``weights`` (summing to
    1) the flexible departures are weighted: the schedule between two grid designs.

    Parameters
    ----------
    models : IdentifiedModels or list of IdentifiedModels
        The model(s) the reference is predicted on.
    task : SlewTask, optional
        The slew (default ``SlewTask()``).
    settings : LoopSettings, optional
        The loop (sample time).
    shaper : {"zvd", "zv", None}
        The input shaper of the identified modes 1-3.
    weights : sequence of float, optional
        One per model, summing to 1 (default one model, weight 1).
    inertia : float, optional
        The rigid-body inertia the amplitude and the PID use (kg m^2); default the weighted
        models' (``1 / J`` blended as the weights blend the predictions).
    frequencies : sequence of 2 sequences, optional
        ``(frequencies_hz, damping)`` of the modes to shape; default the first model's.
    pid_inertia : float, optional
        The inertia the PID is designed on (kg m^2); default that of the amplitude. The
        heaviest arm's gives the PID that keeps its margins at every lighter payload (its
        crossover is then the lowest).
    name : str, optional
        The design's name.
    **pid
        Passed to :func:`hub_pid`.

    Returns
    -------
    ControllerDesign
        Kind ``"feedforward"``, inputs ``("reference", "hub_angle", "hub_velocity")``.
    """
    task = SlewTask() if task is None else check_instance("task", task, SlewTask)
    settings = arm_loop.LoopSettings() if settings is None else settings
    check_instance("settings", settings, arm_loop.LoopSettings)
    models = [models] if isinstance(models, IdentifiedModels) else list(models)
    for i, m in enumerate(models):
        check_instance(f"models[{i}]", m, IdentifiedModels)
    w = np.ones(1) if weights is None else as_signal("weights", weights)
    if len(w) != len(models) or np.any(w < 0) or not math.isclose(float(w.sum()), 1.0, rel_tol=1e-9):
        raise ValueError(f"weights must be {len(models)} values >= 0 summing to 1, got {w.tolist()!r}")
    if shaper not in ("zv", "zvd", None):
        raise ValueError(f"shaper must be 'zv', 'zvd' or None, got {shaper!r}")
    ts = settings.dt
    for m in models:
        if not math.isclose(m.dt, ts, rel_tol=1e-9):
            raise ValueError(f"settings.dt must equal the models' {m.dt!r} s, got {ts!r}")
    # the blend's inertia: compliances 1 / J blend as the predictions do
    j_models = 1.0 / float(sum(wi / m.inertia for wi, m in zip(w, models, strict=True)))
    j = j_models if inertia is None else check_finite_positive("inertia", inertia)
    amplitude = task.angle * j / (task.duration / 2) ** 2
    u = bang_bang_command(task, amplitude, ts)
    end = task.start + task.duration
    params = {"amplitude": amplitude, "inertia": j}
    if shaper is not None:
        fn, zn = (models[0].resonances_hz, models[0].damping) if frequencies is None else frequencies
        sh = _shaper(shaper, np.asarray(fn, dtype=float), np.asarray(zn, dtype=float))
        u = shape(u, ts, sh)
        end += float(sh.times[-1])
        params.update(shaper_length=float(sh.times[-1]))
    reference = predicted_hub_trajectory(models, w, u, ts, j, end)
    pid_j = j if pid_inertia is None else check_finite_positive("pid_inertia", pid_inertia)
    ctrl, aw, gains = hub_pid(pid_j, ts, **pid)
    params.update(gains)
    what = f"{shaper.upper()}-shaped" if shaper else "bang-bang"
    return ControllerDesign(
        name or f"{shaper or 'bang_bang'}_2dof",
        "feedforward",
        ctrl,
        ("reference", "hub_angle", "hub_velocity"),
        np.asarray(reference, dtype=float),
        u,
        end,
        aw,
        f"{what} torque; a hub PID (tachometer rate) tracks the hub angle the identified model "
        "predicts under it (two degrees of freedom)",
        params,
    )


def estimate_inertia(t, hub_angle, torque, *, start: float = 0.0, end: float | None = None, p0: float = 1e3):
    """The rigid-body inertia by recursive least squares, from the hub angle and the applied torque.

    The regressor is the rigid body's response to the applied torque, ``phi_k`` = the double
    integral (ZOH-exact) of the torque from ``start``, and the model ``theta_k - theta_start =
    (1 / J) phi_k + e_k``: one parameter, ``1 / J``. The recursion with forgetting factor 1 and
    initial covariance ``p0`` from ``1 / J = 0`` (``P_k = (1 / p0 + sum phi^2)^-1``, ``b_k =
    P_k sum phi theta``) is evaluated in closed form with cumulative sums: the same numbers as
    the per-sample update (the tests check it), a few ns a sample (benchmarks/bench_rls.py).
    A small estimator of its own, not :func:`flexarm.arx.rls`: the ARX regressors are lagged
    samples, on which the rigid-body gain is a difference of nearly equal parameters and the
    encoder's quantisation is amplified by ``1 / T_s^2``; the integrated regressor averages
    the flexible modes and the noise out instead.

    Parameters
    ----------
    t, hub_angle, torque : array_like
        Times (s, uniform), the measured hub angle (rad) and the applied torque (N m), one per
        sample.
    start, end : float
        The window (s); ``end`` defaults to the last sample.
    p0 : float
        Initial covariance of ``1 / J`` (> 0).

    Returns
    -------
    t_window : numpy.ndarray
        The times of the window.
    inertia : numpy.ndarray
        The estimate after each sample (kg m^2; inf before any excitation).
    """
    t = as_signal("t", t, min_length=2)
    th = as_signal("hub_angle", hub_angle)
    u = as_signal("torque", torque)
    same_length(t=t, hub_angle=th, torque=u)
    start = check_finite("start", start)
    end = float(t[-1]) if end is None else check_real("end", end, low=start, low_open=True)
    p0 = check_finite_positive("p0", p0)
    ts = float(t[1] - t[0])
    if not ts > 0:
        raise ValueError(f"t must be ascending, got t[1] - t[0] = {ts!r}")
    keep = (t >= start - 1e-12) & (t <= end)
    if keep.sum() < 2:
        raise ValueError(f"start and end must hold at least 2 samples, got [{start!r}, {end!r}] s")
    tw, y, uu = t[keep], th[keep] - th[keep][0], u[keep]
    omega = np.concatenate([[0.0], np.cumsum(uu[:-1]) * ts])
    phi = np.concatenate([[0.0], np.cumsum(ts * omega[:-1] + 0.5 * ts * ts * uu[:-1])])
    num = np.cumsum(phi * y)
    den = 1.0 / p0 + np.cumsum(phi * phi)
    with np.errstate(divide="ignore"):
        return tw, den / num


def minimum_time_task(
    task: SlewTask, inertia: float, torque_limit: float, *, headroom: float = 0.9, dt: float = 1e-3
) -> SlewTask:
    """The task with the shortest bang-bang that ``headroom`` times the torque limit can drive.

    ``T = 2 sqrt(angle J / (headroom tau_max))``: the floor time stretched by ``1 /
    sqrt(headroom)``, the rest of the drive left to the feedback; rounded up to an even
    number of samples, so that both halves hold the same number of samples (else the command
    leaves a net impulse and the arm drifts). A shaper (amplitudes >= 0, summing to 1) never
    raises the peak of the command, so the shaped slew respects the limit too; it only lasts
    the shaper's length longer.
    """
    import dataclasses

    check_instance("task", task, SlewTask)
    j = check_finite_positive("inertia", inertia)
    limit = check_finite_positive("torque_limit", torque_limit)
    headroom = check_real("headroom", headroom, low=0.0, high=1.0, low_open=True)
    ts = check_finite_positive("dt", dt)
    t = 2.0 * math.sqrt(task.angle * j / (headroom * limit))
    return dataclasses.replace(task, duration=2 * ts * math.ceil(t / (2 * ts) - 1e-9))


@dataclass(frozen=True)
class ScheduledFamily:
    """Models identified on a grid of payloads, and the designs scheduled on an inertia estimate.

    Attributes
    ----------
    payloads : numpy.ndarray
        The grid (kg), ascending.
    models : tuple of IdentifiedModels
        One per grid payload.
    inertias : numpy.ndarray
        Their identified rigid-body inertias (kg m^2), ascending with the payload.
    """

    payloads: np.ndarray
    models: tuple
    inertias: np.ndarray

    def __post_init__(self) -> None:
        payloads = as_signal("payloads", self.payloads, min_length=2)
        inertias = as_signal("inertias", self.inertias, min_length=2)
        n = len(payloads)
        if not isinstance(self.models, tuple) or len(self.models) != n or len(inertias) != n:
            raise ValueError(
                f"models must be a tuple of one IdentifiedModels per payload ({len(payloads)}), and inertias "
                f"one per payload, got {type(self.models).__name__} and {len(inertias)} inertias"
            )
        for i, m in enumerate(self.models):
            check_instance(f"models[{i}]", m, IdentifiedModels)
        if np.any(np.diff(payloads) <= 0) or np.any(np.diff(inertias) <= 0) or np.any(inertias <= 0):
            raise ValueError(
                f"payloads and inertias must both ascend (inertias > 0), got {payloads.tolist()!r:.60} and "
                f"{inertias.tolist()!r:.60}"
            )
        object.__setattr__(self, "payloads", payloads)
        object.__setattr__(self, "inertias", inertias)

    def payload_of(self, inertia: float) -> float:
        """The payload (kg) an inertia implies: the grid's inertias, linear in the payload
        (``J = J_0 + m L^2``), interpolated and extrapolated linearly."""
        j = check_finite_positive("inertia", inertia)
        k = int(np.clip(np.searchsorted(self.inertias, j) - 1, 0, len(self.inertias) - 2))
        j0, j1 = self.inertias[k], self.inertias[k + 1]
        p0, p1 = self.payloads[k], self.payloads[k + 1]
        return float(p0 + (j - j0) * (p1 - p0) / (j1 - j0))

    def design(
        self, inertia: float, task: SlewTask | None = None, *, settings=None, name="scheduled", **kw
    ) -> ControllerDesign:
        """The design for an estimated ``inertia``: the two grid designs around it, blended.

        With ``a`` and ``b`` the neighbouring grid models, the weight ``w`` of ``b`` blends
        their compliances, ``1 / J = (1 - w) / J_a + w / J_b``, so that the blended hub
        prediction has the estimated rigid body exactly; the modes to shape are interpolated
        linearly in ``w`` (they move smoothly with the payload); the PID uses the estimate.
        Beyond the grid the nearest design is used with the estimated inertia.
        """
        j = check_finite_positive("inertia", inertia)
        lo, hi = self.inertias[0], self.inertias[-1]
        if j <= lo or j >= hi:
            k = 0 if j <= lo else len(self.models) - 1
            models, weights = [self.models[k]], [1.0]
            freq = (self.models[k].resonances_hz, self.models[k].damping)
        else:
            k = int(np.searchsorted(self.inertias, j) - 1)
            a, b = self.models[k], self.models[k + 1]
            w = (1 / j - 1 / self.inertias[k]) / (1 / self.inertias[k + 1] - 1 / self.inertias[k])
            models, weights = [a, b], [1 - w, w]
            freq = ((1 - w) * a.resonances_hz + w * b.resonances_hz, (1 - w) * a.damping + w * b.damping)
        des = two_dof_design(
            models, task, settings=settings, weights=weights, inertia=j, frequencies=freq, name=name, **kw
        )
        des.parameters.update(payload_estimate=self.payload_of(j), inertia_estimate=j)
        return des


def scheduled_family(payloads, *, n_jobs: int = 1, progress: bool = True, **identify) -> ScheduledFamily:
    """Identify the arm at each grid payload (:func:`identified_models`, cached; in parallel
    through joblib with ``n_jobs`` workers) and return the family; ``progress`` shows a tqdm
    text bar over the grid payloads."""
    from joblib import Parallel, delayed

    from ._models import identified_models

    grid = np.sort(
        np.array(
            [check_finite_positive(f"payloads[{i}]", p, allow_zero=True) for i, p in enumerate(payloads)],
            dtype=float,
        )
    )
    if len(grid) < 2:
        raise ValueError(f"payloads must hold at least 2 grid payloads (kg), got {grid.tolist()!r}")
    progress = check_bool("progress", progress)
    with progress_bar(progress, len(grid), "grid payloads") as bar:
        if n_jobs == 1:
            done = (identified_models(payload=float(p), **identify) for p in grid)
        else:
            done = Parallel(n_jobs=n_jobs, return_as="generator")(
                delayed(identified_models)(payload=float(p), **identify) for p in grid
            )
        models = []
        for m in done:  # in the order of the grid
            models.append(m)
            bar.update()
    inertias = np.array([m.inertia for m in models])
    if np.any(np.diff(inertias) <= 0):
        raise ValueError(f"the identified inertias must grow with the payload, got {inertias.tolist()!r}")
    return ScheduledFamily(grid, tuple(models), inertias)


@dataclass(frozen=True)
class ScheduledDesign:
    """A design chosen per payload from an online estimate: first slew, estimate, design, slew.

    :meth:`for_payload` runs ``nominal`` (a fixed design) once on the arm at the true payload,
    estimates the rigid-body inertia from that first slew's measured hub angle and applied
    torque (:func:`estimate_inertia`, over the command and the ``task.window`` after it), and
    returns the ``family``'s design for the estimate (:meth:`ScheduledFamily.design`), on the
    task as given or, with ``minimum_time``, on the shortest bang-bang the estimate allows
    (:func:`minimum_time_task`). The payload itself is never given to the design.

    Attributes
    ----------
    name : str
        Its key.
    family : ScheduledFamily
        The grid of identified models.
    nominal : ControllerDesign
        The design of the first slew.
    shaper : {"zvd", "zv", None}
        The shaper of the scheduled slews.
    minimum_time : bool
        Shorten the slew to what the torque limit allows.
    headroom : float
        With ``minimum_time``: the fraction of the torque limit the feed-forward may use.
    """

    name: str
    family: ScheduledFamily
    nominal: ControllerDesign
    shaper: str | None = "zvd"
    minimum_time: bool = False
    headroom: float = 0.9

    def __post_init__(self) -> None:
        from .._checks import check_bool

        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name must be a non-empty str, got {self.name!r}")
        check_instance("family", self.family, ScheduledFamily)
        check_instance("nominal", self.nominal, ControllerDesign)
        if self.shaper not in ("zv", "zvd", None):
            raise ValueError(f"shaper must be 'zv', 'zvd' or None, got {self.shaper!r}")
        check_bool("minimum_time", self.minimum_time)
        check_real("headroom", self.headroom, low=0.0, high=1.0, low_open=True)

    def estimate(
        self, payload: float, task: SlewTask, *, damping_ratio: float = 0.01, settings=None
    ) -> float:
        """The inertia (kg m^2) estimated during the first slew at ``payload`` (kg)."""
        first = run_task(self.nominal, task, payload=payload, damping_ratio=damping_ratio, settings=settings)
        _, j = estimate_inertia(
            first.t,
            first.measured.hub_angle,
            first.torque_applied,
            start=task.start,
            end=self.nominal.command_end + task.window,
        )
        return float(j[-1])

    def for_payload(self, payload: float, task: SlewTask, *, damping_ratio: float = 0.01, settings=None):
        """``(design, task)`` at ``payload`` (kg): the scheduled design and the task it runs."""
        settings = arm_loop.LoopSettings() if settings is None else settings
        j = self.estimate(payload, task, damping_ratio=damping_ratio, settings=settings)
        if self.minimum_time:
            task = minimum_time_task(
                task, j, settings.torque_limit, headroom=self.headroom, dt=settings.dt
            )
        des = self.family.design(j, task, settings=settings, shaper=self.shaper, name=self.name)
        return des, task
