"""Active vibration control of the FD arm, designed on identified models (issue 13).

Beyond the paper. Every controller here is designed on the *identified* models of notebook
09 (:func:`identified_models`: lab records of the damped FD arm, N4SID started OE state
spaces at 1 kHz), never on the FD arm's own matrices, and is then run on the FD arm in the
digital loop of :mod:`flexarm.arm_loop` (ZOH, saturation at ``torque_limit``, noisy sensors):

* **Feed-forward** (:func:`zv_shaper`, :func:`zvd_shaper`, :func:`shape`,
  :func:`bang_bang_command`): the paper's bang-bang torque, and the same torque shaped by ZV
  and ZVD shapers of the identified modes 1-3; a hub-angle PD holds the rigid-body
  trajectory of the command (an open-loop rest-to-rest slew needs an exact profile).
* **Feedback** (:func:`design_controllers`): a PID on the tip displacement by
  :func:`flexarm.pid.tune_pid`; collocated hub-angle PD plus tip-deflection-rate feedback;
  LQG (``control.dlqr`` and ``control.dlqe``) with integral action and reference
  feed-forward; and a PID tuned by simulation-based optimisation (:func:`optimise_pid`,
  ITAE plus a torque penalty).
* **The task and its metrics** (:class:`SlewTask`, :func:`run_task`, :func:`slew_metrics`,
  :func:`evaluate`): a 0.5 rad rest-to-rest slew, then a hub torque step and impulse.

All signals in SI units: torque in N m, angles in rad, displacements in m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from . import arm_loop, experiment, ident
from ._checks import as_signal, check_finite_positive, check_int, check_real
from .params import ArmParameters
from .pid import DiscretePID, tune_pid
from .validation import fit_percent

__all__ = [
    "FEEDBACK",
    "PAYLOADS",
    "ControllerDesign",
    "IdentifiedModels",
    "Shaper",
    "SlewMetrics",
    "SlewTask",
    "bang_bang_command",
    "closed_loop_spectral_radius",
    "design_controllers",
    "evaluate",
    "export_controllers",
    "identified_models",
    "itae",
    "lqg_design",
    "loop_margins",
    "optimise_pid",
    "residual_vibration",
    "rigid_trajectory",
    "run_task",
    "settling_time",
    "shape",
    "slew_metrics",
    "spectrum",
    "zv_shaper",
    "zvd_shaper",
]

#: Tip payloads of the robustness study (kg): 0, 25, 50 and 100 g.
PAYLOADS = (0.0, 0.025, 0.05, 0.1)

#: The feedback designs of :func:`design_controllers` (the rest are feed-forward).
FEEDBACK = ("pid_tip", "collocated", "lqg", "pid_optimised")

#: The plant outputs of the identified MIMO model, in order.
MODEL_OUTPUTS = ("hub_angle", "tip_deflection")


# --- identification ------------------------------------------------------------------------


@dataclass(frozen=True)
class IdentifiedModels:
    """The models the controllers are designed on (:func:`identified_models`).

    Attributes
    ----------
    hub_angle : control.StateSpace
        Torque (N m) -> hub angle (rad), OE started from N4SID, ``dt = sample_time``.
    tip_deflection : control.StateSpace
        Torque -> tip deflection ``w(L) - L theta`` (m), likewise.
    tip_displacement : control.StateSpace
        Torque -> tip displacement ``w(L) = deflection + L theta`` (m): the two models above
        combined by the sensors' definition (a direct N4SID of the tip displacement, whose
        rigid-body drift dominates the record, fits its validation record by under 10 %).
    plant : control.StateSpace
        Torque -> ``(hub_angle, tip_deflection)``: the two models side by side (block
        diagonal; each output keeps its own copy of the modes).
    resonances_hz : numpy.ndarray
        The first three resonances of the tip-deflection model (Hz).
    damping : numpy.ndarray
        Their damping ratios.
    inertia : float
        The rigid-body inertia the identified hub model implies (kg m^2), from its response to
        a bang-bang torque (see :func:`rigid_trajectory`).
    fit_percent : dict
        Output -> free-run fit (%) on the chirp and the bang-bang validation records.
    sample_time, damping_ratio, snr_db, payload : float
        The experiment: sampling period (s), the arm's modal damping, SNR (dB), payload (kg).
    order : int
        State dimension of each SISO model.
    """

    hub_angle: object
    tip_deflection: object
    tip_displacement: object
    plant: object
    resonances_hz: np.ndarray
    damping: np.ndarray
    inertia: float
    fit_percent: dict
    sample_time: float
    damping_ratio: float
    snr_db: float
    payload: float
    order: int


def identified_models(
    *,
    sample_time: float = 1e-3,
    payload: float = 0.0,
    damping_ratio: float = 0.01,
    snr_db: float = 40.0,
    order: int = 8,
    block_rows: int = 50,
) -> IdentifiedModels:
    """Identify the arm from lab records, as notebook 09 does (cached, deterministic).

    Estimation on a 20 s PRBS (seed 0), validation on a 10 s chirp (seed 1) and a 10 s
    bang-bang (seed 2), each from :func:`flexarm.experiment.identification_record` (the arm
    under a weak stabilising hub PD, the applied torque as input). Hub angle and tip
    deflection are each identified by :func:`flexarm.ident.n4sid` of ``order`` and refined by
    :func:`flexarm.ident.oe`.

    Parameters
    ----------
    sample_time : float
        Sampling period (s).
    payload : float
        Tip mass of the arm in the experiment (kg), >= 0.
    damping_ratio : float
        Modal damping of the arm, in [0, 1).
    snr_db : float
        Output SNR of the records (dB).
    order : int
        State dimension of each SISO model, >= 4.
    block_rows : int
        N4SID's Hankel horizon (samples): the arm needs about 50 at 1 ms.

    Returns
    -------
    IdentifiedModels

    Raises
    ------
    ValueError
        Naming the argument, the value received and the valid range.
    """
    ts = check_finite_positive("sample_time", sample_time)
    payload = check_finite_positive("payload", payload, allow_zero=True)
    zeta = check_real("damping_ratio", damping_ratio, low=0.0, high=1.0, high_open=True)
    snr = check_real("snr_db", snr_db)
    order = check_int("order", order, low=4)
    block_rows = check_int("block_rows", block_rows, low=order)
    return _identified(ts, payload, zeta, snr, order, block_rows)


#: Bumped whenever :func:`identified_models` changes how it builds its models.
_MODELS_VERSION = 2


def _cache_key(*args) -> str:
    """A hash of the arguments and of the code that turns them into models."""
    import hashlib
    import inspect

    h = hashlib.sha256(repr((_MODELS_VERSION, *args)).encode())
    for mod in (experiment, ident):
        h.update(inspect.getsource(mod).encode())
    return h.hexdigest()[:16]


def _estimate(ts, payload, zeta, snr, order, block_rows):
    """The SISO models and their validation fits, from the disk cache when it holds them."""
    import json

    from . import paths

    path = paths.CACHE / f"vibration_models_{_cache_key(ts, payload, zeta, snr, order, block_rows)}.npz"
    if path.exists():
        with np.load(path, allow_pickle=False) as z:
            mats = {k: z[k] for k in z.files if k != "fits"}
            fits = json.loads(str(z["fits"]))
        return mats, fits
    kw = dict(sample_time=ts, payload=payload, damping_ratio=zeta, snr_db=snr)
    mats, fits = {}, {}
    recs = {}
    for out in MODEL_OUTPUTS:
        est = experiment.identification_record("prbs", 20.0, seed=0, output=out, **kw)
        recs[out] = est
        vals = [experiment.identification_record(e, 10.0, seed=s, output=out, **kw)
                for e, s in (("chirp", 1), ("bang_bang", 2))]  # fmt: skip
        n4 = ident.n4sid(est.u, est.y, ts, order, block_rows=block_rows)
        refined = ident.oe(est.u, est.y, ts, init=n4)
        chirp = vals[0]
        fit_n4, fit_oe = (fit_percent(chirp.y, ident.simulate(m, chirp.u)) for m in (n4, refined))
        model = refined if fit_oe >= fit_n4 else n4  # by the validation free-run fit, as notebook 09
        for k in "ABCD":
            mats[f"{out}_{k}"] = np.asarray(getattr(model, k), dtype=float)
        fits[out] = {v.excitation: float(fit_percent(v.y, ident.simulate(model, v.u))) for v in vals}
    # the tip deflection on the hub model's states (a common-pole, minimal MIMO model)
    A, B = mats["hub_angle_A"], mats["hub_angle_B"][:, 0]
    est = recs["tip_deflection"]
    c, *_ = np.linalg.lstsq(_states(A, B, est.u), est.y, rcond=None)
    mats["common_C"] = c
    vals = [experiment.identification_record(e, 10.0, seed=s, output="tip_deflection", **kw)
            for e, s in (("chirp", 1), ("bang_bang", 2))]  # fmt: skip
    fits["tip_deflection_common"] = {v.excitation: float(fit_percent(v.y, _states(A, B, v.u) @ c)) for v in vals}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, fits=np.array(json.dumps(fits)), **mats)
    tmp.replace(path)
    return mats, fits


def _states(A, B, u):
    """The state sequence ``x_k`` of ``x+ = A x + B u`` from rest (one row per sample)."""
    from scipy import signal

    n = A.shape[0]
    sys_ = signal.dlti(A, B[:, None], np.eye(n), np.zeros((n, 1)), dt=1.0)
    return signal.dlsim(sys_, np.asarray(u, dtype=float))[1]


@lru_cache(maxsize=8)
def _identified(ts, payload, zeta, snr, order, block_rows):
    import control

    mats, fits = _estimate(ts, payload, zeta, snr, order, block_rows)
    ss = {out: control.ss(*(mats[f"{out}_{k}"] for k in "ABCD"), ts) for out in MODEL_OUTPUTS}
    g_th, g_d = ss["hub_angle"], ss["tip_deflection"]
    length = ArmParameters(payload=payload).length
    A, B, c_th = mats["hub_angle_A"], mats["hub_angle_B"], mats["hub_angle_C"]
    c_d = mats["common_C"][None, :]
    plant = control.ss(A, B, np.vstack([c_th, c_d]), np.zeros((2, 1)), ts,
                       inputs=["torque"], outputs=list(MODEL_OUTPUTS))  # fmt: skip
    g_w = control.ss(A, B, c_d + length * c_th, [[0.0]], ts)
    fn, zn = ident.resonances(g_d, max_hz=0.4 / ts)
    _, inertia = _unit_slew(g_th, ts)
    return IdentifiedModels(
        hub_angle=g_th, tip_deflection=g_d, tip_displacement=g_w, plant=plant,
        resonances_hz=fn[:3].copy(), damping=zn[:3].copy(), inertia=inertia, fit_percent=fits,
        sample_time=ts, damping_ratio=zeta, snr_db=snr, payload=payload, order=order,
    )  # fmt: skip


def _block(a, b):
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    out = np.zeros((a.shape[0] + b.shape[0], a.shape[1] + b.shape[1]))
    out[: a.shape[0], : a.shape[1]] = a
    out[a.shape[0] :, a.shape[1] :] = b
    return out


# --- the task: slew command, shapers ------------------------------------------------------


@dataclass(frozen=True)
class SlewTask:
    """The test manoeuvre: a rest-to-rest slew, then hub torque disturbances.

    Raises
    ------
    ValueError
        Naming the field, the value and the valid range.
    """

    angle: float = 0.5  # slew angle (rad)
    start: float = 0.1  # the slew command starts (s)
    duration: float = 0.6  # bang-bang length: accelerate half, brake half (s), as the paper's 0.3 + 0.3
    step: float = 0.1  # hub load-torque step (N m)
    step_time: float = 3.5  # (s)
    impulse: float = 0.001  # hub load-torque impulse (N m s): a light tap (1 N m for 1 ms)
    impulse_time: float = 5.0  # (s)
    horizon: float = 6.5  # simulated time (s)
    window: float = 2.0  # residual-vibration window after the slew (s)
    settle_band: float = 0.02  # settling band, a fraction of the slew

    def __post_init__(self) -> None:
        for name in ("angle", "duration", "horizon", "window", "settle_band"):
            check_finite_positive(name, getattr(self, name))
        for name in ("start", "step_time", "impulse_time"):
            check_finite_positive(name, getattr(self, name), allow_zero=True)
        for name in ("step", "impulse"):
            check_real(name, getattr(self, name))
        if not self.start + self.duration + self.window <= self.step_time <= self.horizon:
            raise ValueError(
                f"step_time must lie in [start + duration + window, horizon] = "
                f"[{self.start + self.duration + self.window!r}, {self.horizon!r}] s, got {self.step_time!r}"
            )

    def disturbance(self) -> arm_loop.Disturbance:
        """The hub load torques of the task."""
        return arm_loop.Disturbance(
            hub_torque_step=self.step, hub_torque_step_time=self.step_time,
            hub_torque_impulse=self.impulse, hub_torque_impulse_time=self.impulse_time,
        )  # fmt: skip


def bang_bang_command(task: SlewTask, amplitude: float, sample_time: float) -> np.ndarray:
    """The paper's bang-bang torque (N m) per sample: ``+amplitude`` then ``-amplitude``.

    Each half lasts ``task.duration / 2`` from ``task.start``; ``round(task.horizon /
    sample_time)`` samples.
    """
    ts = check_finite_positive("sample_time", sample_time)
    a = check_real("amplitude", amplitude)
    n = round(task.horizon / ts)
    t = np.arange(n) * ts + 1e-9 * ts
    half = task.duration / 2
    u = np.where((t >= task.start) & (t < task.start + half), a, 0.0)
    return u - np.where((t >= task.start + half) & (t < task.start + task.duration), a, 0.0)


def _unit_slew(g_theta, ts):
    """The identified hub model's angle after a unit bang-bang, and the inertia it implies."""
    task = SlewTask()
    u = bang_bang_command(task, 1.0, ts)
    theta = ident.simulate(g_theta, u)
    t = np.arange(len(u)) * ts
    end = task.start + task.duration
    angle = float(np.mean(theta[(t >= end) & (t < end + 0.5)]))  # the vibration averages out
    half = task.duration / 2
    return angle, half * half / angle  # theta_end = a (T/2)^2 / J


