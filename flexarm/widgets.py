"""The interactive explorer of notebook 07: payload, torque, grid, plant model, PID, disturbance.

Beyond the paper's PID plants, the plant ``"arm_loop"`` is the FD arm in the laboratory loop
of :mod:`flexarm.arm_loop` (1 ms, torque saturated at +-1 N m, noisy sensors) under one of the
vibration controllers of :mod:`flexarm.vibration` (:data:`CONTROLLERS`, designed once on the
identified models of notebook 09), with a hub load-torque step.

The computation is the pure function :func:`explore` (settings in, arrays and numbers out), so
that tests and the benchmark drive it without a browser; :func:`plot_result` draws it and
:class:`Explorer` wires both to ipywidgets.
"""

from __future__ import annotations

import dataclasses
import html
import io
import math
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import datasets, fd, signals
from ._checks import (
    check_bool,
    check_finite,
    check_finite_positive,
    check_int,
    check_memory,
    check_real,
    read_only,
)
from .params import ArmParameters

__all__ = [
    "CONTROLLERS",
    "DISTURBANCES",
    "PLANTS",
    "Explorer",
    "ExplorerResult",
    "ExplorerSettings",
    "explore",
    "plot_result",
    "torque_limits",
    "vibration_designs",
]

#: The plant models the PID can be closed around.
PLANTS = {
    "eq16": "paper's Eq. (16)",
    "arx": "ARX identified from the FD arm",
    "narx": "NARX network (notebook 03)",
    "arm": "FD arm itself",
    "arm_loop": "FD arm in the lab loop (1 ms, ±1 N m)",
}
#: The vibration controllers the plant "arm_loop" runs (:func:`flexarm.vibration.design_controllers`).
CONTROLLERS = {
    "lqg": "LQG (dlqr + Kalman)",
    "collocated": "collocated hub PD + deflection rate",
    "pid_tip": "tip PID (tune_pid)",
    "pid_optimised": "optimised PID (ITAE + torque)",
    "zvd_pd": "ZVD-shaped bang-bang + hub PD",
    "zv_pd": "ZV-shaped bang-bang + hub PD",
    "bang_bang_pd": "bang-bang + hub PD",
}
#: Output disturbances (normalised output units), as in notebooks 05 and 06.
DISTURBANCES = {"none": "none", "step": "step", "repeating": "repeating sequence"}
_REFERENCES = {"step": "step", "bang_bang": "bang-bang torque"}


_START = 0.1  # s, when the torque pulses and the step reference start
_MAX_HORIZON = 3600.0  # s, the longest simulated time
_MIN_SAMPLES = 1000  # samples a run needs at least (for the FRF and the step metrics)
_FIXED_DT = {"eq16": 4e-5, "narx": 4e-5}  # s, the sampling period of the fixed models
#: The fields the plant "arm_loop" depends on (the others are the PID plants').
_ARM_LOOP_FIELDS = ("plant", "controller", "payload_g", "n_segments", "load_torque")


@dataclass(frozen=True)
class ExplorerSettings:
    """What the explorer's controls set; validated like every parameter block.

    Attributes
    ----------
    payload_g : float
        Tip payload (g), 0 to 100.
    torque_amplitude : float
        Bang-bang torque amplitude (N m), > 0.
    pulse_width : float
        Duration of each bang-bang pulse (s), > 0.
    n_segments : int
        FD segments, 8 to 40.
    plant : str
        The plant model the loop is closed around, a key of :data:`PLANTS`.
    reference : str
        ``"step"`` (with overshoot and steady-state error) or ``"bang_bang"`` (the
        normalised bang-bang torque, as in Figs. 16 and 21).
    auto_tune : bool
        Tune the PID for ``phase_margin``, or use the manual gains.
    phase_margin : float
        Target phase margin (deg), in (0, 90).
    kp, ki, kd : float
        Manual PID gains: proportional, integral (1/s), derivative (s).
    disturbance : str
        The output disturbance, a key of :data:`DISTURBANCES`.
    horizon : float
        Simulated time (s), > 0.
    dt : float
        Sampling period (s), > 0; default the paper's 0.04 ms.
    controller : str
        For the plant ``"arm_loop"``: the vibration controller, a key of :data:`CONTROLLERS`.
    load_torque : float
        For the plant ``"arm_loop"``: the hub load-torque step (N m), in [-1, 1], applied at
        the slew task's ``step_time`` (3.5 s), added to the motor's torque after its saturation.

    Notes
    -----
    The plant ``"arm_loop"`` runs the slew task of :class:`flexarm.vibration.SlewTask` (6.5 s
    at the loop's 1 ms) on the damped FD arm (``damping_ratio`` 0.01, notebook 09's) with
    ``payload_g`` and ``n_segments``: it does not use ``torque_amplitude``, ``pulse_width``,
    ``reference``, ``auto_tune``, ``phase_margin``, the gains, ``disturbance``, ``horizon`` or
    ``dt``. The PID plants do not use ``controller`` or ``load_torque``.

    Raises
    ------
    ValueError
        If a field is out of its range, naming the field.
    """

    payload_g: float = 0.0  # tip payload (g), 0 to 100
    torque_amplitude: float = 0.3  # bang-bang amplitude (N m), > 0
    pulse_width: float = 0.3  # duration of each bang-bang pulse (s), > 0
    n_segments: int = 20  # FD segments, 8 to 40
    plant: str = "arx"  # a key of PLANTS
    reference: str = "step"  # "step" (overshoot, steady-state error) or "bang_bang"
    auto_tune: bool = True  # tune the PID for phase_margin, or use the manual gains
    phase_margin: float = 60.0  # target phase margin (deg), in (0, 90)
    kp: float = 0.0  # manual proportional gain
    ki: float = 0.0  # manual integral gain (1/s)
    kd: float = 0.0  # manual derivative gain (s)
    disturbance: str = "none"  # a key of DISTURBANCES
    horizon: float = 1.0  # simulated time (s), in (0.1, 3600], at least 1000 samples of dt
    dt: float = 4e-5  # sampling period (s), the paper's; the only one for plant "eq16" or "narx"
    controller: str = "lqg"  # plant "arm_loop": a key of CONTROLLERS
    load_torque: float = 0.1  # plant "arm_loop": hub load-torque step (N m) at 3.5 s, in [-1, 1]

    def __post_init__(self):
        check_real("payload_g", self.payload_g, low=0.0, high=100.0)
        check_finite_positive("torque_amplitude", self.torque_amplitude)
        check_finite_positive("pulse_width", self.pulse_width)
        check_int("n_segments", self.n_segments, low=8, high=40)
        for name, allowed in (
            ("plant", PLANTS),
            ("reference", _REFERENCES),
            ("disturbance", DISTURBANCES),
            ("controller", CONTROLLERS),
        ):
            value = getattr(self, name)
            if not isinstance(value, str) or value not in allowed:
                raise ValueError(f"{name} must be one of {tuple(allowed)}, got {value!r}")
        check_bool("auto_tune", self.auto_tune)
        check_real("phase_margin", self.phase_margin, low=0.0, high=90.0, low_open=True, high_open=True)
        for name in ("kp", "ki", "kd"):
            check_finite(name, getattr(self, name))
        check_real("load_torque", self.load_torque, low=-1.0, high=1.0)
        # the torque pulses and the step reference start at 0.1 s
        check_real("horizon", self.horizon, low=_START, low_open=True, high=_MAX_HORIZON)
        dt = check_finite_positive("dt", self.dt)
        if self.plant in _FIXED_DT:
            # Eq. (16) and the network are models of the paper's record: they run at its rate
            if not math.isclose(dt, _FIXED_DT[self.plant], rel_tol=1e-9):
                raise ValueError(
                    f"dt must be {_FIXED_DT[self.plant]!r} s for plant={self.plant!r} (the model's "
                    f"sampling period), got {dt!r}"
                )
        else:  # the ARX model is identified from, and the arm is, the FD arm sampled at dt
            fd.check_time_step(dt, ArmParameters(payload=self.payload_g / 1000), self.n_segments)
        n = int(round(self.horizon / dt))
        if n < _MIN_SAMPLES:
            raise ValueError(
                f"horizon / dt must give at least {_MIN_SAMPLES} samples, got horizon={self.horizon!r} s / "
                f"dt={dt!r} s = {n} samples"
            )
        # a dozen signals of n samples (time, references, disturbance, free run, loops, torques)
        check_memory("horizon", self.horizon, 8.0 * 16 * n, f"{n} samples at dt={dt!r} s")


