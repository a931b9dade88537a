"""The designs: feed-forward with a hub PD, tip PID, hub PD plus deflection rate, LQG, optimised PID."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import arm_loop
from .._checks import as_signal, check_finite_positive, check_instance, check_int, check_real
from ..params import ArmParameters
from ..pid import DiscretePID, tune_pid
from ._common import block, loop_matrix, output_rows, predicted_hub_trajectory, unit_slew
from ._models import IdentifiedModels
from ._task import SlewTask, bang_bang_command, rigid_trajectory, shape, zv_shaper, zvd_shaper

__all__ = [
    "ControllerDesign",
    "design_controllers",
    "itae",
    "lqg_design",
    "itae_torque_cost",
    "optimise_pid",
    "optimise_pid_narx",
]


# --- the designs ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ControllerDesign:
    """One controller and the slew command it runs (see :func:`design_controllers`).

    Attributes
    ----------
    name : str
        Its key.
    kind : str
        ``"open_loop"`` (feed-forward alone), ``"feedforward"`` (a shaped or bang-bang
        torque plus a hub PD holding its trajectory) or ``"feedback"``.
    controller : DiscretePID, control.StateSpace or None
        What :func:`flexarm.arm_loop.simulate` runs; None for open loop.
    inputs : tuple of str
        Its inputs, from :data:`flexarm.arm_loop.INPUTS`.
    reference : numpy.ndarray
        The reference per sample over the task's horizon (rad for hub references, m for
        tip-displacement ones).
    feedforward : numpy.ndarray
        The feed-forward torque per sample (N m).
    command_end : float
        When the slew command ends (s): the residual-vibration window starts there.
    anti_windup_gain : numpy.ndarray or None
        ``L`` for the loop's observer-form anti-windup (None: the loop's default).
    description : str
        How it was designed, in a sentence.
    parameters : dict
        Its gains and design choices (numbers).
    """

    name: str
    kind: str
    controller: object
    inputs: tuple
    reference: np.ndarray
    feedforward: np.ndarray
    command_end: float
    anti_windup_gain: np.ndarray | None
    description: str
    parameters: dict = field(default_factory=dict)


#: The hub PD's inputs: the reference, the encoder and the tachometer.
HUB_PD_INPUTS = ("reference", "hub_angle", "hub_velocity")


def _hub_pd(models, bandwidth_hz, damping):
    """``u = K_p (r - theta) + K_d ((r_k - r_k-1) / Ts - omega)``: the rigid mode at
    ``bandwidth_hz`` with ``damping`` on the identified inertia; the rate from the
    tachometer (an encoder difference amplifies its quantisation by ``K_d / Ts``), the
    reference's rate by a backward difference (state ``r_k-1``)."""
    import control

    j, ts = models.inertia, models.dt
    w = 2 * math.pi * bandwidth_hz
    kp, kd = j * w * w, 2 * damping * j * w
    ctrl = control.ss([[0.0]], [[1.0, 0.0, 0.0]], [[-kd / ts]], [[kp + kd / ts, -kp, -kd]], ts)
    return ctrl, kp, kd


def _deflection_rate(pd, gain: float, tf: float):
    """The hub PD plus ``gain`` times the filtered rate of the tip deflection (inputs
    ``HUB_PD_INPUTS + ("tip_deflection",)``)."""
    import control

    ts = pd.dt
    a, b, c, d = (np.asarray(m, dtype=float) for m in (pd.A, pd.B, pd.C, pd.D))
    n = a.shape[0]
    A = block(a, np.array([[1.0 - ts / tf]]))
    B = np.zeros((n + 1, 4))
    B[:n, :3] = b
    B[n, 3] = ts / tf
    C = np.concatenate([c[0], [-gain / tf]])[None, :]
    D = np.concatenate([d[0], [gain / tf]])[None, :]
    return control.ss(A, B, C, D, ts)


def _modal_damping(controller, inputs, models):
    """The least damping ratio of the closed-loop poles near the identified mode 1 (within
    +-50 %), and the spectral radius of the loop on the identified model."""
    ts = models.dt
    A, B = np.asarray(models.plant.A), np.asarray(models.plant.B)[:, 0]
    poles = np.linalg.eigvals(loop_matrix(controller, inputs, ts, A, B, output_rows(models)))
    rho = float(np.max(np.abs(poles)))
    s = np.log(poles[poles.imag > 0].astype(complex)) / ts
    f = np.abs(s) / (2 * np.pi)
    band = (f > 0.5 * models.resonances_hz[0]) & (f < 1.5 * models.resonances_hz[0])
    zeta = -s.real[band] / np.abs(s[band])
    return (float(zeta.min()) if zeta.size else 0.0), rho