def rigid_trajectory(torque, sample_time: float, inertia: float) -> np.ndarray:
    """The rigid-body hub angle (rad) a held torque (N m) gives an inertia (kg m^2) from rest.

    Exact for the zero-order hold: ``theta_k+1 = theta_k + Ts omega_k + Ts^2 u_k / (2 J)``,
    ``omega_k+1 = omega_k + Ts u_k / J``.
    """
    u = as_signal("torque", torque)
    ts = check_finite_positive("sample_time", sample_time)
    j = check_finite_positive("inertia", inertia)
    omega = np.concatenate([[0.0], np.cumsum(u[:-1]) * ts / j])
    theta = np.concatenate([[0.0], np.cumsum(ts * omega[:-1] + 0.5 * ts * ts * u[:-1] / j)])
    return theta


@dataclass(frozen=True)
class Shaper:
    """An input shaper: impulses of ``amplitudes`` at ``times``.

    Attributes
    ----------
    times : numpy.ndarray
        Impulse times (s), ascending, the first 0.
    amplitudes : numpy.ndarray
        Impulse amplitudes; they sum to 1, so that the shaped command ends where the
        command does.
    """

    times: np.ndarray
    amplitudes: np.ndarray

    def convolve(self, other: Shaper) -> Shaper:
        """The shaper of both in series (cancels the modes of each)."""
        t = (self.times[:, None] + other.times[None, :]).ravel()
        a = (self.amplitudes[:, None] * other.amplitudes[None, :]).ravel()
        order = np.argsort(t, kind="stable")
        return Shaper(t[order], a[order])


