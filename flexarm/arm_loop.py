"""The FD arm in a digital control loop: ZOH torque, saturation, noisy sensors, disturbances.

Beyond the paper (issue 13, section 1). :func:`simulate` runs the finite-difference arm of
:mod:`flexarm.fd` at its fine step ``h`` under a digital controller sampled every
``sample_time = m h``:

* **Sampling and hold.** At ``t_k = k sample_time`` the sensors read the arm, the controller
  computes the torque ``u_k``, and a zero-order hold applies it over ``[t_k, t_k+1)``, i.e.
  over ``m`` fine steps. With the torque constant over a sample, each mode's leapfrog state
  (the recursion of :func:`flexarm.fd.simulate`, modal damping ``params.damping_ratio``
  included) advances by the ``m``-th power of its 2x2 step matrix plus the summed input:
  ``O(n_modes)`` work per controller sample, whatever ``m``. The state is ``(eta^k, eta^k -
  eta^k-1)``, on which the rigid-body mode is summed exactly; over 3 s the loop is then about
  ten times closer to the exact leapfrog (computed in extended precision) than
  :func:`flexarm.fd.simulate`'s own recursion, whose rounding grows to about 3e-9 of the
  signal (the double integrator accumulates it).
* **The drive.** The commanded torque (controller output plus an optional feed-forward) is
  saturated at ``+-torque_limit``. *Assumption*: 1 N m by default, a small DC motor on a
  gearbox, about three times the 0.3 N m of the paper's bang-bang; ``inf`` for an ideal
  drive. Anti-windup: see :func:`simulate`.
* **Sensors** (:data:`SENSORS`), read from the state at ``t_k`` (none feeds the current
  torque through, so no loop is algebraic), each with additive white Gaussian noise of the
  standard deviation in :class:`SensorNoise` (seeded; ``SensorNoise.off()`` for none):

  - ``hub_angle`` ``theta`` (rad): the encoder;
  - ``hub_velocity`` (rad/s): the tachometer, the leapfrog half-step velocity
    ``(theta^k - theta^k-1) / h``, the rate at ``t_k - h/2``;
  - ``tip_deflection`` ``w(L) - L theta`` (m): strain gauges;
  - ``tip_displacement`` ``w(L)``, Eq. (1) (m): e.g. a camera;
  - ``tip_acceleration`` (m/s^2): an accelerometer; the leapfrog acceleration
    ``(w^k+1 - 2 w^k + w^k-1) / h^2`` of the tip node without the direct term of the load of
    the current sample. That term is exactly zero for a hub torque on the undamped arm
    (``M^-1 e_0`` has no tip component), of relative order ``zeta omega h`` with damping; for
    a tip force it is ``F / m_tip``, which the accelerometer therefore misses during the
    one sample of a tip-force impulse.
* **Disturbances** (:class:`Disturbance`): a hub torque step and impulse (a load torque added
  to the motor's, not saturated), and a tip force impulse. A force ``F`` on the tip node
  enters ``M q'' + K q = e_0 tau + e_n F`` like the torque enters the hub row: its modal
  participation is ``modes[n, j] / sqrt(mass[n])`` (:attr:`flexarm.fd.FDSystem.modes`).
  Impulses are pulses of their area over one controller sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import fd
from ._checks import as_signal, check_finite, check_finite_positive, check_int, check_real, read_only
from .params import ArmParameters
from .pid.controller import DiscretePID

__all__ = [
    "ENCODER_COUNTS",
    "INPUTS",
    "METHODS",
    "SENSORS",
    "Disturbance",
    "LoopResult",
    "LoopSettings",
    "SensorNoise",
    "Sensors",
    "arm_state_space",
    "linear_controller",
    "simulate",
    "tracking_gain",
]

#: The sensors of the loop, in the order of :class:`Sensors` (units: rad, rad/s, m, m, m/s^2).
SENSORS = ("hub_angle", "hub_velocity", "tip_deflection", "tip_displacement", "tip_acceleration")

#: The signals a controller may take in, in any order: the reference, then the sensors.
INPUTS = ("reference", *SENSORS)

#: How :func:`simulate` runs the per-sample loop.
METHODS = ("auto", "numba", "numpy")

#: Counts per revolution of the hub encoder whose quantisation the default hub-angle noise models.
ENCODER_COUNTS = 4096

#: The default fine step of the FD arm is the largest ``sample_time / m`` at most this (s).
FINE_STEP_TARGET = 4e-5


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the additive white noise on each sensor (SI units, >= 0).

    The defaults are typical of a laboratory rig sampled at 1 kHz.
    """

    # quantisation of a 4096-count encoder taken as white noise: (2 pi / 4096) / sqrt(12)
    hub_angle: float = 2.0 * math.pi / ENCODER_COUNTS / math.sqrt(12.0)  # rad (4.4e-4)
    hub_velocity: float = 5e-3  # rad/s, a tachometer's ripple and noise
    tip_deflection: float = 2e-5  # m, strain-gauge bridge noise (about 1 microstrain)
    tip_displacement: float = 1e-4  # m, a camera tracking the tip (0.1 mm)
    tip_acceleration: float = 2e-2  # m/s^2, a MEMS accelerometer (about 2 mg rms)

    def __post_init__(self) -> None:
        for name in SENSORS:
            check_finite_positive(f"noise.{name}", getattr(self, name), allow_zero=True)

    @classmethod
    def off(cls) -> SensorNoise:
        """Noise-free sensors."""
        return cls(**dict.fromkeys(SENSORS, 0.0))

    def as_array(self) -> np.ndarray:
        """The standard deviations in the order of :data:`SENSORS`."""
        return np.array([getattr(self, name) for name in SENSORS])


