"""The explorer's choices and its settings, validated; what it computes (ExplorerResult)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import fd
from .._checks import (
    check_bool,
    check_choice,
    check_finite,
    check_finite_positive,
    check_int,
    check_memory,
    check_real,
)
from ..params import ArmParameters

__all__ = [
    "CONTROLLERS",
    "DISTURBANCES",
    "PLANTS",
    "REFERENCES",
    "ExplorerResult",
    "ExplorerSettings",
    "only",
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
    "pd_deflection_rate": "hub PD + tip-deflection rate",
    "pid_tip": "tip PID (tune_pid)",
    "pid_optimised": "optimised PID (ITAE + torque)",
    "zvd_pd": "ZVD-shaped bang-bang + hub PD",
    "zv_pd": "ZV-shaped bang-bang + hub PD",
    "bang_bang_pd": "bang-bang + hub PD",
    # notebook 10's designs on its family of models identified at 0-100 g (family_designs)
    "robust_pid": "2-DOF ZVD slew + hub PID (robust)",
    "scheduled": "scheduled on the payload estimate",
    "min_time": "minimum-time slew, scheduled",
    "hinf": "H-infinity S/KS + ZVD feed-forward",
    "lqg_ltr": "LQG with loop-transfer recovery",
}
#: Output disturbances (normalised output units), as in notebooks 05 and 06.
DISTURBANCES = {"none": "none", "step": "step", "repeating": "repeating sequence"}
#: The references the PID loop tracks.
REFERENCES = {"step": "step", "bang_bang": "bang-bang torque"}


_START = 0.1  # s, when the torque pulses and the step reference start
_MAX_HORIZON = 3600.0  # s, the longest simulated time
_MIN_SAMPLES = 1000  # samples a run needs at least (for the FRF and the step metrics)
_FIXED_DT = {"eq16": 4e-5, "narx": 4e-5}  # s, the sampling period of the fixed models
#: The fields the plant "arm_loop" depends on (the others are the PID plants').


@dataclass(frozen=True)
class ExplorerSettings:
    """What the explorer's controls set; validated like every parameter block.

    Attributes
    ----------
    payload : float
        Tip payload (kg), 0 to 0.1 (the explorer's slider shows it in grams).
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
    ``payload`` and ``n_segments``: it does not use ``torque_amplitude``, ``pulse_width``,
    ``reference``, ``auto_tune``, ``phase_margin``, the gains, ``disturbance``, ``horizon`` or
    ``dt``. The PID plants do not use ``controller`` or ``load_torque``.

    Raises
    ------
    ValueError
        If a field is out of its range, naming the field.
    """

    payload: float = 0.0  # tip payload (kg), 0 to 0.1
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
        check_real("payload", self.payload, low=0.0, high=0.1)
        check_finite_positive("torque_amplitude", self.torque_amplitude)
        check_finite_positive("pulse_width", self.pulse_width)
        check_int("n_segments", self.n_segments, low=8, high=40)
        for name, allowed in (
            ("plant", PLANTS),
            ("reference", REFERENCES),
            ("disturbance", DISTURBANCES),
            ("controller", CONTROLLERS),
        ):
            check_choice(name, getattr(self, name), tuple(allowed))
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
            fd.check_time_step(dt, ArmParameters(payload=self.payload), self.n_segments, name="dt")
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
    payload_estimate : float
        ``"arm_loop"``: the payload (kg) estimated from the hub angle and the applied torque of
        a first slew (``"robust_pid"``'s) on this arm, as the scheduled designs estimate it
        (:meth:`flexarm.vibration.ScheduledDesign.estimate`, read as a payload by
        :meth:`flexarm.vibration.ScheduledFamily.payload_of`), whichever controller is chosen;
        nan otherwise.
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
    payload_estimate: float = float("nan")


def only(s: ExplorerSettings, names) -> ExplorerSettings:
    """``s`` with every field but ``names`` at its default: the cache key of a part that
    depends on those fields alone."""
    return ExplorerSettings(**{n: getattr(s, n) for n in names})