def _shaper_k(frequency_hz, damping_ratio):
    f = check_finite_positive("frequency_hz", frequency_hz)
    z = check_real("damping_ratio", damping_ratio, low=0.0, high=1.0, high_open=True)
    wd = 2 * math.pi * f * math.sqrt(1 - z * z)
    return math.exp(-z * math.pi / math.sqrt(1 - z * z)), math.pi / wd  # K, half damped period


def zv_shaper(frequency_hz: float, damping_ratio: float) -> Shaper:
    """The zero-vibration shaper of a mode: two impulses half a damped period apart.

    Parameters
    ----------
    frequency_hz : float
        The mode's natural frequency (Hz), > 0.
    damping_ratio : float
        Its damping ratio, in [0, 1).

    Returns
    -------
    Shaper
        ``A = (1, K) / (1 + K)`` at ``t = (0, T_d / 2)``, ``K = exp(-zeta pi / sqrt(1 -
        zeta^2))``, ``T_d`` the damped period (Singer and Seering, 1990).
    """
    k, half = _shaper_k(frequency_hz, damping_ratio)
    return Shaper(np.array([0.0, half]), np.array([1.0, k]) / (1 + k))


def zvd_shaper(frequency_hz: float, damping_ratio: float) -> Shaper:
    """The zero-vibration-and-derivative shaper of a mode: robust to a mistuned frequency.

    Parameters and returns as :func:`zv_shaper`: ``A = (1, 2K, K^2) / (1 + K)^2`` at ``t =
    (0, T_d / 2, T_d)``.
    """
    k, half = _shaper_k(frequency_hz, damping_ratio)
    return Shaper(np.array([0.0, half, 2 * half]), np.array([1.0, 2 * k, k * k]) / (1 + k) ** 2)


def shape(command, sample_time: float, shaper: Shaper) -> np.ndarray:
    """Convolve a sampled command with a shaper (impulses between samples split linearly).

    An impulse at ``t = (i + f) Ts`` (``0 <= f < 1``) is applied as ``1 - f`` of its
    amplitude delayed by ``i`` samples and ``f`` by ``i + 1``: exact for impulse times on the
    sample grid, a first-order approximation between. The output has the command's length.
    """
    u = as_signal("command", command)
    ts = check_finite_positive("sample_time", sample_time)
    out = np.zeros(len(u))
    for t_i, a_i in zip(shaper.times.tolist(), shaper.amplitudes.tolist(), strict=True):
        pos = t_i / ts
        i = int(math.floor(pos + 1e-9))
        frac = max(pos - i, 0.0)
        for delay, w in ((i, 1.0 - frac), (i + 1, frac)):
            if w > 0 and delay < len(u):
                out[delay:] += a_i * w * u[: len(u) - delay]
    return out