@dataclass(frozen=True)
class ExplorerResult:
    """What :func:`explore` computes. Signals are normalised as in ``paper_record()``.

    The arrays are read-only and may be shared with other results (they come from caches).

    Attributes
    ----------
    settings : ExplorerSettings
        The settings it was computed for.
    t : numpy.ndarray
        Sample times (s).
    reference : numpy.ndarray
        The reference ``r`` (normalised output).
    disturbance : numpy.ndarray
        The output disturbance ``d`` (normalised output); for the plant ``"arm_loop"`` the hub
        load torque (N m).
    y_open : numpy.ndarray
        Uncontrolled: the plant driven by the bang-bang torque (normalised output); for the
        plant ``"arm_loop"`` the tip displacement (m) of the open-loop bang-bang slew (design
        ``"bang_bang"``) without the load torque (under a load step the open-loop arm spins up).
    y_closed : numpy.ndarray
        Controlled: the PID loop's output (normalised output); for ``"arm_loop"`` the tip
        displacement (m) under the chosen controller (noise-free: the arm's own, not the
        sensor's).
    control_torque : numpy.ndarray
        The PID's torque (N m); for ``"arm_loop"`` the torque the drive applies (controller
        plus feed-forward, saturated).
    frf_freq : numpy.ndarray
        FRF frequencies (Hz).
    frf_open : numpy.ndarray
        ``|H|`` uncontrolled, torque to output, under the bang-bang torque (an estimate from
        the simulated signals); for ``"arm_loop"``, hub load torque to tip deflection (m/N m)
        of the arm alone, from :func:`flexarm.arm_loop.arm_state_space` by
        ``control.frequency_response``.
    frf_closed : numpy.ndarray
        ``|H|`` controlled, bang-bang reference to output; for ``"arm_loop"``, hub load torque
        to tip deflection with the controller's linear system
        (:func:`flexarm.arm_loop.linear_controller`) in the loop, no saturation or noise.
    resonances : numpy.ndarray
        Exact resonances of the arm with this payload (Hz), the first three.
    gains : tuple of float
        ``(kp, ki, kd)`` used; nan when no PID design exists.
    phase_margin : float
        Achieved phase margin (deg); nan for manual gains (not assessed) or when no PID
        design exists.
    overshoot : float
        Overshoot (%) of the step response, measured against the reference; nan for the
        bang-bang reference, or when the loop is unstable, diverged or does not settle
        within the horizon.
    steady_state_error : float
        ``|r - y|`` at the end (normalised output); nan when the loop is unstable or diverged.
    max_pole : float
        Largest closed-loop pole modulus (``>= 1``: unstable); nan for the NARX plant or
        when no PID design exists. For ``"arm_loop"``, of the linear loop of ``frf_closed``.
    settling_time : float
        ``"arm_loop"``: the slew's 2 % settling time on the tip displacement (s,
        :func:`flexarm.vibration.slew_metrics`; inf if it does not settle); nan otherwise.
    residual_rms : float
        ``"arm_loop"``: the tip-deflection RMS (m) in the 2 s after the slew command; nan
        otherwise.
    message : str
        Empty, or why a part could not be computed (e.g. no PID design exists).
    seconds : float
        Compute time of :func:`explore` (s).
    """

    settings: ExplorerSettings
    t: np.ndarray
    reference: np.ndarray
    disturbance: np.ndarray
    y_open: np.ndarray
    y_closed: np.ndarray
    control_torque: np.ndarray
    frf_freq: np.ndarray
    frf_open: np.ndarray
    frf_closed: np.ndarray
    resonances: np.ndarray
    gains: tuple[float, float, float]
    phase_margin: float
    overshoot: float
    steady_state_error: float
    max_pole: float
    message: str
    seconds: float
    settling_time: float = float("nan")
    residual_rms: float = float("nan")


@lru_cache(maxsize=32)
def _identified_arx(params: ArmParameters, n_segments: int, dt: float):
    from . import arx

    # notebooks 02 and 05's recipe: order 2, recursive least squares on the first half
    rec = datasets.paper_record(params=params, n_segments=n_segments, dt=dt)
    half = rec.n // 2
    return arx.ARXModel.fit(rec.u[:half], rec.y[:half], 2, 2, dt=dt), rec.y_scale