@dataclass(frozen=True)
class LoopSettings:
    """The digital loop around the arm: sampling, drive, fine step, sensors.

    Raises
    ------
    ValueError
        Naming the field, the value and the valid range.
    """

    sample_time: float = 1e-3  # controller sampling period Ts (s)
    torque_limit: float = 1.0  # saturation of the drive, +-torque_limit (N m); inf: none. An assumption
    fd_time_step: float | None = None  # fine step h (s), Ts/h an integer; None: Ts/ceil(Ts/40 us)
    n_segments: int = 20  # FD segments of the arm
    noise: SensorNoise = SensorNoise()  # sensor noise levels
    seed: int = 0  # seed of numpy.random.default_rng for the sensor noise
    anti_windup: bool = True  # False: the controller state winds up freely under saturation

    def __post_init__(self) -> None:
        check_finite_positive("sample_time", self.sample_time)
        check_real("torque_limit", self.torque_limit, low=0.0, low_open=True)
        if self.fd_time_step is not None:
            check_finite_positive("fd_time_step", self.fd_time_step)
        check_int("n_segments", self.n_segments, low=4)
        if not isinstance(self.noise, SensorNoise):
            raise ValueError(f"noise must be a SensorNoise, got {type(self.noise).__name__}")
        check_int("seed", self.seed, low=0)
        if not isinstance(self.anti_windup, bool):
            raise ValueError(f"anti_windup must be True or False, got {self.anti_windup!r}")

    def replace(self, **changes) -> LoopSettings:
        """A copy with some fields changed (validated like the original)."""
        import dataclasses

        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Disturbance:
    """Load disturbances on the arm: a hub torque step and impulse, a tip force impulse.

    The hub torque adds to the motor's after its saturation. An impulse of area ``a`` at
    time ``t0`` is the pulse ``a / sample_time`` over the controller sample holding ``t0``.
    """

    hub_torque_step: float = 0.0  # N m, from hub_torque_step_time on
    hub_torque_step_time: float = 0.0  # s
    hub_torque_impulse: float = 0.0  # N m s
    hub_torque_impulse_time: float = 0.0  # s
    tip_force_impulse: float = 0.0  # N s, transverse, on the tip node
    tip_force_impulse_time: float = 0.0  # s

    def __post_init__(self) -> None:
        for name in ("hub_torque_step", "hub_torque_impulse", "tip_force_impulse"):
            check_finite(name, getattr(self, name))
        for name in ("hub_torque_step_time", "hub_torque_impulse_time", "tip_force_impulse_time"):
            check_finite_positive(name, getattr(self, name), allow_zero=True)

    def signals(self, n_samples: int, sample_time: float) -> tuple[np.ndarray, np.ndarray]:
        """The hub torque (N m) and tip force (N) held over each of ``n_samples`` samples."""
        n = check_int("n_samples", n_samples, low=1)
        ts = check_finite_positive("sample_time", sample_time)
        hub, tip = np.zeros(n), np.zeros(n)

        def index(t0):  # the sample holding t0 (a t0 on a sample instant stays on it)
            return int(math.floor(t0 / ts * (1 + 1e-12) + 1e-9))

        k = index(self.hub_torque_step_time)
        if k < n:
            hub[k:] += self.hub_torque_step
        k = index(self.hub_torque_impulse_time)
        if k < n:
            hub[k] += self.hub_torque_impulse / ts
        k = index(self.tip_force_impulse_time)
        if k < n:
            tip[k] += self.tip_force_impulse / ts
        return hub, tip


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
        _check_names("name", (name,), SENSORS)
        return getattr(self, name)