def residual_vibration(shaper: Shaper, frequency_hz: float, damping_ratio: float) -> float:
    """The residual vibration a shaper leaves in a mode, relative to a single unit impulse.

    ``V = exp(-zeta omega t_N) |sum_i A_i exp(zeta omega t_i) exp(i omega_d t_i)|`` for a
    mode of natural frequency ``omega = 2 pi frequency_hz`` and damping ratio ``zeta``: the
    amplitude of the free vibration after the last impulse over that of one unit impulse at
    ``t_N``. 0 for a ZV or ZVD shaper of the same mode.
    """
    f = check_finite_positive("frequency_hz", frequency_hz)
    z = check_real("damping_ratio", damping_ratio, low=0.0, high=1.0, high_open=True)
    w = 2 * math.pi * f
    wd = w * math.sqrt(1 - z * z)
    t = shaper.times
    s = np.sum(shaper.amplitudes * np.exp(z * w * (t - t[-1])) * np.exp(1j * wd * t))
    return float(abs(s))


# --- loops on the identified model and on the arm -----------------------------------------


def _output_rows(models: IdentifiedModels) -> dict:
    """The identified model's output rows per sensor name (on its common states)."""
    c_th, c_d = np.asarray(models.plant.C)
    length = ArmParameters(payload=models.payload).length
    return {"hub_angle": c_th, "tip_deflection": c_d, "tip_displacement": c_d + length * c_th}


def _controller_parts(controller, inputs, ts):
    """``(Ac, Bc, Cc, Dc)`` of the linear controller the loop runs, columns in ``inputs`` order."""
    lin = arm_loop.linear_controller(controller, inputs, ts)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (lin.A, lin.B, lin.C, lin.D))
    # drop states that stay at rest (no input, driven by no other state): a PD's idle integral
    off = A - np.diag(np.diag(A))
    inert = np.all(B == 0, axis=1) & np.all(off == 0, axis=1)
    keep = ~inert
    return A[np.ix_(keep, keep)], B[keep], C[:, keep], D


def _loop_matrix(controller, inputs, ts, A, B, rows):
    """The closed-loop state matrix of plant ``(A, B, rows[name])`` and controller, r = 0."""
    Ac, Bc, Cc, Dc = _controller_parts(controller, inputs, ts)
    sensors = [i for i, name in enumerate(inputs) if name != "reference"]
    Cy = np.array([rows[inputs[i]] for i in sensors]).reshape(len(sensors), A.shape[0])
    By, Dy = Bc[:, sensors], Dc[:, sensors]
    B = B.reshape(-1, 1)
    top = np.hstack([A + B @ Dy @ Cy, B @ Cc])
    bottom = np.hstack([By @ Cy, Ac])
    return np.vstack([top, bottom])


def closed_loop_spectral_radius(controller, inputs, *, params=None, models=None, settings=None) -> float:
    """The largest closed-loop pole modulus of a controller around the arm or a model.

    Parameters
    ----------
    controller : DiscretePID or control.StateSpace
        As for :func:`flexarm.arm_loop.simulate`.
    inputs : tuple of str
        Its inputs.
    params : ArmParameters, optional
        Close the loop around the FD arm (:func:`flexarm.arm_loop.arm_state_space`)...
    models : IdentifiedModels, optional
        ... or around the identified model (inputs from hub_angle, tip_deflection and
        tip_displacement). Exactly one of the two.
    settings : LoopSettings, optional
        The loop (sample time); default ``LoopSettings()``.

    Returns
    -------
    float
        Below 1: the linear loop (saturation aside) is stable.
    """
    settings = arm_loop.LoopSettings() if settings is None else settings
    ts = settings.sample_time
    if (params is None) == (models is None):
        raise ValueError("give exactly one of params (the FD arm) and models (the identified model)")
    if params is not None:
        arm = arm_loop.arm_state_space(params, settings)
        A, B = np.asarray(arm.A), np.asarray(arm.B)[:, 0]
        rows = dict(zip(arm_loop.SENSORS, np.asarray(arm.C), strict=True))
    else:
        A, B = np.asarray(models.plant.A), np.asarray(models.plant.B)[:, 0]
        rows = _output_rows(models)
        missing = [n for n in inputs if n != "reference" and n not in rows]
        if missing:
            raise ValueError(f"inputs must be sensors of the identified model {tuple(rows)}, got {missing!r}")
    return float(np.max(np.abs(np.linalg.eigvals(_loop_matrix(controller, inputs, ts, A, B, rows)))))


def loop_margins(controller, inputs, models: IdentifiedModels, *, n_frequencies: int = 4000) -> tuple[float, float]:
    """Gain margin (dB) and phase margin (deg) of a loop on the identified model.

    The loop is broken at the torque: ``L(z) = -K_y(z) P(z)``, with ``P`` the identified
    model from the torque to the controller's sensor inputs and ``K_y`` the controller from
    them to the torque (the reference aside), so that the loop is ``1 / (1 + L)``. The
    margins come from :func:`control.stability_margins` (``returnall``) of its frequency
    response on ``n_frequencies`` log-spaced points from 0.01 Hz to the Nyquist frequency:
    the gain margin is the smallest factor *above* 1 by which the gain can grow (a loop
    around the rigid-body double integrator is conditionally stable: its phase starts at
    -180 deg, where the gain could also fall), the phase margin the smallest angle between
    ``L`` and -1 over the gain crossovers (wrapped, so never negative); ``inf`` when there is
    none. Whether the loop is stable is not read from these: the identified model has a
    rigid-body pole pair on the unit circle, and the closed-loop poles decide
    (:func:`closed_loop_spectral_radius`).
    """
    import control

    ts = models.sample_time
    n = check_int("n_frequencies", n_frequencies, low=10)
    Ac, Bc, Cc, Dc = _controller_parts(controller, inputs, ts)
    rows = _output_rows(models)
    A, B = np.asarray(models.plant.A), np.asarray(models.plant.B)
    omega = np.logspace(np.log10(2 * np.pi * 0.01), np.log10(np.pi / ts * 0.999), n)
    z = np.exp(1j * omega * ts)
    sensors = [i for i, name in enumerate(inputs) if name != "reference"]
    eye_p, eye_c = np.eye(A.shape[0]), np.eye(Ac.shape[0])
    loop = np.zeros(n, dtype=complex)
    for k, zk in enumerate(z):
        x = np.linalg.solve(zk * eye_p - A, B)[:, 0]
        p = np.array([rows[inputs[i]] @ x for i in sensors])
        kc = Dc[0, sensors] + (Cc @ np.linalg.solve(zk * eye_c - Ac, Bc[:, sensors]))[0] if Ac.size else Dc[0, sensors]
        loop[k] = -(kc @ p)
    gms, pms, _, w180, _, _ = control.stability_margins(control.frd(loop, omega), returnall=True)
    up = [g for g in np.atleast_1d(gms) if np.isfinite(g) and g > 1.0]
    gm_db = 20 * math.log10(min(up)) if up else math.inf
    pms = np.abs(np.mod(np.atleast_1d(pms) + 180.0, 360.0) - 180.0)  # the angle from -1, wrapped
    pm = float(np.min(pms)) if pms.size else math.inf
    return float(gm_db), pm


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