@lru_cache(maxsize=32)
def _arm(params: ArmParameters, n_segments: int, dt: float, y_scale: float):
    from . import pid

    return pid.arm_plant(
        params, dt, n_segments=n_segments, u_scale=datasets.PAPER_TORQUE["amplitude"], y_scale=y_scale
    )


@lru_cache(maxsize=1)
def _narx_model():
    from . import narx

    return narx.trained_model()


def _plant(s: ExplorerSettings, params: ArmParameters):
    """The plant the loop is closed around, in normalised units."""
    from . import arx

    if s.plant == "eq16":
        return arx.PAPER_EQ16.to_tf()
    if s.plant == "narx":
        return _narx_model()
    model, y_scale = _identified_arx(params, s.n_segments, s.dt)
    if s.plant == "arx":
        return model.to_tf()
    # the arm itself, in the units of its own identification record
    return _arm(params, s.n_segments, s.dt, y_scale)


def _tuning_model(s: ExplorerSettings, params: ArmParameters):
    """The linear model the PID is auto-tuned on."""
    from . import pid

    if s.plant == "narx":
        # tuned as notebook 06 does: linearised at the output the loop holds (y = 1), since
        # at rest the network is locally unstable and no PID meets the phase margin there
        return pid.linearize_narx(_narx_model(), s.dt, u0=None, y0=1.0)
    if s.plant == "arm":
        # A PID cannot be tuned on the undamped arm directly (its tip output is non-collocated:
        # no design reaches the phase margin), so the controller is the one tuned on the ARX
        # model that stands for it.
        return _identified_arx(params, s.n_segments, s.dt)[0].to_tf()
    return _plant(s, params)


def _disturbance(kind: str, t: np.ndarray) -> np.ndarray:
    if kind == "step":
        return signals.step(t, amplitude=0.1, t_step=0.5 * t[-1])
    if kind == "repeating":
        return signals.repeating_sequence(t, [0.0, 0.05, 0.1], [0.0, 0.1, 0.0])
    return np.zeros_like(t)


def _frf_mag(u, y, fs):
    from . import validation

    r = validation.frf(u, y, fs, nperseg=min(len(u), 8192))
    return r.f, np.abs(r.H)


def explore(settings: ExplorerSettings = ExplorerSettings()) -> ExplorerResult:
    """Compute everything the explorer shows for one set of control values.

    The bang-bang torque (``torque_amplitude``, two pulses of ``pulse_width`` from 0.1 s)
    drives the uncontrolled plant; the PID loop tracks the chosen reference (a unit step, or
    the normalised bang-bang torque as in Figs. 16 and 21) with the chosen output disturbance.
    The identified ARX model is re-identified from the FD arm with this payload and grid; the
    paper's Eq. (16) and the NARX network are fixed models and do not see the payload.

    Each part (the plant's free run, the controller, each closed loop) is cached under the
    settings it depends on alone, so that a change of one control recomputes only the parts
    that see it: a new phase margin re-tunes and re-runs the loops but not the free run, and
    switching the reference to the bang-bang torque runs no loop (it ran already, for the FRF
    of a stable loop).

    The plant ``"arm_loop"`` instead runs the slew of :class:`flexarm.vibration.SlewTask` on
    the FD arm in :mod:`flexarm.arm_loop`'s loop, twice (:func:`flexarm.vibration.run_task`):
    open loop (the bang-bang design, no load) and under the chosen design of
    :func:`vibration_designs` with the hub load-torque step ``load_torque`` at 3.5 s; its FRF is
    the load torque to the tip deflection of the linear loop (see :class:`ExplorerResult`).
    The runs are cached by (controller, payload, grid, load), the FRF by (controller,
    payload, grid).

    Examples
    --------
    >>> r = explore(ExplorerSettings(plant="eq16", horizon=0.2))
    >>> r.phase_margin > 59.0
    True
    """

    if not isinstance(settings, ExplorerSettings):
        raise ValueError(f"settings must be an ExplorerSettings, got {type(settings).__name__}")
    start = time.perf_counter()
    s = settings
    if s.plant == "arm_loop":
        core = _arm_loop_core(_only(s, _ARM_LOOP_FIELDS))
    else:
        core = _core(_only(s, _plant_fields(s) + _controller_fields(s) + _SIGNAL_FIELDS + ("reference",)))
    return ExplorerResult(
        settings=s,
        resonances=_resonances(ArmParameters(payload=s.payload_g / 1000)),
        seconds=time.perf_counter() - start,
        **{f.name: getattr(core, f.name) for f in dataclasses.fields(core)},  # shared, read-only
    )


def clear_caches() -> None:
    """Forget every cached part (models, controllers, runs): the next update recomputes all.

    The vibration designs of :func:`vibration_designs` are kept: they are made once a session."""
    for f in (_identified_arx, _arm, _narx_model, _signals, _open_part, _controller_part, _loop_part, _core,
              _resonances, _arm_loop_run, _arm_loop_frf, _arm_loop_core):
        f.cache_clear()


# --- the parts of explore(), each cached under the settings it depends on ---------------------

#: The fields the bang-bang torque and the time axis depend on; and the disturbance too.
_TORQUE_FIELDS = ("torque_amplitude", "pulse_width", "horizon", "dt")
_SIGNAL_FIELDS = (*_TORQUE_FIELDS, "disturbance")


def _only(s: ExplorerSettings, names) -> ExplorerSettings:
    """``s`` with every field but ``names`` at its default: the cache key of a part that
    depends on those fields alone."""
    return ExplorerSettings(**{n: getattr(s, n) for n in names})


def _plant_fields(s: ExplorerSettings) -> tuple[str, ...]:
    # Eq. (16) and the network do not see the arm: their parts are shared across payloads
    # and grids
    if s.plant in ("eq16", "narx"):
        return ("plant", "dt")
    return ("plant", "payload_g", "n_segments", "dt")


def _controller_fields(s: ExplorerSettings) -> tuple[str, ...]:
    return ("auto_tune", "phase_margin") if s.auto_tune else ("auto_tune", "kp", "ki", "kd")