def lqg_design(
    models: IdentifiedModels,
    *,
    tip_weight=0.03,
    deflection_weight=0.01,
    torque_weight=0.1,
    integral_weight=0.003,
    disturbance_std=0.05,
    state_noise=0.1,
    noise=None,
    tracking_time=0.05,
):
    """LQG on the identified model: ``control.dlqr`` with integral action, ``control.dlqe``.

    Parameters
    ----------
    models : IdentifiedModels
        The plant torque -> (hub angle, tip deflection) on common states.
    tip_weight, deflection_weight : float
        Bryson's rule: the tip-displacement (m) and tip-deflection (m) excursions worth one
        unit of cost.
    torque_weight : float
        The torque (N m) worth one unit of cost.
    integral_weight : float
        The integrated hub-angle error (rad s) worth one unit of cost.
    disturbance_std : float
        Standard deviation of the torque disturbance the Kalman filter assumes (N m).
    state_noise : float
        Standard deviation of a white process noise on every model state besides (model
        units): it keeps the estimator listening to the sensors, not only to the model, when
        the arm's modes move away from the identified ones. 0.1 (robustified): with 1e-3 the
        0 g design is unstable on the arm from 25 g.
    noise : SensorNoise, optional
        Sensor noise the Kalman filter assumes; default the loop's.
    tracking_time : float
        Anti-windup tracking time of the integrator (s).

    Returns
    -------
    controller : control.StateSpace
        Inputs ``("reference", "hub_angle", "tip_deflection")``, output the torque: the
        predictor-form Kalman estimate ``x+ = A x + B u + L (y - C x)``, the integral ``xi+ =
        xi + Ts (theta - r)``, and ``u = -K x - k_i xi + (K N_x + N_u) r`` with ``(N_x, N_u)``
        the model's rest state and torque at unit hub angle.
    anti_windup_gain : numpy.ndarray
        ``(B, -Ts / (T_t k_i))``: saturated, the estimator sees the applied torque and the
        integrator tracks it in ``tracking_time``.
    gains : dict
        ``K`` (with ``k_i`` last), ``L``, and the LQR and estimator poles.
    """
    import control

    check_instance("models", models, IdentifiedModels)
    for name, value in (
        ("tip_weight", tip_weight),
        ("deflection_weight", deflection_weight),
        ("torque_weight", torque_weight),
        ("integral_weight", integral_weight),
        ("disturbance_std", disturbance_std),
    ):
        check_finite_positive(name, value)
    check_finite_positive("state_noise", state_noise, allow_zero=True)
    tracking_time = check_finite_positive("tracking_time", tracking_time)
    ts = models.dt
    noise = arm_loop.SensorNoise() if noise is None else noise
    check_instance("noise", noise, arm_loop.SensorNoise)
    A, B = np.asarray(models.plant.A), np.asarray(models.plant.B)
    C = np.asarray(models.plant.C)
    n = A.shape[0]
    rows = output_rows(models)
    cw, cd, cth = rows["tip_displacement"], rows["tip_deflection"], rows["hub_angle"]
    Aa = block(A, np.ones((1, 1)))
    Aa[n, :n] = ts * cth
    Ba = np.vstack([B, [[0.0]]])
    Q = np.zeros((n + 1, n + 1))
    Q[:n, :n] = np.outer(cw, cw) / tip_weight**2 + np.outer(cd, cd) / deflection_weight**2
    Q[n, n] = 1.0 / integral_weight**2
    Q += 1e-9 * np.trace(Q) / (n + 1) * np.eye(n + 1)
    # method="scipy": with slycot installed (for hinfsyn) python-control would switch its Riccati
    # solver to slycot, which refuses a singular process noise (state_noise=0)
    K, _, lqr_poles = control.dlqr(Aa, Ba, Q, np.array([[1.0 / torque_weight**2]]), method="scipy")
    K = np.asarray(K)
    kx, ki = K[0, :n], float(K[0, n])
    QN = np.diag(np.concatenate([[disturbance_std**2], np.full(n, state_noise**2)]))
    RN = np.diag([noise.hub_angle**2, noise.tip_deflection**2])
    L, _, est_poles = control.dlqe(A, np.hstack([B, np.eye(n)]), C, QN, RN, method="scipy")
    L = np.asarray(L)
    # rest state at unit hub angle: (A - I) N_x + B N_u = 0, C_theta N_x = 1
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n], M[n, :n] = A - np.eye(n), B[:, 0], cth
    sol = np.linalg.lstsq(M, np.concatenate([np.zeros(n), [1.0]]), rcond=None)[0]
    nx, nu = sol[:n], float(sol[n])
    kr = float(kx @ nx + nu)
    Ac = np.zeros((n + 1, n + 1))
    Ac[:n, :n] = A - B @ kx[None, :] - L @ C
    Ac[:n, n] = -B[:, 0] * ki
    Ac[n, n] = 1.0
    Bc = np.zeros((n + 1, 3))
    Bc[:n, 0] = B[:, 0] * kr
    Bc[:n, 1:] = L
    Bc[n, 0], Bc[n, 1] = -ts, ts
    Cc = np.concatenate([-kx, [-ki]])[None, :]
    Dc = np.array([[kr, 0.0, 0.0]])
    ctrl = control.ss(Ac, Bc, Cc, Dc, ts)
    aw = np.concatenate([B[:, 0], [-ts / (tracking_time * ki)]])
    gains = {
        "K": K[0],
        "L": L,
        "lqr_poles": np.asarray(lqr_poles),
        "estimator_poles": np.asarray(est_poles),
        "reference_gain": kr,
    }
    return ctrl, aw, gains