def _hub_pd(models, bandwidth_hz, damping, tf):
    j = models.inertia
    w = 2 * math.pi * bandwidth_hz
    return DiscretePID(j * w * w, 0.0, 2 * damping * j * w, dt=models.sample_time, tf=tf)


def _collocated(pd: DiscretePID, gain: float, tf: float):
    """Hub PD on ``r - theta`` plus ``gain`` times the filtered rate of the tip deflection."""
    import control

    ts = pd.dt
    a, b, c, d = pd.state_space()
    n = a.shape[0]
    A = _block(a, np.array([[1.0 - ts / tf]]))
    B = np.zeros((n + 1, 3))
    B[:n, 0], B[:n, 1] = b[:, 0], -b[:, 0]
    B[n, 2] = ts / tf
    C = np.concatenate([c[0], [-gain / tf]])[None, :]
    D = np.array([[d[0, 0], -d[0, 0], gain / tf]])
    return control.ss(A, B, C, D, ts)


def _modal_damping(controller, inputs, models):
    """The least damping ratio of the closed-loop poles near the identified mode 1 (within
    +-50 %), and the spectral radius of the loop on the identified model."""
    ts = models.sample_time
    A, B = np.asarray(models.plant.A), np.asarray(models.plant.B)[:, 0]
    poles = np.linalg.eigvals(_loop_matrix(controller, inputs, ts, A, B, _output_rows(models)))
    rho = float(np.max(np.abs(poles)))
    s = np.log(poles[poles.imag > 0].astype(complex)) / ts
    f = np.abs(s) / (2 * np.pi)
    band = (f > 0.5 * models.resonances_hz[0]) & (f < 1.5 * models.resonances_hz[0])
    zeta = -s.real[band] / np.abs(s[band])
    return (float(zeta.min()) if zeta.size else 0.0), rho


def lqg_design(models: IdentifiedModels, *, tip_weight=0.03, deflection_weight=0.01, torque_weight=0.1,
               integral_weight=0.05, disturbance_std=0.05, state_noise=1e-3, noise=None, tracking_time=0.05):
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
        the arm's modes move away from the identified ones.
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

    ts = models.sample_time
    noise = arm_loop.SensorNoise() if noise is None else noise
    A, B = np.asarray(models.plant.A), np.asarray(models.plant.B)
    C = np.asarray(models.plant.C)
    n = A.shape[0]
    rows = _output_rows(models)
    cw, cd, cth = rows["tip_displacement"], rows["tip_deflection"], rows["hub_angle"]
    Aa = _block(A, np.ones((1, 1)))
    Aa[n, :n] = ts * cth
    Ba = np.vstack([B, [[0.0]]])
    Q = np.zeros((n + 1, n + 1))
    Q[:n, :n] = np.outer(cw, cw) / tip_weight**2 + np.outer(cd, cd) / deflection_weight**2
    Q[n, n] = 1.0 / integral_weight**2
    Q += 1e-9 * np.trace(Q) / (n + 1) * np.eye(n + 1)
    K, _, lqr_poles = control.dlqr(Aa, Ba, Q, np.array([[1.0 / torque_weight**2]]))
    K = np.asarray(K)
    kx, ki = K[0, :n], float(K[0, n])
    QN = np.diag(np.concatenate([[disturbance_std**2], np.full(n, state_noise**2)]))
    RN = np.diag([noise.hub_angle**2, noise.tip_deflection**2])
    L, _, est_poles = control.dlqe(A, np.hstack([B, np.eye(n)]), C, QN, RN)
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
    aw = np.concatenate([B[:, 0], [-ts / (check_finite_positive("tracking_time", tracking_time) * ki)]])
    gains = {"K": K[0], "L": L, "lqr_poles": np.asarray(lqr_poles), "estimator_poles": np.asarray(est_poles),
             "reference_gain": kr}  # fmt: skip
    return ctrl, aw, gains


def itae(t, error) -> float:
    """The integral of time times absolute error, ``sum_k t_k |e_k| Ts`` (rectangles)."""
    t = as_signal("t", t, min_length=2)
    e = as_signal("error", error, min_length=2)
    if len(t) != len(e):
        raise ValueError(f"t and error must have the same length, got {len(t)} and {len(e)}")
    return float(np.sum(t * np.abs(e)) * (t[1] - t[0]))