@lru_cache(maxsize=16)
def _signals(k: ExplorerSettings):
    """(t, normalised bang-bang torque, output disturbance) of the fields in _SIGNAL_FIELDS."""
    n = int(round(k.horizon / k.dt))
    t = signals.time_vector(n, k.dt)
    torque = signals.bang_bang(t, k.torque_amplitude, 0.1, 0.1 + k.pulse_width, 0.1 + 2 * k.pulse_width)
    u_bb = torque / datasets.PAPER_TORQUE["amplitude"]  # normalised as the record is
    return read_only(t, u_bb, _disturbance(k.disturbance, t))


@lru_cache(maxsize=16)
def _open_part(k: ExplorerSettings):
    """The uncontrolled plant under the bang-bang torque: (y, FRF frequencies, |H|, message)."""
    params = ArmParameters(payload=k.payload_g / 1000)
    _, u_bb, _ = _signals(_only(k, _SIGNAL_FIELDS))
    y_open = _open_loop(_plant(k, params), u_bb, k, params)
    finite = np.isfinite(y_open)
    message = ""
    if finite.all():
        f_open, h_open = _frf_mag(u_bb, y_open, 1 / k.dt)
    else:  # a diverged free run: no FRF, the curve up to the divergence is still drawn
        message = f"the uncontrolled model diverged at sample {int(np.argmin(finite))}"
        f_open = _frf_mag(u_bb, np.zeros_like(u_bb), 1 / k.dt)[0]
        h_open = np.full(len(f_open), np.nan)
    return (*read_only(y_open, f_open, h_open), message)


@lru_cache(maxsize=64)
def _controller_part(k: ExplorerSettings):
    """(controller or None, achieved phase margin, largest closed-loop pole modulus, message).

    Auto-tuned controllers are tuned on the plant's tuning model (see :func:`_tuning_model`)."""
    from . import pid

    params = ArmParameters(payload=k.payload_g / 1000)
    message = ""
    if k.auto_tune:
        try:
            tuned = pid.tune_pid(_tuning_model(k, params), k.phase_margin)
            ctrl, pm = tuned.controller, tuned.phase_margin
        except ValueError as exc:
            return None, float("nan"), float("nan"), f"no PID design: {exc}"
    else:
        ctrl, pm = pid.DiscretePID(k.kp, k.ki, k.kd, dt=k.dt), float("nan")
    max_pole = float("nan")
    if k.plant != "narx":
        max_pole = float(np.max(np.abs(pid.closed_loop_poles(_plant(k, params), ctrl))))
        if max_pole >= 1.0:
            message = f"unstable closed loop: largest pole |z| = {max_pole:.6f}"
    return ctrl, pm, max_pole, message


def _loop_key(s: ExplorerSettings, reference: str) -> ExplorerSettings:
    # the unit step does not see the torque settings; the bang-bang reference is the torque
    fields = _SIGNAL_FIELDS if reference == "bang_bang" else ("disturbance", "horizon", "dt")
    return _only(s, _plant_fields(s) + _controller_fields(s) + fields)


@lru_cache(maxsize=32)
def _loop_part(k: ExplorerSettings, reference: str):
    """The PID loop with a reference ("step" or "bang_bang") and the disturbance:
    (y, u, message); NaN arrays and the reason when the loop failed."""
    from . import pid

    ctrl = _controller_part(_only(k, _plant_fields(k) + _controller_fields(k)))[0]
    t, u_bb, dist = _signals(_only(k, _SIGNAL_FIELDS))
    r = signals.step(t, 1.0, 0.1) if reference == "step" else u_bb
    plant = _plant(k, ArmParameters(payload=k.payload_g / 1000))
    try:
        loop = pid.closed_loop(plant, ctrl, r, dist)
    except (ValueError, OverflowError) as exc:
        nan = np.full(len(t), np.nan)
        return (*read_only(nan), nan, f"closed loop failed: {exc}")
    return (*read_only(loop.y, loop.u), "")


@dataclass(frozen=True)
class _Core:
    """What :func:`explore` computes for the plant, controller and signals (read-only arrays):
    the fields of :class:`ExplorerResult` that are cached together."""

    t: np.ndarray
    reference: np.ndarray
    disturbance: np.ndarray
    y_open: np.ndarray
    y_closed: np.ndarray
    control_torque: np.ndarray
    frf_freq: np.ndarray
    frf_open: np.ndarray
    frf_closed: np.ndarray
    gains: tuple[float, float, float]
    phase_margin: float
    overshoot: float
    steady_state_error: float
    max_pole: float
    message: str
    settling_time: float = float("nan")
    residual_rms: float = float("nan")


@lru_cache(maxsize=16)
def _core(s: ExplorerSettings) -> _Core:
    from . import pid

    t, u_bb, dist = _signals(_only(s, _SIGNAL_FIELDS))
    reference = read_only(signals.step(t, 1.0, 0.1))[0] if s.reference == "step" else u_bb
    ctrl, pm, max_pole, message = _controller_part(_only(s, _plant_fields(s) + _controller_fields(s)))
    messages = [message]
    y_open, f_open, h_open, open_message = _open_part(_only(s, _plant_fields(s) + _TORQUE_FIELDS))
    messages.append(open_message)
    nan = read_only(np.full(len(t), np.nan))[0]
    y_closed, u_ctrl, h_closed = nan, nan, read_only(np.full_like(h_open, np.nan))[0]
    if ctrl is not None:
        y_closed, u_ctrl, loop_message = _loop_part(_loop_key(s, s.reference), s.reference)
        messages.append(loop_message)
        if not loop_message and not max_pole >= 1.0:  # an unstable loop's FRF means nothing
            # the bang-bang loop: run already when it is the reference
            y_bb, _, bb_message = _loop_part(_loop_key(s, "bang_bang"), "bang_bang")
            messages.append(bb_message)
            if not bb_message:
                h_closed = read_only(_frf_mag(u_bb, y_bb, 1 / s.dt)[1])[0]
    overshoot, sse = float("nan"), float("nan")
    if np.all(np.isfinite(y_closed)) and not max_pole >= 1.0:
        sse = float(abs(reference[-1] - y_closed[-1]))
        if s.reference == "step":
            try:
                m = pid.step_metrics(t, y_closed, reference, t_step=0.1)
            except ValueError as exc:
                messages.append(f"no step metrics: {exc}")
            else:
                overshoot = m.overshoot  # against the reference; NaN if the loop does not settle
                if not m.settled:
                    sse = float("nan")
                    messages.append("the closed loop does not settle within the horizon: no overshoot "
                                    "or steady-state error")
    gains = (ctrl.kp, ctrl.ki, ctrl.kd) if ctrl is not None else (np.nan, np.nan, np.nan)
    return _Core(
        t=t,
        reference=reference,
        disturbance=dist,
        y_open=y_open,
        y_closed=y_closed,
        control_torque=read_only(u_ctrl * datasets.PAPER_TORQUE["amplitude"])[0],
        frf_freq=f_open,
        frf_open=h_open,
        frf_closed=h_closed,
        gains=gains,
        phase_margin=pm,
        overshoot=overshoot,
        steady_state_error=sse,
        max_pole=max_pole,
        message="; ".join(m for m in messages if m),
    )