@dataclass(frozen=True)
class LoopResult:
    """What :func:`simulate` returns; arrays are read-only, SI units.

    Attributes
    ----------
    t : numpy.ndarray
        Controller sample times ``k sample_time`` (s).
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
    fd_time_step : float
        The fine step ``h`` (s).
    steps_per_sample : int
        ``m = sample_time / h``.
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
    fd_time_step: float
    steps_per_sample: int
    t_fine: np.ndarray | None = None
    hub_angle_fine: np.ndarray | None = None
    tip_deflection_fine: np.ndarray | None = None
    tip_displacement_fine: np.ndarray | None = None

    @property
    def saturated(self) -> np.ndarray:
        """Samples where the drive saturated (``torque_applied != torque_commanded``)."""
        return self.torque_applied != self.torque_commanded


def _check_names(name, values, valid):
    for v in values:
        if v not in valid:
            raise ValueError(f"{name} must hold names from {valid}, got {v!r}")


# --------------------------------------------------------------------------- the arm's maps


@dataclass(frozen=True)
class _ArmMaps:
    """The per-mode m-step maps and the sensor read-outs of the arm (see _arm_maps)."""

    power: np.ndarray  # (n_modes, 2, 2): step^m, on (eta^k, d^k = eta^k - eta^k-1)
    gain: np.ndarray  # (n_modes, 2, 2): [.., :, 0] per unit torque, [.., :, 1] per unit tip force
    read: np.ndarray  # (5, 2, n_modes): sensors = read[:, 0] @ eta^k + read[:, 1] @ d^k


@lru_cache(maxsize=32)
def _arm_maps(params: ArmParameters, n_segments: int, h: float, m: int) -> _ArmMaps:
    sys_ = fd.assemble(params, n_segments)
    n = sys_.n_segments
    lam = sys_.eigenvalues
    c = 0.5 * h * sys_.modal_damping  # zeta omega_j h
    g = 1.0 / (1.0 + c)
    f = sys_.torque_participation
    p = sys_.modes[n, :] / np.sqrt(sys_.mass[n])  # the tip node's row, as f is the hub's
    b = h * h * g[:, None] * np.stack([f, p], axis=1)  # (n_modes, 2 inputs)
    # The leapfrog (1 + c) eta+ = (2 - h^2 lam) eta - (1 - c) eta- + h^2 (f tau + p F), run on
    # (eta, d = eta - eta-), which keeps the slow modes well conditioned (on (eta, eta-) the
    # rigid mode's m-step map is [[m+1, -m], [m, 1-m]] and cancels digits every sample): with
    # alpha = h^2 lam g and beta = 2 c g, eta+ = (1 - alpha) eta + (1 - beta) d + b u and
    # d+ = -alpha eta + (1 - beta) d + b u; the rigid mode (alpha = beta = 0) sums exactly.
    alpha, beta = h * h * lam * g, 2.0 * c * g
    step = np.zeros((len(lam), 2, 2))
    step[:, 0, 0], step[:, 0, 1] = 1.0 - alpha, 1.0 - beta
    step[:, 1, 0], step[:, 1, 1] = -alpha, 1.0 - beta
    power = np.broadcast_to(np.eye(2), step.shape).copy()
    gain = np.zeros((len(lam), 2, 2))
    for _ in range(m):  # power = step^m, gain = sum_i step^i [b, b]
        gain = np.einsum("jab,jbi->jai", step, gain)
        gain += b[:, None, :]
        power = np.einsum("jab,jbc->jac", step, power)
    hub, tip = sys_.output_gains([0, n])
    L = params.length
    read = np.zeros((len(SENSORS), 2, len(lam)))
    read[0, 0] = hub
    read[1, 1] = hub / h
    read[2, 0] = tip - L * hub
    read[3, 0] = tip
    # (w+ - 2 w + w-) / h^2 without the load: (-lam eta - 2c/h^2 d) / (1 + c)
    read[4, 0] = -tip * lam * g
    read[4, 1] = -tip * (2.0 * c / (h * h)) * g
    read_only(power, gain, read)
    return _ArmMaps(power, gain, read)


def _fine_step(settings: LoopSettings, params: ArmParameters) -> tuple[float, int]:
    """``(h, m)``: the fine step, checked against fd's stability limit, and ``Ts / h``."""
    ts, n_seg = settings.sample_time, settings.n_segments
    if settings.fd_time_step is None:
        target = min(FINE_STEP_TARGET, 0.5 * fd.max_stable_dt(params, n_seg))
        m = max(1, math.ceil(ts / target * (1 - 1e-12)))
        return ts / m, m
    h = settings.fd_time_step
    m = round(ts / h)
    if m < 1 or abs(m * h - ts) > 1e-9 * ts:
        raise ValueError(
            f"settings.fd_time_step must divide settings.sample_time = {ts!r} s into a whole number "
            f"of fine steps (sample_time / fd_time_step an integer >= 1), got {h!r} s "
            f"(ratio {ts / h:.6g})"
        )
    try:
        fd.check_time_step(ts / m, params, n_seg)
    except ValueError as exc:
        raise ValueError(f"settings.fd_time_step: {exc}") from None
    return ts / m, m