def optimise_pid(plant, reference, start: DiscretePID, *, torque_limit=1.0, torque_penalty=1.0,
                 max_sensitivity=2.0, max_evaluations=150, seed=0):
    """A PID tuned by simulation: ITAE of the tip error plus a torque penalty, Nelder-Mead.

    Parameters
    ----------
    plant : control.StateSpace
        The identified model the loop is simulated on (SISO, discrete).
    reference : array_like
        The reference per sample.
    start : DiscretePID
        The starting gains (their signs are kept; the search is on ``log |gain|`` and
        ``log T_f``).
    torque_limit : float
        The drive's saturation in the simulation (N m); a stable-loop check on the model adds
        a penalty, so an unstable design never wins.
    torque_penalty : float
        Weight of ``sum u_k^2 Ts`` (per N^2 m^2 s) against the ITAE normalised by the slew.
    max_sensitivity : float
        Designs whose ``max |1 / (1 + C G)|`` on the model exceeds this (2: 6 dB) are
        rejected, as are those unstable on the model: robustness the ITAE alone ignores.
    max_evaluations : int
        Bound on the cost evaluations (:func:`scipy.optimize.minimize`'s ``maxfev``).
    seed : int
        Seed of the initial simplex's perturbation (deterministic).

    Returns
    -------
    pid : DiscretePID
        The best controller found.
    history : numpy.ndarray
        The cost of every evaluation, in order.
    """
    from scipy import optimize

    from .pid import closed_loop, closed_loop_poles

    r = as_signal("reference", reference)
    max_evaluations = check_int("max_evaluations", max_evaluations, low=4)
    ts = start.dt
    t = np.arange(len(r)) * ts
    scale = float(np.max(np.abs(r))) or 1.0
    signs = np.sign([start.kp, start.ki, start.kd]) + (np.array([start.kp, start.ki, start.kd]) == 0)
    x0 = np.log(np.maximum(np.abs([start.kp, start.ki, start.kd]), 1e-6).tolist() + [start.tf])
    history = []

    def build(x):
        g = signs * np.exp(x[:3])
        return DiscretePID(g[0], g[1], g[2], dt=ts, tf=max(float(np.exp(x[3])), 0.6 * ts),
                           u_limits=(-torque_limit, torque_limit))  # fmt: skip

    omega = np.logspace(np.log10(2 * np.pi * 0.05), np.log10(np.pi / ts * 0.999), 2000)
    A_p, B_p = np.asarray(plant.A), np.asarray(plant.B)
    C_p = np.asarray(plant.C)
    g_w = np.array([(C_p @ np.linalg.solve(np.exp(1j * w * ts) * np.eye(A_p.shape[0]) - A_p, B_p))[0, 0]
                    for w in omega])  # fmt: skip

    def cost(x):
        pid = build(x)
        rho = float(np.max(np.abs(closed_loop_poles(plant, pid))))
        ms = float(np.max(np.abs(1.0 / (1.0 + pid.frequency_response(omega) * g_w))))
        if rho >= 1.0 or ms > max_sensitivity:
            value = 1e6 * (1 + rho + ms)
        else:
            try:
                res = closed_loop(plant, pid, r, method="stepwise")
                value = itae(t, (r - res.y) / scale) + torque_penalty * float(np.sum(res.u**2) * ts)
            except Exception:  # noqa: BLE001 - a diverging trial (DivergenceError) just loses
                value = 1e6
        history.append(value)
        return value

    rng = np.random.default_rng(seed)
    simplex = np.vstack([x0, x0 + np.diag(0.3 + 0.1 * rng.random(4))])
    sol = optimize.minimize(cost, x0, method="Nelder-Mead",
                            options={"maxfev": max_evaluations, "initial_simplex": simplex, "xatol": 1e-3,
                                     "fatol": 1e-6})  # fmt: skip
    best = build(sol.x if sol.fun <= history[0] else x0)
    return DiscretePID(best.kp, best.ki, best.kd, dt=ts, tf=best.tf), np.array(history)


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
    task: SlewTask = SlewTask(),
    *,
    settings: arm_loop.LoopSettings | None = None,
    pd_bandwidth_hz: float = 2.0,
    pd_damping: float = 0.7,
    derivative_filter: float = 5e-3,
    optimiser_evaluations: int = 150,
) -> dict:
    """Every controller of notebook 10, designed on the identified models alone.

    Parameters
    ----------
    models : IdentifiedModels
        From :func:`identified_models` (the arm at 0 g).
    task : SlewTask
        The manoeuvre: its bang-bang torque is scaled so that the identified hub model turns
        by ``task.angle`` (:func:`rigid_trajectory` with the identified inertia).
    settings : LoopSettings, optional
        The loop (sample time, torque limit, noise the LQG assumes).
    pd_bandwidth_hz, pd_damping : float
        The hub PD's rigid-body mode on the identified inertia (Hz, ratio).
    derivative_filter : float
        Time constant of the derivative filters (s).
    optimiser_evaluations : int
        Bound on :func:`optimise_pid`'s cost evaluations.

    Returns
    -------
    dict
        Name -> :class:`ControllerDesign`: ``"bang_bang"`` (open loop, the uncontrolled
        slew), ``"bang_bang_pd"``, ``"zv_pd"`` and ``"zvd_pd"`` (feed-forward with the hub
        PD), and the :data:`FEEDBACK` designs ``"pid_tip"``, ``"collocated"``, ``"lqg"`` and
        ``"pid_optimised"``, which track the bang-bang's rigid-body trajectory by feedback
        alone. ``"pid_tip"`` and ``"pid_optimised"`` are left out when :func:`tune_pid`
        finds no design (the ``errors`` are then in ``designs["bang_bang"].parameters``).
    """
    settings = arm_loop.LoopSettings() if settings is None else settings
    ts = settings.sample_time
    if not math.isclose(ts, models.sample_time, rel_tol=1e-9):
        raise ValueError(f"settings.sample_time must equal the models' {models.sample_time!r} s, got {ts!r}")
    unit_angle, _ = _unit_slew(models.hub_angle, ts)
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
        "bang_bang", "open_loop", None, (), theta_r, u_bb, end, None,
        "the paper's bang-bang torque, open loop: the uncontrolled slew",
        {"amplitude": amplitude, "inertia": j, "tip_pid_errors": errors},
    )  # fmt: skip
    pd = _hub_pd(models, pd_bandwidth_hz, pd_damping, derivative_filter)
    pd_par = {"kp": pd.kp, "kd": pd.kd, "tf": pd.tf, "bandwidth_hz": pd_bandwidth_hz}
    hub = ("reference", "hub_angle")
    designs["bang_bang_pd"] = ControllerDesign(
        "bang_bang_pd", "feedforward", pd, hub, theta_r, u_bb, end, None,
        "bang-bang torque plus a hub-angle PD holding its rigid-body trajectory", pd_par,
    )  # fmt: skip
    fn, zn = models.resonances_hz, models.damping
    for kind, maker in (("zv", zv_shaper), ("zvd", zvd_shaper)):
        sh = maker(fn[0], zn[0])
        for f, z in zip(fn[1:], zn[1:], strict=True):
            sh = sh.convolve(maker(f, z))
        u = shape(u_bb, ts, sh)
        designs[f"{kind}_pd"] = ControllerDesign(
            f"{kind}_pd", "feedforward", pd, hub, rigid_trajectory(u, ts, j), u, end + float(sh.times[-1]), None,
            f"bang-bang torque shaped by {kind.upper()} shapers of the identified modes 1-3, plus the hub PD",
            {**pd_par, "shaper_times": sh.times, "shaper_amplitudes": sh.amplitudes},
        )  # fmt: skip
    if tune_tip is not None:
        designs["pid_tip"] = ControllerDesign(
            "pid_tip", "feedback", tune_tip.controller, ("reference", "tip_displacement"), length * theta_r, zero, end,
            None, f"tune_pid ({form}, {pm:g} deg phase margin) on the identified tip-displacement model",
            {"kp": tune_tip.controller.kp, "ki": tune_tip.controller.ki, "kd": tune_tip.controller.kd, "tf": tune_tip.controller.tf,
             "phase_margin": pm, "form": form},
        )  # fmt: skip
    # collocated: the hub PD plus the filtered deflection rate, gain for the best modal damping
    col_inputs = ("reference", "hub_angle", "tip_deflection")
    # the gain (N m s/m) that damps mode 1 best without moving the loop's least stable pole on
    # the identified model outwards (see the notebook: the hub PD alone is not stable on it)
    best = _modal_damping(_collocated(pd, 0.0, derivative_filter), col_inputs, models)[::-1]
    rho0 = best[0]
    best = (_modal_damping(_collocated(pd, 0.0, derivative_filter), col_inputs, models)[0], 0.0)
    for g in np.concatenate([-np.logspace(-3, 1, 41), np.logspace(-3, 1, 41)]):
        zeta, rho = _modal_damping(_collocated(pd, g, derivative_filter), col_inputs, models)
        if rho <= rho0 + 1e-12 and zeta > best[0]:
            best = (zeta, g)
    col = _collocated(pd, best[1], derivative_filter)
    designs["collocated"] = ControllerDesign(
        "collocated", "feedback", col, col_inputs, theta_r, zero, end, None,
        "hub PD plus tip-deflection-rate feedback, its gain chosen for the best damping of the "
        "identified modes 1-3 in the loop on the identified model",
        {**pd_par, "deflection_rate_gain": best[1], "model_damping": best[0]},
    )  # fmt: skip
    lqg, aw, gains = lqg_design(models, noise=settings.noise)
    designs["lqg"] = ControllerDesign(
        "lqg", "feedback", lqg, ("reference", "hub_angle", "tip_deflection"), theta_r, zero, end, aw,
        "dlqr with integral action and reference feed-forward, and a dlqe Kalman predictor, on the "
        "identified model", {"K": gains["K"], "reference_gain": gains["reference_gain"]},
    )  # fmt: skip
    if tune_tip is not None:
        pid, history = optimise_pid(models.tip_displacement, length * theta_r[: round(task.step_time / ts)],
                                    tune_tip.controller,
                                    torque_limit=settings.torque_limit, max_evaluations=optimiser_evaluations)  # fmt: skip
        designs["pid_optimised"] = ControllerDesign(
            "pid_optimised", "feedback", pid, ("reference", "tip_displacement"), length * theta_r, zero, end,
            None, "a PID on the tip displacement tuned by Nelder-Mead on ITAE plus a torque penalty, "
            "simulated on the identified linear model (no NARX of the arm was available)",
            {"kp": pid.kp, "ki": pid.ki, "kd": pid.kd, "tf": pid.tf, "cost_start": float(history[0]),
             "cost_best": float(history.min()), "evaluations": len(history)},
        )  # fmt: skip
    return designs