def itae(t, error) -> float:
    """The integral of time times absolute error, ``sum_k t_k |e_k| Ts`` (rectangles)."""
    t = as_signal("t", t, min_length=2)
    e = as_signal("error", error, min_length=2)
    if len(t) != len(e):
        raise ValueError(f"t and error must have the same length, got {len(t)} and {len(e)}")
    return float(np.sum(t * np.abs(e)) * (t[1] - t[0]))


def itae_torque_cost(torque_penalty: float = 1.0):
    """The optimisers' default cost: ``ITAE(e) + torque_penalty sum u_k^2 T_s``.

    Returns ``cost(t, error, torque)``, with ``error`` the tracking error normalised by the
    reference's largest magnitude and ``torque`` the full-scale torque (N m): the form
    :func:`optimise_pid` calls a cost in.
    """
    penalty = check_finite_positive("torque_penalty", torque_penalty, allow_zero=True)

    def cost(t, error, torque):
        return itae(t, error) + penalty * float(np.sum(torque**2) * (t[1] - t[0]))

    return cost


def optimise_pid(
    plant,
    reference,
    start: DiscretePID,
    *,
    cost=None,
    torque_limit=1.0,
    torque_penalty=1.0,
    max_sensitivity=2.0,
    search_factor=None,
    output_range=None,
    max_evaluations=150,
    seed=0,
):
    """A PID tuned by simulating its loop on a model: Nelder-Mead on a cost, the cost a parameter.

    The one PID optimiser of :mod:`flexarm.vibration`, for a linear model or a NARX network.
    The loop of :func:`flexarm.pid.closed_loop` around ``plant`` from rest, with the drive's
    saturation; the search is Nelder-Mead (:func:`scipy.optimize.minimize`, seeded initial
    simplex) on ``log |gain|`` (signs kept) and ``log T_f``.

    * ``plant`` a **linear model** (``control.StateSpace``, SISO, discrete): designs unstable on
      it, or whose ``max |1 / (1 + C G)|`` exceeds ``max_sensitivity``, are rejected (cost
      ``1e6 (1 + rho + M_s)``): robustness the cost alone ignores.
    * ``plant`` a **NARX network** (:class:`flexarm.narx.NARXModel`): it has no poles or
      frequency response, so only a trial whose output leaves ``10 max|r|`` (diverges) loses
      (cost ``1e6``); the search is bounded to ``search_factor`` (default 30) around the
      start's gains; ``output_range`` (the largest ``|y|`` the network was fitted on) scales a
      larger reference, the torque limit with it, down into the network's range (a PID loop
      around a linear plant is the same loop at any scale) and the torque back up for the cost.

    Parameters
    ----------
    plant : control.StateSpace or flexarm.narx.NARXModel
        The model the loop is simulated on.
    reference : array_like
        The reference per sample.
    start : DiscretePID
        The starting gains and the sample time.
    cost : callable, optional
        ``cost(t, error, torque) -> float``: ``error`` the tracking error normalised by ``max
        |r|``, ``torque`` the full-scale torque (N m). Default :func:`itae_torque_cost` of
        ``torque_penalty``.
    torque_limit : float
        The drive's saturation in the simulation (N m), > 0.
    torque_penalty : float
        The default cost's weight of ``sum u_k^2 Ts`` (per N^2 m^2 s), >= 0.
    max_sensitivity : float
        Linear models: the bound on ``M_s`` (2: 6 dB), > 1.
    search_factor : float, optional
        Bound of the search: each gain within ``[g0 / f, g0 f]`` (> 1); default None (free) on a
        linear model, 30 on a network.
    output_range : float, optional
        Networks: see above (> 0); None, the reference as given.
    max_evaluations : int
        Bound on the cost evaluations (``maxfev``), >= 4.
    seed : int
        Seed of the initial simplex's perturbation (deterministic).

    Returns
    -------
    pid : DiscretePID
        The best controller found (unsaturated: the loop it runs in saturates).
    history : numpy.ndarray
        The cost of every evaluation, in order (entry 0: the start).
    """
    import control
    from scipy import optimize

    from ..errors import DivergenceError
    from ..narx import NARXModel
    from ..pid import closed_loop, closed_loop_poles

    check_instance("start", start, DiscretePID)
    network = isinstance(plant, NARXModel)
    if not network:
        check_instance("plant", plant, control.StateSpace, "control.StateSpace or a NARXModel")
        if (plant.ninputs, plant.noutputs) != (1, 1):
            raise ValueError(f"plant must be SISO, got {plant.ninputs} inputs and {plant.noutputs} outputs")
    r = as_signal("reference", reference, min_length=2 if network else 1)
    torque_limit = check_real("torque_limit", torque_limit, low=0.0, low_open=True)
    torque_penalty = check_finite_positive("torque_penalty", torque_penalty, allow_zero=True)
    max_sensitivity = check_real("max_sensitivity", max_sensitivity, low=1.0, low_open=True)
    if search_factor is None and network:
        search_factor = 30.0
    if search_factor is not None:
        search_factor = check_finite_positive("search_factor", search_factor)
        if search_factor <= 1.0:
            raise ValueError(f"search_factor must be > 1, got {search_factor!r}")
    max_evaluations = check_int("max_evaluations", max_evaluations, low=4)
    seed = check_int("seed", seed, low=0)
    cost_fn = itae_torque_cost(torque_penalty) if cost is None else cost
    if not callable(cost_fn):
        raise ValueError(f"cost must be a callable cost(t, error, torque), got {type(cost).__name__}")
    ts = start.dt
    t = np.arange(len(r)) * ts
    scale = float(np.max(np.abs(r))) or 1.0
    k = 1.0  # the simulation's scale
    if output_range is not None:
        k = min(1.0, check_finite_positive("output_range", output_range) / scale)
        r, scale, torque_limit = k * r, k * scale, k * torque_limit
    g0 = np.array([start.kp, start.ki, start.kd])
    signs = np.sign(g0) + (g0 == 0)
    tf0 = max(start.tf, 0.6 * ts) if network else start.tf
    x0 = np.log(np.r_[np.maximum(np.abs(g0), 1e-6), tf0])
    bounds = None
    if search_factor is not None:
        span = math.log(search_factor)
        bounds = [(x - span, x + span) for x in x0]
        bounds[3] = (max(bounds[3][0], math.log(0.6 * ts)), bounds[3][1])
    history = []

    def build(x, limits=True):
        g = signs * np.exp(x[:3])
        return DiscretePID(
            g[0],
            g[1],
            g[2],
            dt=ts,
            tf=max(float(np.exp(x[3])), 0.6 * ts),
            u_limits=(-torque_limit, torque_limit) if limits else None,
        )

    if not network:
        from ._common import frequency_response

        omega = np.logspace(np.log10(2 * np.pi * 0.05), np.log10(np.pi / ts * 0.999), 2000)
        g_w = frequency_response(plant.A, plant.B, plant.C, plant.D, ts, omega)[:, 0, 0]

    def simulated(pid):
        if network:
            try:
                return closed_loop(plant, pid, r, bound=10.0 * scale)
            except DivergenceError:  # an unstable trial loop just loses
                return None
        rho = float(np.max(np.abs(closed_loop_poles(plant, pid))))
        ms = float(np.max(np.abs(1.0 / (1.0 + pid.frequency_response(omega) * g_w))))
        if rho >= 1.0 or ms > max_sensitivity:
            return 1e6 * (1 + rho + ms)
        try:
            return closed_loop(plant, pid, r, method="stepwise")
        except DivergenceError:  # a diverging trial just loses
            return None

    def objective(x):
        res = simulated(build(x))
        if res is None:
            value = 1e6
        elif isinstance(res, float):
            value = res
        else:
            value = float(cost_fn(t, (r - res.y) / scale, res.u / k))
            value = value if math.isfinite(value) else 1e6
        history.append(value)
        return value

    rng = np.random.default_rng(seed)
    simplex = np.vstack([x0, x0 + np.diag(0.3 + 0.1 * rng.random(4))])
    if bounds is not None:
        simplex = np.clip(simplex, [b[0] for b in bounds], [b[1] for b in bounds])
    sol = optimize.minimize(
        objective,
        x0,
        method="Nelder-Mead",
        bounds=bounds,
        options={"maxfev": max_evaluations, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-6},
    )
    best = build(sol.x if sol.fun <= history[0] else x0, limits=False)
    return best, np.array(history)