def arm_state_space(params: ArmParameters = ArmParameters(), settings: LoopSettings | None = None):
    """The arm as the loop sees it: a discrete state space at ``settings.sample_time``.

    Parameters
    ----------
    params : ArmParameters
        The arm (payload and damping ratio included).
    settings : LoopSettings, optional
        Default ``LoopSettings()``; its ``sample_time``, ``fd_time_step`` and ``n_segments``
        are used.

    Returns
    -------
    control.StateSpace
        Inputs ``("torque", "tip_force")`` (N m, N), held over each sample; outputs
        :data:`SENSORS` (noise-free). Strictly proper. States ``(eta_j^k, eta_j^k -
        eta_j^k-1)`` mode by mode (the modal coordinates of :func:`flexarm.fd.simulate`). Its
        response from rest is :func:`simulate`'s with the controller off and no noise or
        saturation. For frequency responses and checks: the controllers of this
        workbook are designed on identified models, not on this one.
    """
    import control

    settings = LoopSettings() if settings is None else settings
    h, m = _fine_step(settings, params)
    maps = _arm_maps(params, settings.n_segments, h, m)
    nm = maps.power.shape[0]
    A = np.zeros((2 * nm, 2 * nm))
    B = np.zeros((2 * nm, 2))
    C = np.zeros((len(SENSORS), 2 * nm))
    for j in range(nm):
        A[2 * j : 2 * j + 2, 2 * j : 2 * j + 2] = maps.power[j]
        B[2 * j : 2 * j + 2] = maps.gain[j]
        C[:, 2 * j] = maps.read[:, 0, j]
        C[:, 2 * j + 1] = maps.read[:, 1, j]
    return control.ss(
        A,
        B,
        C,
        np.zeros((len(SENSORS), 2)),
        settings.sample_time,
        inputs=["torque", "tip_force"],
        outputs=list(SENSORS),
    )