# --- the plant "arm_loop": the vibration controllers on the FD arm in the lab loop ------------

#: The arm of notebook 09 (and of flexarm.vibration's designs): modal damping 0.01.
_LOOP_DAMPING = 0.01


def vibration_designs() -> dict:
    """The controllers :data:`CONTROLLERS` names, designed once and kept for the session.

    :func:`flexarm.vibration.design_controllers` on :func:`flexarm.vibration.identified_models`
    (notebook 09's identification at 0 g, cached on disk): some 10 s the first time a session
    selects the plant ``"arm_loop"`` (a minute more if the identification is not cached yet),
    nothing after. Returns the dict of :class:`flexarm.vibration.ControllerDesign`.
    """
    return dict(_designs())


@lru_cache(maxsize=1)
def _designs():
    from . import vibration

    return tuple(vibration.design_controllers(vibration.identified_models()).items())


def _slew_task(load_torque: float):
    from . import vibration

    # the slew of notebook 10, with the explorer's load-torque step and no impulse
    return vibration.SlewTask(step=load_torque, impulse=0.0)


def _loop_settings(n_segments: int):
    from . import arm_loop

    return arm_loop.LoopSettings(n_segments=n_segments)


@lru_cache(maxsize=32)
def _arm_loop_run(name: str, payload_g: float, n_segments: int, load_torque: float):
    """The slew of design ``name`` on the arm: (LoopResult, SlewMetrics or None, message)."""
    from . import vibration

    designs = vibration_designs()
    if name not in designs:
        return None, None, f"no {name!r} design: {designs['bang_bang'].parameters.get('tip_pid_errors')}"
    task = _slew_task(load_torque)
    run = vibration.run_task(
        designs[name],
        task,
        payload=payload_g / 1000,
        damping_ratio=_LOOP_DAMPING,
        settings=_loop_settings(n_segments),
    )
    return run, task, ""


def _frequency_response(A, B, C, D, z, blocks: int = 0) -> np.ndarray:
    """``C (zI - A)^-1 B + D`` at each ``z``: (n_z, outputs, inputs). With ``blocks``, ``A`` is
    block-diagonal in square blocks of that size (the arm's modes), solved block by block."""
    n = A.shape[0]
    if blocks:  # the arm: n/blocks independent blocks, a batch of small solves
        nb = n // blocks
        idx = np.arange(nb)[:, None] * blocks + np.arange(blocks)
        a = A[idx[:, :, None], idx[:, None, :]]  # (nb, b, b)
        m = z[:, None, None, None] * np.eye(blocks) - a[None]
        x = np.linalg.solve(m, np.broadcast_to(B[idx][None], (len(z), nb, blocks, B.shape[1])))
        x = x.reshape(len(z), n, B.shape[1])  # (zI - A)^-1 B, the states in their order
        x = x[:, np.argsort(idx.ravel())]
    else:
        x = np.linalg.solve(z[:, None, None] * np.eye(n) - A[None], np.broadcast_to(B, (len(z), *B.shape)))
    return C[None] @ x + D[None]


@lru_cache(maxsize=32)
def _arm_loop_frf(name: str, payload_g: float, n_segments: int):
    """|H| hub load torque -> tip deflection, uncontrolled and with design ``name``'s linear
    controller, and the loop's largest pole modulus: (f, |H| open, |H| closed, max pole).

    Evaluated directly on the state spaces of :func:`flexarm.arm_loop.arm_state_space` and
    :func:`flexarm.arm_loop.linear_controller` (the arm's modes block by block, a
    hundredth of ``control.frequency_response``'s time on the 40-state arm);
    ``tests/test_widgets.py`` checks them against python-control's on the interconnection."""
    from . import arm_loop

    params = ArmParameters(payload=payload_g / 1000, damping_ratio=_LOOP_DAMPING)
    settings = _loop_settings(n_segments)
    ts = settings.sample_time
    f = np.linspace(0.1, 100.0, 1000)
    z = np.exp(2j * np.pi * f * ts)
    arm = arm_loop.arm_state_space(params, settings)  # the load torque enters as the motor's
    Ap, Bp, Cp = (np.asarray(m, dtype=float) for m in (arm.A, arm.B[:, :1], arm.C))
    p = _frequency_response(Ap, Bp, Cp, np.zeros((Cp.shape[0], 1)), z, blocks=2)[:, :, 0]  # (n_z, sensors)
    row = arm_loop.SENSORS.index("tip_deflection")
    h_open = np.abs(p[:, row])
    design = vibration_designs().get(name)
    if design is None or design.controller is None:
        return (*read_only(f, h_open, np.full_like(h_open, np.nan)), float("nan"))
    k = arm_loop.linear_controller(design.controller, design.inputs, ts)
    # the controller's sensor inputs read the arm's outputs (the reference is 0 for the FRF)
    pick = np.zeros((len(design.inputs), len(arm_loop.SENSORS)))
    for i, name_in in enumerate(design.inputs):
        if name_in != "reference":
            pick[i, arm_loop.SENSORS.index(name_in)] = 1.0
    Ak, Bk, Ck, Dk = (np.asarray(m, dtype=float) for m in (k.A, k.B @ pick, k.C, k.D @ pick))
    if Ak.shape[0]:
        kz = _frequency_response(Ak, Bk, Ck, Dk, z)[:, 0, :]  # (n_z, sensors)
    else:
        kz = np.broadcast_to(Dk[0], (len(z), Dk.shape[1]))
    # torque = K y + load, y = P torque: y = P load / (1 - K P)
    h_closed = np.abs(p[:, row] / (1.0 - np.sum(kz * p, axis=1)))
    a_loop = np.block([[Ap + Bp @ Dk @ Cp, Bp @ Ck], [Bk @ Cp, Ak]])
    max_pole = float(np.max(np.abs(np.linalg.eigvals(a_loop))))
    return (*read_only(f, h_open, h_closed), max_pole)