def optimise_pid_narx(network, reference, start: DiscretePID, **kw):
    """:func:`optimise_pid` on a NARX network (``network`` a :class:`flexarm.narx.NARXModel`).

    The same optimiser and cost (see there: the search bounded by ``search_factor``, the
    reference scaled into ``output_range``, a diverging trial losing); kept by this name for
    the network's case. A ``network.dt`` is checked against ``start.dt``.
    """
    from ..narx import NARXModel

    if not isinstance(network, NARXModel):
        raise ValueError(f"network must be a NARXModel, got {type(network).__name__}")
    if not isinstance(start, DiscretePID):
        raise ValueError(f"start must be a DiscretePID, got {type(start).__name__}")
    kw.setdefault("search_factor", 30.0)
    return optimise_pid(network, reference, start, **kw)


def _tune_tip_pid(models, phase_margins=(60.0, 50.0, 45.0, 40.0, 35.0, 30.0)):
    """tune_pid on the identified tip-displacement model: the first phase margin it meets."""
    errors = []
    for form in ("PID", "PD"):
        for pm in phase_margins:
            try:
                return tune_pid(models.tip_displacement, phase_margin=pm, form=form), form, pm, errors
            except ValueError as exc:
                errors.append(f"{form} {pm:g} deg: {exc}")
    return None, None, None, errors


