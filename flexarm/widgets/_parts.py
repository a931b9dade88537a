"""The PID plants' parts of explore (models, controller, free run, loops), each cached."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import datasets, fd, signals
from .._checks import read_only
from ..params import ArmParameters
from ._settings import ExplorerSettings, only

__all__ = ["Core", "clear", "narx_model", "pid_core", "resonances"]


@lru_cache(maxsize=32)
def _identified_arx(params: ArmParameters, n_segments: int, dt: float):
    from .. import arx

    # notebooks 02 and 05's recipe: order 2, recursive least squares on the first half
    rec = datasets.paper_record(params=params, n_segments=n_segments, dt=dt)
    half = rec.n // 2
    return arx.ARXModel.fit(rec.u[:half], rec.y[:half], 2, 2, dt=dt), rec.y_scale


@lru_cache(maxsize=32)
def _arm(params: ArmParameters, n_segments: int, dt: float, y_scale: float):
    from .. import pid

    return pid.arm_plant(
        params, dt, n_segments=n_segments, u_scale=datasets.PAPER_TORQUE["amplitude"], y_scale=y_scale
    )


@lru_cache(maxsize=1)
def narx_model():
    """The NARX network of notebook 03 (:func:`flexarm.narx.trained_model`), loaded once.

    Kept like the other parts until :func:`flexarm.widgets.clear_caches`; a session loads it
    once, so ``benchmarks/bench_widgets.py`` loads it before it times an update.
    """
    from .. import narx

    return narx.trained_model()


def _plant(s: ExplorerSettings, params: ArmParameters):
    """The plant the loop is closed around, in normalised units."""
    from .. import arx

    if s.plant == "eq16":
        return arx.PAPER_EQ16.to_tf()
    if s.plant == "narx":
        return narx_model()
    model, y_scale = _identified_arx(params, s.n_segments, s.dt)
    if s.plant == "arx":
        return model.to_tf()
    # the arm itself, in the units of its own identification record
    return _arm(params, s.n_segments, s.dt, y_scale)


def _tuning_model(s: ExplorerSettings, params: ArmParameters):
    """The linear model the PID is auto-tuned on."""
    from .. import pid

    if s.plant == "narx":
        # tuned as notebook 06 does: linearised at the output the loop holds (y = 1), since
        # at rest the network is locally unstable and no PID meets the phase margin there
        return pid.linearize_narx(narx_model(), s.dt, u0=None, y0=1.0)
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
    from .. import validation

    r = validation.frf(u, y, fs, nperseg=min(len(u), 8192))
    return r.f, np.abs(r.H)




# --- the parts of explore(), each cached under the settings it depends on ---------------------

#: The fields the bang-bang torque and the time axis depend on; and the disturbance too.
_TORQUE_FIELDS = ("torque_amplitude", "pulse_width", "horizon", "dt")
_SIGNAL_FIELDS = (*_TORQUE_FIELDS, "disturbance")


def _plant_fields(s: ExplorerSettings) -> tuple[str, ...]:
    # Eq. (16) and the network do not see the arm: their parts are shared across payloads
    # and grids
    if s.plant in ("eq16", "narx"):
        return ("plant", "dt")
    return ("plant", "payload", "n_segments", "dt")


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
    params = ArmParameters(payload=k.payload)
    _, u_bb, _ = _signals(only(k, _SIGNAL_FIELDS))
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
    from .. import pid

    params = ArmParameters(payload=k.payload)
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
    return only(s, _plant_fields(s) + _controller_fields(s) + fields)


@lru_cache(maxsize=32)
def _loop_part(k: ExplorerSettings, reference: str):
    """The PID loop with a reference ("step" or "bang_bang") and the disturbance:
    (y, u, message); NaN arrays and the reason when the loop failed."""
    from .. import pid

    ctrl = _controller_part(only(k, _plant_fields(k) + _controller_fields(k)))[0]
    t, u_bb, dist = _signals(only(k, _SIGNAL_FIELDS))
    r = signals.step(t, 1.0, 0.1) if reference == "step" else u_bb
    plant = _plant(k, ArmParameters(payload=k.payload))
    try:
        loop = pid.closed_loop(plant, ctrl, r, dist)
    except (ValueError, OverflowError) as exc:
        nan = np.full(len(t), np.nan)
        return (*read_only(nan), nan, f"closed loop failed: {exc}")
    return (*read_only(loop.y, loop.u), "")


@dataclass(frozen=True)
class Core:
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
    payload_estimate: float = float("nan")


@lru_cache(maxsize=16)
def _core(s: ExplorerSettings) -> Core:
    from .. import pid

    t, u_bb, dist = _signals(only(s, _SIGNAL_FIELDS))
    reference = read_only(signals.step(t, 1.0, 0.1))[0] if s.reference == "step" else u_bb
    ctrl, pm, max_pole, message = _controller_part(only(s, _plant_fields(s) + _controller_fields(s)))
    messages = [message]
    y_open, f_open, h_open, open_message = _open_part(only(s, _plant_fields(s) + _TORQUE_FIELDS))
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
    return Core(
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


@lru_cache(maxsize=64)
def resonances(params: ArmParameters) -> np.ndarray:
    """The arm's first three exact resonances (Hz), read-only."""
    from .. import modes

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
        from .. import pid

        # python-control strips the numerator's leading zeros: pad it back to keep the delay
        return signal.lfilter(*pid.zinv_coefficients(*pid.tf_polynomials(plant)), u)
    from .. import narx

    try:
        return plant.simulate(u, np.zeros(plant.delays))
    except narx.DivergenceError as exc:
        out = np.full(len(u), np.nan)
        out[: exc.sample] = np.asarray(exc.partial)[: exc.sample]
        return out



def pid_core(s: ExplorerSettings) -> Core:
    """What :func:`flexarm.widgets.explore` computes for a PID plant, from the cached parts."""
    return _core(only(s, _plant_fields(s) + _controller_fields(s) + _SIGNAL_FIELDS + ("reference",)))


def clear() -> None:
    """Forget every cached part of this module."""
    for f in (_identified_arx, _arm, narx_model, _signals, _open_part, _controller_part, _loop_part, _core,
              resonances):
        f.cache_clear()