# --------------------------------------------------------------------------- the controller


@dataclass(frozen=True)
class _Controller:
    """``x+ = A x + B v + L (u_sat - u)``, ``u = C x + D v`` on ``v = select @ [r, y]``;
    states flagged in ``clamp`` hold while saturated if their step would push ``u`` further."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray  # (n_states,)
    D: np.ndarray  # (n_inputs,)
    select: np.ndarray  # (n_inputs, 6) over INPUTS
    L: np.ndarray  # (n_states,)
    clamp: np.ndarray  # (n_states,) bool


def _selection(names) -> np.ndarray:
    sel = np.zeros((len(names), len(INPUTS)))
    for i, name in enumerate(names):
        sel[i, INPUTS.index(name)] = 1.0
    return sel


def _controller(controller, inputs, ts, limit, anti_windup, anti_windup_gain) -> tuple[_Controller, tuple]:
    import control

    if controller is None:
        if inputs not in (None, ()):
            raise ValueError(f"inputs must be None or () with controller=None (off), got {inputs!r}")
        z = np.zeros(0)
        return _Controller(np.zeros((0, 0)), np.zeros((0, 0)), z, z, np.zeros((0, 6)), z, z.astype(bool)), ()
    if inputs is None:
        raise ValueError(f"inputs must name the controller's input signals (from {INPUTS}), got None")
    if isinstance(inputs, str) or not all(isinstance(v, str) for v in inputs):
        raise ValueError(f"inputs must be a tuple of names from {INPUTS}, got {inputs!r}")
    inputs = tuple(inputs)
    _check_names("inputs", inputs, INPUTS)
    if len(set(inputs)) != len(inputs):
        raise ValueError(f"inputs must not repeat a name, got {inputs!r}")
    if isinstance(controller, DiscretePID):
        if not math.isclose(controller.dt, ts, rel_tol=1e-9):
            raise ValueError(
                f"controller.dt must equal settings.sample_time = {ts!r} s, got {controller.dt!r} s"
            )
        if len(inputs) != 2 or inputs[0] != "reference" or inputs[1] == "reference":
            raise ValueError(
                f"inputs must be ('reference', sensor) for a DiscretePID, which acts on "
                f"reference - sensor; got {inputs!r}"
            )
        if controller.u_limits is not None and controller.u_limits != (-limit, limit):
            raise ValueError(
                f"controller.u_limits must be None or (-torque_limit, torque_limit) = "
                f"{(-limit, limit)!r}: the loop saturates the drive itself; got {controller.u_limits!r}"
            )
        # the parallel form of DiscretePID.step, states (integral, filtered error), on e = r - y
        pid = controller
        a_f = 1.0 - pid.dt / pid.tf if pid.kd != 0.0 else 0.0
        b_f = pid.dt / pid.tf if pid.kd != 0.0 else 0.0
        c_f = -pid.kd / pid.tf if pid.kd != 0.0 else 0.0
        d = pid.kp + (pid.kd / pid.tf if pid.kd != 0.0 else 0.0)
        A = np.diag([1.0, a_f])
        B = np.array([[pid.ki * pid.dt], [b_f]])
        select = np.zeros((1, len(INPUTS)))
        select[0, 0], select[0, INPUTS.index(inputs[1])] = 1.0, -1.0
        clamp = np.array([anti_windup, False])
        ctrl = _Controller(A, B, np.array([1.0, c_f]), np.array([d]), select, np.zeros(2), clamp)
        return ctrl, inputs
    if not isinstance(controller, control.StateSpace | control.TransferFunction):
        raise ValueError(
            "controller must be None, a DiscretePID, or a discrete control.StateSpace or "
            f"control.TransferFunction, got {type(controller).__name__}"
        )
    dt = controller.dt
    if dt is None or dt is True or dt is False or dt == 0 or not math.isclose(dt, ts, rel_tol=1e-9):
        raise ValueError(
            f"controller.dt must equal settings.sample_time = {ts!r} s (a discrete controller), got {dt!r}"
        )
    if controller.noutputs != 1:
        raise ValueError(f"controller must have 1 output (the torque), got {controller.noutputs}")
    if controller.ninputs != len(inputs):
        raise ValueError(
            f"inputs must name the controller's {controller.ninputs} inputs, got {len(inputs)}: {inputs!r}"
        )
    if isinstance(controller, control.TransferFunction):
        if not controller.issiso():
            raise ValueError("controller: give a multi-input controller as a control.StateSpace")
        num, den = np.trim_zeros(np.atleast_1d(controller.num[0][0]), "f"), controller.den[0][0]
        if len(num) > len(den):
            raise ValueError(
                f"controller must be proper, got numerator degree {len(num) - 1} > {len(den) - 1}"
            )
    ss = control.ss(controller)
    A, B, C, D = (np.asarray(x, dtype=float) for x in (ss.A, ss.B, ss.C, ss.D))
    C, D = C[0], D[0]
    n = A.shape[0]
    if not anti_windup:
        L = np.zeros(n)
    elif anti_windup_gain is not None:
        L = np.asarray(anti_windup_gain, dtype=float).reshape(-1)
        if L.shape != (n,) or not np.all(np.isfinite(L)):
            raise ValueError(
                f"anti_windup_gain must be {n} finite numbers (one per controller state), "
                f"got {anti_windup_gain!r}"
            )
    else:
        L = _conditioning_gain(A, B, C, D)
    return _Controller(A, B, C, D, _selection(inputs), L, np.zeros(n, dtype=bool)), inputs


def _spectral_radius(A) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0


def _conditioning_gain(A, B, C, D) -> np.ndarray:
    """Hanus' self-conditioning, ``L = B D' / (D D')``: the controller state follows as if the
    saturated torque were its own output (``A - L C``: for a PI, back-calculation with ``T_t =
    T_i``). Used when ``A - L C`` is stable; else, for a stable controller, no correction."""
    n = A.shape[0]
    if n == 0:
        return np.zeros(0)
    dd = float(D @ D)
    if dd > 0:
        L = B @ D / dd
        if _spectral_radius(A - np.outer(L, C)) < 1.0:
            return L
    if _spectral_radius(A) < 1.0:
        return np.zeros(n)
    raise ValueError(
        "anti_windup_gain must be given for this controller: it has poles on or outside the unit "
        f"circle (spectral radius {_spectral_radius(A):.6g}) and self-conditioning L = B D'/(D D') "
        "does not stabilise A - L C (e.g. for an observer-based controller pass the plant's input "
        "matrix, so that the estimator sees the saturated torque); or set anti_windup=False"
    )


def linear_controller(controller, inputs, sample_time: float = 1e-3):
    """The linear discrete system :func:`simulate` runs for ``controller``, saturation aside.

    Parameters
    ----------
    controller : DiscretePID, control.StateSpace or control.TransferFunction
        As for :func:`simulate`.
    inputs : tuple of str
        Its input signals, from :data:`INPUTS`, as for :func:`simulate`.
    sample_time : float
        The loop's sampling period (s); the controller's ``dt`` must equal it.

    Returns
    -------
    control.StateSpace
        Inputs named ``inputs`` (in rad, rad/s, m, m/s^2 as :data:`INPUTS` says), output
        ``"torque"`` (N m), ``dt = sample_time``: the realisation the loop steps (a
        DiscretePID in its parallel form, states integral and filtered error, on ``reference
        - sensor``). What a controller exports for others to check.

    Raises
    ------
    ValueError
        As :func:`simulate` does for the controller and its inputs.
    """
    import control

    ts = check_finite_positive("sample_time", sample_time)
    ctrl, inputs = _controller(controller, inputs, ts, math.inf, False, None)
    if not inputs:
        raise ValueError("controller must not be None (off) for linear_controller")
    cols = [INPUTS.index(name) for name in inputs]
    sel = ctrl.select[:, cols]
    return control.ss(
        ctrl.A,
        ctrl.B @ sel,
        ctrl.C[None, :],
        (ctrl.D @ sel)[None, :],
        ts,
        inputs=list(inputs),
        outputs=["torque"],
    )


def tracking_gain(controller, tracking_time: float) -> np.ndarray:
    """An anti-windup gain ``L`` for :func:`simulate` that tracks the saturation in ``tracking_time``.

    Parameters
    ----------
    controller : control.StateSpace or control.TransferFunction
        Discrete, one output; realised by ``control.ss`` exactly as :func:`simulate` does.
    tracking_time : float
        ``T_t`` (s), > 0: the poles of the controller on or outside the unit circle (its
        integrators) become ``exp(-dt / T_t)`` (spread by 1 % when several) in the observer
        form ``A - L C``; its stable poles stay. Astrom and Hagglund suggest ``T_t = sqrt(T_i
        T_d)`` for a PID.

    Returns
    -------
    numpy.ndarray
        ``L``, one entry per controller state, for ``anti_windup_gain``.

    Raises
    ------
    ValueError
        For a non-positive ``tracking_time``, or a controller whose poles cannot be placed
        from its output (unobservable integrators, or repeated stable poles).

    Notes
    -----
    Self-conditioning, the default of :func:`simulate`, tracks with ``T_t = D / K_i`` for a
    PID, which its derivative term ``K_d / T_f`` in ``D`` makes far too slow: use this then.
    """
    import control
    from scipy.signal import place_poles

    T = check_finite_positive("tracking_time", tracking_time)
    if not isinstance(controller, control.StateSpace | control.TransferFunction):
        raise ValueError(
            "controller must be a control.StateSpace or control.TransferFunction, "
            f"got {type(controller).__name__}"
        )
    ss = control.ss(controller)
    A, C = np.asarray(ss.A, dtype=float), np.asarray(ss.C, dtype=float)
    if C.shape[0] != 1 or not ss.dt:
        raise ValueError(f"controller must be discrete with 1 output, got dt={ss.dt!r}, {C.shape[0]} outputs")
    poles = np.linalg.eigvals(A)
    bad = np.abs(poles) >= 1.0 - 1e-9
    z_t = math.exp(-ss.dt / T)
    poles[bad] = z_t * (1.0 - 0.01 * np.arange(int(bad.sum())))
    try:
        return place_poles(A.T, C.T, poles).gain_matrix[0].copy()
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ValueError(
            f"controller: cannot place the tracking poles {poles!r} from its output ({exc})"
        ) from None


# --------------------------------------------------------------------------- the loop kernels


def _loop_numpy(maps, ctrl, r, ff, d_hub, f_tip, noise, limit):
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


_NUMBA_KERNEL = None


def _numba_kernel():
    """The per-sample loop compiled by numba (cached on disk), or None without numba."""
    global _NUMBA_KERNEL
    if _NUMBA_KERNEL is None:
        try:
            import numba
        except ImportError:  # pragma: no cover - numba is pinned in requirements.txt
            return None
        _NUMBA_KERNEL = numba.njit(cache=True, fastmath=False)(_loop_scalar)
    return _NUMBA_KERNEL


def _loop_scalar(power, gain, read, A, B, C, D, select, L, clamp, r, ff, d_hub, f_tip, noise, limit,
                 clean, measured, u_cmd, u_app):  # fmt: skip
    """The per-sample loop in scalar form, for numba (same arithmetic as _loop_numpy)."""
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


def _run(method, maps, ctrl, r, ff, d_hub, f_tip, noise, limit):
    """The per-sample loop by ``method``: numba's (``"auto"`` when it imports) or numpy's."""
    kernel = _numba_kernel() if method in ("auto", "numba") else None
    if method == "numba" and kernel is None:  # pragma: no cover
        raise ValueError("method='numba' needs numba, which does not import here")
    if kernel is not None:
        return _loop_compiled(kernel, maps, ctrl, r, ff, d_hub, f_tip, noise, limit)
    return _loop_numpy(maps, ctrl, r, ff, d_hub, f_tip, noise, limit)


# --------------------------------------------------------------------------- the entry point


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
    """Run the FD arm from rest in the digital loop of the module docstring.

    Parameters
    ----------
    controller : None, DiscretePID, control.StateSpace or control.TransferFunction
        ``None``: off, the torque is the feed-forward alone. A state space or transfer
        function must be discrete with ``dt == settings.sample_time`` and have one output, the
        torque (N m), and one input per name of ``inputs`` (a transfer function: SISO). A
        :class:`~flexarm.pid.DiscretePID` (``dt == sample_time``) acts on
        ``reference - sensor``.
    duration : float
        Simulated time (s): ``round(duration / sample_time)`` controller samples, at least 1.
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
        not divide ``sample_time`` or breaks the FD stability limit, a controller of another
        ``dt``, an unknown or repeated input name, a non-finite reference, and so on.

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
      ``K_d / T_f`` in ``D``): give it :func:`tracking_gain` instead;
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
    if not isinstance(params, ArmParameters):
        raise ValueError(f"params must be an ArmParameters, got {type(params).__name__}")
    settings = LoopSettings() if settings is None else settings
    if not isinstance(settings, LoopSettings):
        raise ValueError(f"settings must be a LoopSettings, got {type(settings).__name__}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    ts, limit = settings.sample_time, settings.torque_limit
    duration = check_finite_positive("duration", duration)
    n = round(duration / ts)
    if n < 1:
        raise ValueError(f"duration must hold at least 1 sample of {ts!r} s, got {duration!r} s")
    h, m = _fine_step(settings, params)
    ctrl, inputs = _controller(controller, inputs, ts, limit, settings.anti_windup, anti_windup_gain)
    r = _per_sample("reference", reference, n, scalar_ok=True)
    ff = _per_sample("feedforward", feedforward, n, scalar_ok=False)
    if disturbance is None:
        disturbance = Disturbance()
    if not isinstance(disturbance, Disturbance):
        raise ValueError(f"disturbance must be a Disturbance or None, got {type(disturbance).__name__}")
    d_hub, f_tip = disturbance.signals(n, ts)
    rng = np.random.default_rng(settings.seed)
    noise = rng.standard_normal((n, len(SENSORS))) * settings.noise.as_array()
    maps = _arm_maps(params, settings.n_segments, h, m)
    clean, measured, u_cmd, u_app = _run(method, maps, ctrl, r, ff, d_hub, f_tip, noise, limit)
    fine = {}
    if fine_output:  # the same kernel at the fine step (m = 1), replaying the applied loads
        fine_maps = _arm_maps(params, settings.n_segments, h, 1)
        n_fine = n * m
        loads = (np.repeat(u_app + d_hub, m), np.repeat(f_tip, m))
        off = _controller(None, None, ts, limit, False, None)[0]
        zero = np.zeros(n_fine)
        y = _run(method, fine_maps, off, zero, loads[0], zero, loads[1], np.zeros((n_fine, 5)), math.inf)[0]
        fine = {
            "t_fine": np.arange(n_fine) * h,
            "hub_angle_fine": np.ascontiguousarray(y[:, 0]),
            "tip_deflection_fine": np.ascontiguousarray(y[:, 2]),
            "tip_displacement_fine": np.ascontiguousarray(y[:, 3]),
        }
    cols = [np.ascontiguousarray(a) for a in (*clean.T, *measured.T)]
    t = np.arange(n) * ts
    read_only(t, r, u_cmd, u_app, ff, d_hub, f_tip, *cols, *fine.values())
    return LoopResult(
        t=t, reference=r, clean=Sensors(*cols[:5]), measured=Sensors(*cols[5:]),
        torque_commanded=u_cmd, torque_applied=u_app, feedforward=ff, hub_disturbance=d_hub,
        tip_force=f_tip, inputs=inputs, settings=settings, params=params, fd_time_step=h,
        steps_per_sample=m, **fine,
    )  # fmt: skip