def design_controllers(
    models: IdentifiedModels,
    task: SlewTask | None = None,
    *,
    settings: arm_loop.LoopSettings | None = None,
    pd_bandwidth_hz: float = 2.0,
    pd_damping: float = 0.7,
    derivative_filter: float = 5e-3,
    optimiser_evaluations: int = 150,
    narx=None,
) -> dict:
    """Every controller of notebook 10, designed on the identified models alone.

    Parameters
    ----------
    models : IdentifiedModels
        From :func:`identified_models` (the arm at 0 g).
    task : SlewTask, optional
        The manoeuvre (default ``SlewTask()``): its bang-bang torque is scaled so that the
        identified hub model turns by ``task.angle`` (:func:`rigid_trajectory` with the
        identified inertia).
    settings : LoopSettings, optional
        The loop (sample time, torque limit, noise the LQG assumes).
    pd_bandwidth_hz, pd_damping : float
        The hub PD's rigid-body mode on the identified inertia (Hz, ratio).
    derivative_filter : float
        Time constant of the tip-deflection rate's filter (s).
    optimiser_evaluations : int
        Bound on :func:`optimise_pid`'s (and :func:`optimise_pid_narx`'s) cost evaluations.
    narx : IdentifiedNARX, optional
        A network of torque -> tip displacement (:func:`identified_narx`): adds
        ``"pid_narx"``, the PID tuned by :func:`optimise_pid_narx` on it from ``pid_tip``'s
        gains.

    Returns
    -------
    dict
        Name -> :class:`ControllerDesign`: ``"bang_bang"`` (open loop, the uncontrolled
        slew), ``"bang_bang_pd"``, ``"zv_pd"`` and ``"zvd_pd"`` (feed-forward with the hub
        PD), and the :data:`FEEDBACK` designs ``"pid_tip"``, ``"pd_deflection_rate"``, ``"lqg"``,
        ``"pid_optimised"`` and, with ``narx``, ``"pid_narx"``, which track the bang-bang's
        rigid-body trajectory by feedback alone. ``"pid_tip"``, ``"pid_optimised"`` and
        ``"pid_narx"`` are left out when :func:`tune_pid`
        finds no design (the ``errors`` are then in ``designs["bang_bang"].parameters``).
    """
    check_instance("models", models, IdentifiedModels)
    task = SlewTask() if task is None else check_instance("task", task, SlewTask)
    settings = arm_loop.LoopSettings() if settings is None else settings
    check_instance("settings", settings, arm_loop.LoopSettings)
    for name, value in (
        ("pd_bandwidth_hz", pd_bandwidth_hz),
        ("pd_damping", pd_damping),
        ("derivative_filter", derivative_filter),
    ):
        check_finite_positive(name, value)
    optimiser_evaluations = check_int("optimiser_evaluations", optimiser_evaluations, low=4)
    ts = settings.dt
    if not math.isclose(ts, models.dt, rel_tol=1e-9):
        raise ValueError(f"settings.dt must equal the models' {models.dt!r} s, got {ts!r}")
    unit_angle, _ = unit_slew(models.hub_angle, ts)
    amplitude = task.angle / unit_angle
    j = models.inertia
    length = ArmParameters(payload=models.payload).length
    u_bb = bang_bang_command(task, amplitude, ts)
    theta_r = rigid_trajectory(u_bb, ts, j)
    end = task.start + task.duration
    designs = {}
    zero = np.zeros(len(u_bb))
    tune_tip, form, pm, errors = _tune_tip_pid(models)
    designs["bang_bang"] = ControllerDesign(
        "bang_bang",
        "open_loop",
        None,
        (),
        theta_r,
        u_bb,
        end,
        None,
        "the paper's bang-bang torque, open loop: the uncontrolled slew",
        {"amplitude": amplitude, "inertia": j, "tip_pid_errors": errors},
    )
    pd, kp, kd = _hub_pd(models, pd_bandwidth_hz, pd_damping)
    pd_par = {"kp": kp, "kd": kd, "bandwidth_hz": pd_bandwidth_hz}
    hub = HUB_PD_INPUTS
    # two degrees of freedom: the PD tracks the hub angle the identified model predicts under
    # the feed-forward torque, not the rigid-body trajectory (whose "correction" re-excites the modes)
    designs["bang_bang_pd"] = ControllerDesign(
        "bang_bang_pd",
        "feedforward",
        pd,
        hub,
        predicted_hub_trajectory([models], [1.0], u_bb, ts, j, end),
        u_bb,
        end,
        np.zeros(1),  # no integrator: nothing winds up (the default would corrupt r_k-1)
        "bang-bang torque plus a hub-angle PD tracking the hub angle the identified model predicts under it",
        pd_par,
    )
    fn, zn = models.resonances_hz, models.damping
    for kind, maker in (("zv", zv_shaper), ("zvd", zvd_shaper)):
        sh = maker(fn[0], zn[0])
        for f, z in zip(fn[1:], zn[1:], strict=True):
            sh = sh.convolve(maker(f, z))
        u = shape(u_bb, ts, sh)
        designs[f"{kind}_pd"] = ControllerDesign(
            f"{kind}_pd",
            "feedforward",
            pd,
            hub,
            predicted_hub_trajectory([models], [1.0], u, ts, j, end + float(sh.times[-1])),
            u,
            end + float(sh.times[-1]),
            np.zeros(1),
            f"bang-bang torque shaped by {kind.upper()} shapers of the identified modes 1-3, plus the hub PD "
            "tracking the model's hub prediction",
            {**pd_par, "shaper_times": sh.times, "shaper_amplitudes": sh.amplitudes,
             "shaper_length": float(sh.times[-1])},
        )
    if tune_tip is not None:
        designs["pid_tip"] = ControllerDesign(
            "pid_tip",
            "feedback",
            tune_tip.controller,
            ("reference", "tip_displacement"),
            length * theta_r,
            zero,
            end,
            None,
            f"tune_pid ({form}, {pm:g} deg phase margin) on the identified tip-displacement model",
            {
                "kp": tune_tip.controller.kp,
                "ki": tune_tip.controller.ki,
                "kd": tune_tip.controller.kd,
                "tf": tune_tip.controller.tf,
                "phase_margin": pm,
                "form": form,
            },
        )
    # the hub PD plus the filtered tip-deflection rate, gain for the best modal damping
    col_inputs = (*HUB_PD_INPUTS, "tip_deflection")
    # the gain (N m s/m) that damps mode 1 best with the loop on the identified model stable
    # (or, if the hub PD alone is not, without moving its least stable pole outwards)
    zeta0, rho0 = _modal_damping(_deflection_rate(pd, 0.0, derivative_filter), col_inputs, models)
    bound = max(rho0, 1.0 - 1e-9)
    best = (zeta0, 0.0)
    for g in np.concatenate([-np.logspace(-3, 1, 41), np.logspace(-3, 1, 41)]):
        zeta, rho = _modal_damping(_deflection_rate(pd, g, derivative_filter), col_inputs, models)
        if rho <= bound and zeta > best[0]:
            best = (zeta, g)
    col = _deflection_rate(pd, best[1], derivative_filter)
    # named for what it feeds back: the tip deflection is not collocated with the hub torque
    designs["pd_deflection_rate"] = ControllerDesign(
        "pd_deflection_rate",
        "feedback",
        col,
        col_inputs,
        theta_r,
        zero,
        end,
        np.zeros(2),  # no integrator: nothing winds up
        "hub PD plus tip-deflection-rate feedback, its gain chosen for the best damping of the "
        "identified modes 1-3 in the loop on the identified model",
        {**pd_par, "deflection_rate_gain": best[1], "model_damping": best[0]},
    )
    lqg, aw, gains = lqg_design(models, noise=settings.noise)
    designs["lqg"] = ControllerDesign(
        "lqg",
        "feedback",
        lqg,
        ("reference", "hub_angle", "tip_deflection"),
        theta_r,
        zero,
        end,
        aw,
        "dlqr with integral action and reference feed-forward, and a dlqe Kalman predictor, on the "
        "identified model",
        {"K": gains["K"], "reference_gain": gains["reference_gain"]},
    )
    if tune_tip is not None:
        pid, history = optimise_pid(
            models.tip_displacement,
            length * theta_r[: round(task.step_time / ts)],
            tune_tip.controller,
            torque_limit=settings.torque_limit,
            max_evaluations=optimiser_evaluations,
        )
        designs["pid_optimised"] = ControllerDesign(
            "pid_optimised",
            "feedback",
            pid,
            ("reference", "tip_displacement"),
            length * theta_r,
            zero,
            end,
            None,
            "a PID on the tip displacement tuned by Nelder-Mead on ITAE plus a torque penalty, "
            "simulated on the identified linear model",
            {
                "kp": pid.kp,
                "ki": pid.ki,
                "kd": pid.kd,
                "tf": pid.tf,
                "cost_start": float(history[0]),
                "cost_best": float(history.min()),
                "evaluations": len(history),
            },
        )
    if tune_tip is not None and narx is not None:
        pid, history = optimise_pid_narx(
            narx.network,
            length * theta_r[: round(task.step_time / ts)],
            tune_tip.controller,
            torque_limit=settings.torque_limit,
            output_range=narx.output_range,
            max_evaluations=optimiser_evaluations,
        )
        designs["pid_narx"] = ControllerDesign(
            "pid_narx",
            "feedback",
            pid,
            ("reference", "tip_displacement"),
            length * theta_r,
            zero,
            end,
            None,
            "a PID on the tip displacement tuned by bounded Nelder-Mead on ITAE plus a torque penalty, "
            "simulated on the NARX network of the tip displacement (parallel mode)",
            {
                "kp": pid.kp,
                "ki": pid.ki,
                "kd": pid.kd,
                "tf": pid.tf,
                "cost_start": float(history[0]),
                "cost_best": float(history.min()),
                "evaluations": len(history),
            },
        )
    return designs