# --- the task on the arm and its metrics ---------------------------------------------------


def run_task(design: ControllerDesign, task: SlewTask = SlewTask(), *, payload: float = 0.0,
             damping_ratio: float = 0.01, settings: arm_loop.LoopSettings | None = None):
    """Run one design's slew and the disturbances on the FD arm (:func:`flexarm.arm_loop.simulate`)."""
    settings = arm_loop.LoopSettings() if settings is None else settings
    params = ArmParameters(payload=payload, damping_ratio=damping_ratio)
    return arm_loop.simulate(
        design.controller, task.horizon, inputs=design.inputs or None, reference=design.reference,
        feedforward=design.feedforward, disturbance=task.disturbance(), params=params, settings=settings,
        anti_windup_gain=design.anti_windup_gain,
    )  # fmt: skip


def settling_time(t, y, final: float, band: float, *, start: float = 0.0, end: float | None = None) -> float:
    """Time from ``start`` after which ``|y - final| <= band`` up to ``end`` (s); inf if never.

    Parameters
    ----------
    t, y : array_like
        Times (s) and the signal.
    final : float
        The value it settles to.
    band : float
        Half-width of the band, > 0.
    start, end : float
        The window (s); ``end`` defaults to the last sample.
    """
    t = as_signal("t", t)
    y = as_signal("y", y)
    band = check_finite_positive("band", band)
    end = t[-1] if end is None else end
    keep = (t >= start) & (t <= end)
    tt, out = t[keep], np.abs(y[keep] - final) > band
    if not out.any():
        return 0.0
    last = int(np.nonzero(out)[0][-1])
    if last == len(tt) - 1:
        return math.inf
    return float(tt[last + 1] - start)


def spectrum(t, y, *, start: float, end: float, resolution_hz: float = 0.05):
    """The amplitude spectrum ``|FFT|`` of ``y`` on ``[start, end)``, zero-padded to ``resolution_hz``.

    Returns ``(f, amplitude)`` (Hz, units of ``y`` times s).
    """
    t = as_signal("t", t, min_length=2)
    y = as_signal("y", y, min_length=2)
    dt = t[1] - t[0]
    seg = y[(t >= start) & (t < end)]
    n = max(len(seg), int(round(1.0 / (resolution_hz * dt))))
    amp = np.abs(np.fft.rfft(seg - seg.mean(), n)) * dt
    return np.fft.rfftfreq(n, dt), amp


@dataclass(frozen=True)
class SlewMetrics:
    """The metrics of one run of the task (:func:`slew_metrics`).

    Attributes
    ----------
    settling_time : float
        From the slew's start until the tip displacement stays within ``settle_band`` of the
        slew (s), up to the disturbance step; inf if it never does.
    residual_rms : float
        RMS of the tip deflection over the ``window`` after the command ends (m).
    peak_torque : float
        Largest ``|torque_applied|`` during the slew, before the disturbances (N m).
    peak_commanded : float
        Largest ``|torque_commanded|`` then (N m): above the limit, the drive saturated.
    saturated_fraction : float
        Fraction of those samples at the limit.
    peak_torque_disturbance : float
        Largest ``|torque_commanded|`` after the disturbance step (N m).
    attenuation_db : numpy.ndarray
        Modes 1-3: peak of the tip-deflection spectrum near each mode, uncontrolled bang-bang
        over this run (dB; positive is less vibration).
    disturbance_peak : float
        Largest tip-displacement excursion from the slew's end point after the step (m).
    finite : bool
        The run stayed bounded.
    """

    settling_time: float
    residual_rms: float
    peak_torque: float
    peak_commanded: float
    saturated_fraction: float
    peak_torque_disturbance: float
    attenuation_db: np.ndarray
    disturbance_peak: float
    finite: bool