@lru_cache(maxsize=16)
def _arm_loop_core(k: ExplorerSettings) -> _Core:
    from . import vibration

    messages = []
    # the uncontrolled slew without the load: under a load-torque step the open-loop arm only spins up
    opened, _, msg = _arm_loop_run("bang_bang", k.payload_g, k.n_segments, 0.0)
    closed, task, msg_c = _arm_loop_run(k.controller, k.payload_g, k.n_segments, k.load_torque)
    messages += [msg, msg_c]
    f, h_open, h_closed, max_pole = _arm_loop_frf(k.controller, k.payload_g, k.n_segments)
    if max_pole > 1.0 + 1e-9:
        messages.append(f"unstable closed loop: largest pole |z| = {max_pole:.6f}")
    elif max_pole >= 1.0 - 1e-9:
        messages.append("a closed-loop pole on the unit circle (|z| = 1): marginally stable")
    length = opened.params.length
    t = opened.t
    reference = read_only(length * vibration_designs()["bang_bang"].reference)[0]  # the rigid slew at the tip
    nan = read_only(np.full(len(t), np.nan))[0]
    settle, rms = float("nan"), float("nan")
    y_closed, torque = nan, nan
    if closed is not None:
        y_closed, torque = closed.clean.tip_displacement, closed.torque_applied
        ref_spec = vibration.spectrum(t, opened.clean.tip_deflection, start=0.0, end=task.step_time)
        m = vibration.slew_metrics(closed, vibration_designs()[k.controller], task, ref_spec,
                                   _resonances(opened.params))
        settle, rms = m.settling_time, m.residual_rms
    return _Core(
        t=t,
        reference=reference,
        disturbance=closed.hub_disturbance if closed is not None else nan,
        y_open=opened.clean.tip_displacement,
        y_closed=y_closed,
        control_torque=torque,
        frf_freq=f,
        frf_open=h_open,
        frf_closed=h_closed,
        gains=(np.nan, np.nan, np.nan),
        phase_margin=float("nan"),
        overshoot=float("nan"),
        steady_state_error=float("nan"),
        max_pole=max_pole,
        message="; ".join(m for m in messages if m),
        settling_time=settle,
        residual_rms=rms,
    )


@lru_cache(maxsize=64)
def _resonances(params: ArmParameters) -> np.ndarray:
    from . import modes

    return read_only(modes.natural_frequencies(params, 3))[0]


def _open_loop(plant, u, s: ExplorerSettings, params: ArmParameters):
    """The uncontrolled plant's response to ``u``; NaN after a divergence."""
    import control
    from scipy import signal

    if s.plant == "arm":  # the FD solver itself: the same recursion as the state space, faster
        y_scale = _identified_arx(params, s.n_segments, s.dt)[1]
        sim = fd.simulate(u * datasets.PAPER_TORQUE["amplitude"], s.dt, params, s.n_segments)
        return sim.tip_displacement / y_scale
    if isinstance(plant, control.TransferFunction):
        from . import pid

        # python-control strips the numerator's leading zeros: pad it back to keep the delay
        return signal.lfilter(*pid.zinv_coefficients(*pid.tf_polynomials(plant)), u)
    from . import narx

    try:
        return plant.simulate(u, np.zeros(plant.delays))
    except narx.DivergenceError as exc:
        out = np.full(len(u), np.nan)
        out[: exc.sample] = np.asarray(exc.partial)[: exc.sample]
        return out


class _LivePlot:
    """The explorer's four panels, built once; :meth:`draw` only updates their data, which is
    what keeps a redraw interactive (``benchmarks/bench_widgets.py`` compares it with a new
    figure per update)."""

    def __init__(self, fig):
        self.fig = fig
        self.ax_y, self.ax_u, self.ax_f = fig.subplots(1, 3)
        (self.open_line,) = self.ax_y.plot([], [], c="0.55", lw=1, label="uncontrolled (bang-bang torque)")
        self.closed_line = self.ax_y.plot([], [], color="tab:blue", label="controlled (PID)")[0]
        self.ref_line = self.ax_y.plot([], [], color="k", ls="--", lw=0.8, label="reference")[0]
        self.torque_line = self.ax_u.plot([], [], color="tab:green")[0]
        self.frf_open = self.ax_f.semilogy([1.0], [1.0], color="0.55")[0]
        self.frf_closed = self.ax_f.semilogy([1.0], [1.0], color="tab:blue")[0]
        self.res_lines = [self.ax_f.axvline(1.0, ls="--", lw=0.8, color="tab:red") for _ in range(3)]
        self.res_lines[0].set_label("arm resonances")
        # Titles at a fixed height and one legend for the figure (the FRF panel draws the same
        # two cases in the same colours): a redraw then lays out no legend against the data
        # ("best") and places no title against the tick labels: a fifth of its cost.
        for ax, xlabel, ylabel, title in (
            (self.ax_y, "time (s)", "tip displacement (normalised)", "tip response"),
            (self.ax_u, "time (s)", "torque (N m)", "control torque"),
            (self.ax_f, "frequency (Hz)", "|H|", "FRF under the bang-bang torque"),
        ):
            ax.set(xlabel=xlabel, ylabel=ylabel)
            ax.set_title(title, y=1.0, pad=4)
        self.ax_f.set_xlim(0, 100)
        self.legend = fig.legend(
            handles=[self.open_line, self.closed_line, self.ref_line, self.res_lines[0]],
            loc="upper center",
            bbox_to_anchor=(0.5, 0.93),
            ncol=4,
            frameon=False,
        )
        fig.subplots_adjust(left=0.06, right=0.99, top=0.78, bottom=0.16, wspace=0.3)

    #: Per kind of plant: the legend's first two labels, the panels' y labels and the FRF's title.
    _TEXTS = {
        False: (
            ("uncontrolled (bang-bang torque)", "controlled (PID)"),
            ("tip displacement (normalised)", "torque (N m)", "|H|"),
            "FRF under the bang-bang torque",
        ),
        True: (
            ("uncontrolled (open-loop bang-bang slew)", "controlled ({})"),
            ("tip displacement (m)", "applied torque (N m)", "|H| (m / N m)"),
            "FRF hub load torque -> tip deflection",
        ),
    }

    def _label(self, r: ExplorerResult):
        loop = r.settings.plant == "arm_loop"
        (open_label, closed_label), ylabels, frf_title = self._TEXTS[loop]
        texts = self.legend.get_texts()
        texts[0].set_text(open_label)
        texts[1].set_text(closed_label.format(CONTROLLERS[r.settings.controller]))
        for ax, label in zip((self.ax_y, self.ax_u, self.ax_f), ylabels, strict=True):
            ax.set_ylabel(label)
        self.ax_f.set_title(frf_title, y=1.0, pad=4)

    def draw(self, r: ExplorerResult):
        self._label(r)
        # every k-th sample: the record is sampled at 25 kHz, its content is below 100 Hz, and
        # 2,000 points a line instead of 25,000 keep an update interactive
        k = -(-len(r.t) // 2000)  # ceil
        t = r.t[::k]
        for line, y in (
            (self.open_line, r.y_open),
            (self.closed_line, r.y_closed),
            (self.ref_line, r.reference),
        ):
            line.set_data(t, y[::k])
        # the arm loop's marginal poles (|z| = 1 to rounding: an integrator on the rigid body) are not
        # unstable
        unstable = r.max_pole > 1.0 + 1e-9 if r.settings.plant == "arm_loop" else r.max_pole >= 1.0
        shown = (r.reference, r.y_open) if unstable else (r.y_closed, r.reference, r.y_open)
        finite = np.concatenate([v[np.isfinite(v)] for v in shown])  # an unstable loop runs off the axes
        lo, hi = np.percentile(finite, [0.5, 99.5]) if finite.size else (-1.0, 1.0)
        pad = 0.15 * (hi - lo) + 1e-9
        self.ax_y.set(xlim=(0, r.t[-1]), ylim=(lo - pad, hi + pad))
        self.torque_line.set_data(t, r.control_torque[::k])
        self.ax_u.set(xlim=(0, r.t[-1]), ylim=torque_limits(r.control_torque[::k]))
        band = (r.frf_freq > 0) & (r.frf_freq <= 100)
        self.frf_open.set_data(r.frf_freq[band], r.frf_open[band])
        self.frf_closed.set_data(r.frf_freq[band], r.frf_closed[band])
        mags = np.concatenate([r.frf_open[band], r.frf_closed[band]])
        mags = mags[np.isfinite(mags) & (mags > 0)]
        if mags.size:
            self.ax_f.set_ylim(mags.min() / 2, mags.max() * 2)
        for line, fr in zip(self.res_lines, r.resonances, strict=True):
            line.set_xdata([fr, fr])
        self.fig.suptitle(
            f"{PLANTS[r.settings.plant]}, payload {r.settings.payload_g:g} g"
            + (f"  ({r.message[:80]}...)" if r.message else ""),
            fontsize=10,
        )
        return self.fig

    def png(self) -> bytes:
        """Render with a kept Agg canvas and encode with PIL at low compression, not ``savefig``."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from PIL import Image

        canvas = (
            self.fig.canvas if isinstance(self.fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(self.fig)
        )
        canvas.draw()
        buf = io.BytesIO()
        Image.fromarray(np.asarray(canvas.buffer_rgba())).save(buf, format="png", compress_level=1)
        return buf.getvalue()


def torque_limits(torque) -> tuple[float, float]:
    """The torque axis's limits for a curve: its finite range, padded by 8 % of it.

    Scaled to what the curve shows, not to a fixed range nor symmetric about zero; a flat
    curve gets +-10 % of its value (+-1 N m when it is zero), no curve at all [-1, 1].

    Parameters
    ----------
    torque : array_like
        The torque drawn (N m).

    Returns
    -------
    tuple of float
        ``(low, high)`` (N m), ``low < high``.

    Raises
    ------
    ValueError
        If ``torque`` is not numeric.
    """
    try:
        v = np.asarray(torque, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"torque must be an array of numbers (N m), got {type(torque).__name__}") from None
    v = v[np.isfinite(v)]
    if not v.size:
        return (-1.0, 1.0)
    lo, hi = float(v.min()), float(v.max())
    pad = 0.08 * (hi - lo)
    if not pad > 0:  # a flat curve (the padding of a zero range, or one below rounding)
        pad = 0.1 * abs(hi) if hi else 1.0
    return (lo - pad, hi + pad)


def plot_result(result: ExplorerResult, fig=None):
    """Tip response with and without control, the control torque, the FRFs and the numbers."""
    if not isinstance(result, ExplorerResult):
        raise ValueError(f"result must be an ExplorerResult (from explore), got {type(result).__name__}")
    if fig is not None and not hasattr(fig, "subplots"):
        raise ValueError(f"fig must be a matplotlib Figure or None, got {type(fig).__name__}")
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(12, 3.8))
    return _LivePlot(fig).draw(result)


def _metrics_html(r: ExplorerResult, update_ms: float) -> str:
    if r.settings.plant == "arm_loop":
        items = {
            "plant": PLANTS[r.settings.plant],
            "payload": f"{r.settings.payload_g:g} g",
            "controller": CONTROLLERS[r.settings.controller],
            "load_torque": f"{r.settings.load_torque:g} N m at 3.5 s",
            "settling_time": f"{r.settling_time:.3f} s" if np.isfinite(r.settling_time) else "not settled",
            "residual_rms": f"{1e3 * r.residual_rms:.3f} mm",
            "peak_torque": (f"{np.max(np.abs(r.control_torque)):.3f} N m"
                            if np.all(np.isfinite(r.control_torque)) else "n/a"),
            "max_pole": f"{r.max_pole:.6f}",
            "resonances": ", ".join(f"{f:.2f}" for f in r.resonances) + " Hz",
            "update_ms": f"{update_ms:.0f} ms",
        }
        return _html_table(items, r.message)
    kp, ki, kd = r.gains
    items = {
        "plant": PLANTS[r.settings.plant],
        "payload": f"{r.settings.payload_g:g} g",
        "overshoot": f"{r.overshoot:.2f} %" if np.isfinite(r.overshoot) else "n/a",
        "steady_state_error": f"{r.steady_state_error:.3g}",
        "gains": f"Kp={kp:.4g}, Ki={ki:.4g}, Kd={kd:.4g}",
        "phase_margin": f"{r.phase_margin:.1f} deg" if np.isfinite(r.phase_margin) else "manual",
        "resonances": ", ".join(f"{f:.2f}" for f in r.resonances) + " Hz",
        "update_ms": f"{update_ms:.0f} ms",
    }
    return _html_table(items, r.message)


def _html_table(items: dict, message: str) -> str:
    rows = "".join(
        f"<tr><td>{html.escape(k.replace('_', ' '))}</td><td data-name='{k}'>{html.escape(v)}</td></tr>"
        for k, v in items.items()
    )
    note = f"<p style='color:#a00'>{html.escape(message)}</p>" if message else ""
    return f"<table class='fa-metrics-table'>{rows}</table>{note}"


class Explorer:
    """The ipywidgets dashboard. ``Explorer().widget`` is what notebook 07 displays.

    ``controls`` maps each :class:`ExplorerSettings` field to its widget; changing a value
    recomputes (sliders use ``continuous_update=False``). ``last_result`` and ``metrics.value``
    hold what is shown, so tests can check them.
    """

    def __init__(self, settings: ExplorerSettings = ExplorerSettings()):
        import ipywidgets as w

        if not isinstance(settings, ExplorerSettings):
            raise ValueError(f"settings must be an ExplorerSettings, got {type(settings).__name__}")

        s = settings
        style = {"description_width": "150px"}
        lay = w.Layout(width="420px")
        slider = dict(continuous_update=False, style=style, layout=lay)

        def dropdown(choices, value, description):  # shows the labels, holds the keys
            return w.Dropdown(
                options=[(v, k) for k, v in choices.items()],
                value=value,
                description=description,
                style=style,
                layout=lay,
            )

        self.controls = {
            "payload_g": w.FloatSlider(
                s.payload_g, min=0, max=100, step=5, description="payload (g)", **slider
            ),
            "torque_amplitude": w.FloatSlider(
                s.torque_amplitude,
                min=0.05,
                max=1.0,
                step=0.05,
                description="torque amplitude (N m)",
                **slider,
            ),
            "pulse_width": w.FloatSlider(
                s.pulse_width, min=0.05, max=0.4, step=0.05, description="pulse width (s)", **slider
            ),
            "n_segments": w.IntSlider(
                s.n_segments, min=8, max=40, step=2, description="FD segments", **slider
            ),
            "plant": dropdown(PLANTS, s.plant, "plant model"),
            "reference": dropdown(_REFERENCES, s.reference, "reference"),
            "auto_tune": w.Checkbox(s.auto_tune, description="auto-tune the PID", style=style),
            "phase_margin": w.FloatSlider(
                s.phase_margin, min=30, max=85, step=5, description="phase margin (deg)", **slider
            ),
            "kp": w.FloatText(s.kp, description="manual Kp", style=style, layout=lay),
            "ki": w.FloatText(s.ki, description="manual Ki", style=style, layout=lay),
            "kd": w.FloatText(s.kd, description="manual Kd", style=style, layout=lay),
            "disturbance": dropdown(DISTURBANCES, s.disturbance, "disturbance"),
            "controller": dropdown(CONTROLLERS, s.controller, "vibration controller"),
            "load_torque": w.FloatSlider(
                s.load_torque, min=-1.0, max=1.0, step=0.05, description="load torque step (N m)", **slider
            ),
        }
        self.controls["payload_g"].add_class("fa-payload")
        self.metrics = w.HTML()
        self.metrics.add_class("fa-metrics")
        from matplotlib.figure import Figure

        self._live = _LivePlot(Figure(figsize=(12, 3.8), dpi=72))
        self.plot = w.Image(format="png")
        self.plot.add_class("fa-plot")
        self.last_result: ExplorerResult | None = None
        self._settings = s
        self._enable()
        for c in self.controls.values():
            c.observe(self._on_change, names="value")
        panel = w.VBox(list(self.controls.values()))
        self.widget = w.VBox([w.HBox([panel, self.metrics]), self.plot])
        self.widget.add_class("fa-explorer")
        self.update()

    def settings(self) -> ExplorerSettings:
        """The settings the controls currently show."""
        values = {k: c.value for k, c in self.controls.items()}
        return dataclasses.replace(self._settings, **values)

    #: The controls a plant "arm_loop" does not use, and those only it uses.
    _PID_ONLY = ("torque_amplitude", "pulse_width", "reference", "auto_tune", "phase_margin", "disturbance")
    _LOOP_ONLY = ("controller", "load_torque")

    def _enable(self):
        """Grey out (``disabled``) what the current settings do not use: the manual gains while
        auto-tune is on, the phase margin while it is off, and per kind of plant its controls."""
        loop = self.controls["plant"].value == "arm_loop"
        auto = self.controls["auto_tune"].value
        for name in ("kp", "ki", "kd"):
            self.controls[name].disabled = loop or auto
        for name in self._PID_ONLY:
            self.controls[name].disabled = loop
        self.controls["phase_margin"].disabled = loop or not auto
        for name in self._LOOP_ONLY:
            self.controls[name].disabled = not loop

    def _on_change(self, change):
        self._enable()
        self.update()

    def update(self) -> ExplorerResult:
        """Recompute and redraw; return the new result (a bad value shows its error instead)."""
        start = time.perf_counter()
        if self.controls["plant"].value == "arm_loop" and not _designs.cache_info().currsize:
            # the first choice of the lab loop designs its controllers: say so while it does
            self.metrics.value = (
                "<p>designing the vibration controllers on the identified models (about 10 s, "
                "once a session)...</p>"
            )
        try:
            result = explore(self.settings())
        except ValueError as exc:
            self.metrics.value = f"<p style='color:#a00'>{html.escape(str(exc))}</p>"
            return self.last_result
        self._live.draw(result)
        self.plot.value = self._live.png()
        self.last_result = result
        self.update_seconds = time.perf_counter() - start
        self.metrics.value = _metrics_html(result, 1e3 * self.update_seconds)
        return result