def slew_metrics(result, design: ControllerDesign, task: SlewTask, reference_spectrum, mode_hz) -> SlewMetrics:
    """Measure one run (a :class:`flexarm.arm_loop.LoopResult`) of ``design`` on ``task``.

    ``reference_spectrum`` is ``(f, amplitude)`` of the uncontrolled bang-bang's tip
    deflection at the same payload (:func:`spectrum` over ``[0, step_time)``); ``mode_hz``
    the arm's modes 1-3 there (Hz), around which the peaks are compared (+-1 Hz).
    """
    from .pid import attenuation_db

    t = result.t
    w, d = result.clean.tip_displacement, result.clean.tip_deflection
    finite = bool(np.all(np.isfinite(w)) and np.max(np.abs(w)) < 1e3)
    final = result.params.length * task.angle
    settle = settling_time(t, w, final, task.settle_band * final, start=task.start, end=task.step_time - 1e-9)
    win = (t >= design.command_end) & (t < design.command_end + task.window)
    rms = float(np.sqrt(np.mean(d[win] ** 2)))
    f, amp = spectrum(t, d, start=0.0, end=task.step_time)
    att = attenuation_db(f, reference_spectrum[1], amp, mode_hz, half_width=1.0)
    after = t >= task.step_time
    limit = result.settings.torque_limit
    slew = ~after
    return SlewMetrics(
        settling_time=settle, residual_rms=rms, peak_torque=float(np.max(np.abs(result.torque_applied[slew]))),
        peak_commanded=float(np.max(np.abs(result.torque_commanded[slew]))),
        saturated_fraction=float(np.mean(np.abs(result.torque_applied[slew]) >= limit * (1 - 1e-12))),
        peak_torque_disturbance=float(np.max(np.abs(result.torque_commanded[after]))),
        attenuation_db=att, disturbance_peak=float(np.max(np.abs(w[after] - final))), finite=finite,
    )  # fmt: skip


def evaluate(designs: dict, models: IdentifiedModels, task: SlewTask = SlewTask(), *, payloads=PAYLOADS,
             damping_ratio: float = 0.01, settings: arm_loop.LoopSettings | None = None):
    """Every design at every payload on the FD arm: metrics, margins, stability.

    Returns
    -------
    table : pandas.DataFrame
        One row per (design, payload in g): ``settling_time``, ``residual_rms``,
        ``peak_torque``, ``peak_commanded``, ``saturated_fraction``, ``att_mode1..3``,
        ``disturbance_peak``, ``gain_margin_db`` and ``phase_margin_deg`` (on the identified
        model, the same at every payload: the controller is designed at 0 g),
        ``spectral_radius`` (the linear loop around the FD arm at that payload; 1 for open
        loop, whose rigid-body mode is marginal) and ``stable`` (spectral radius below 1 and a
        bounded run).
    runs : dict
        ``(name, grams) -> LoopResult``.
    """
    import pandas as pd

    from . import fd

    settings = arm_loop.LoopSettings() if settings is None else settings
    margins = {}
    for name, des in designs.items():
        margins[name] = (math.nan, math.nan) if des.controller is None else loop_margins(des.controller, des.inputs, models)
    rows, runs = [], {}
    for payload in payloads:
        grams = int(round(payload * 1000))
        params = ArmParameters(payload=payload, damping_ratio=damping_ratio)
        modes_hz = fd.natural_frequencies(params, settings.n_segments, 3)
        ref = run_task(designs["bang_bang"], task, payload=payload, damping_ratio=damping_ratio, settings=settings)
        ref_spec = spectrum(ref.t, ref.clean.tip_deflection, start=0.0, end=task.step_time)
        for name, des in designs.items():
            res = ref if name == "bang_bang" else run_task(des, task, payload=payload, damping_ratio=damping_ratio,
                                                           settings=settings)  # fmt: skip
            runs[(name, grams)] = res
            m = slew_metrics(res, des, task, ref_spec, modes_hz)
            rho = 1.0 if des.controller is None else closed_loop_spectral_radius(
                des.controller, des.inputs, params=params, settings=settings)  # fmt: skip
            rows.append({
                "controller": name, "kind": des.kind, "payload_g": grams, "settling_time": m.settling_time,
                "residual_rms": m.residual_rms, "peak_torque": m.peak_torque, "peak_commanded": m.peak_commanded,
                "saturated_fraction": m.saturated_fraction,
                "peak_torque_disturbance": m.peak_torque_disturbance, "att_mode1": m.attenuation_db[0],
                "att_mode2": m.attenuation_db[1], "att_mode3": m.attenuation_db[2],
                "disturbance_peak": m.disturbance_peak, "gain_margin_db": margins[name][0],
                "phase_margin_deg": margins[name][1], "spectral_radius": rho,
                "stable": bool(rho < 1.0 and m.finite),
            })  # fmt: skip
    return pd.DataFrame(rows), runs


def export_controllers(designs: dict, settings: arm_loop.LoopSettings | None = None,
                       damping_ratio: float = 0.01) -> dict:
    """The results file of notebook 10: every controller as the linear system the loop runs.

    Returns
    -------
    dict
        ``sample_time``, ``torque_limit``, ``damping_ratio`` and ``controllers``: name ->
        ``A``, ``B``, ``C``, ``D`` (lists), ``dt``, ``inputs`` (ordered names) and ``output``
        (``"torque"``), from :func:`flexarm.arm_loop.linear_controller` (saturation aside).
        Open-loop designs have no controller and are left out.
    """
    settings = arm_loop.LoopSettings() if settings is None else settings
    out = {}
    for name, des in designs.items():
        if des.controller is None:
            continue
        lin = arm_loop.linear_controller(des.controller, des.inputs, settings.sample_time)
        out[name] = {
            "A": np.asarray(lin.A).tolist(), "B": np.asarray(lin.B).tolist(), "C": np.asarray(lin.C).tolist(),
            "D": np.asarray(lin.D).tolist(), "dt": float(lin.dt), "inputs": list(des.inputs), "output": "torque",
        }  # fmt: skip
    return {"sample_time": settings.sample_time, "torque_limit": settings.torque_limit,
            "damping_ratio": damping_ratio, "controllers": out}  # fmt: skip
