"""The plant "arm_loop": the vibration controllers on the FD arm in the lab loop, and its FRF."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .._checks import read_only
from ..params import ArmParameters
from ._parts import Core, resonances
from ._settings import ExplorerSettings, only

__all__ = ["FAMILY_CONTROLLERS", "clear", "designs_made", "family_designs", "loop_core", "vibration_designs"]


#: The arm of notebook 09 (and of flexarm.vibration's designs): modal damping 0.01.
_LOOP_DAMPING = 0.01
#: Notebook 10's family (its parameters cell): the grid payloads the arm is identified at (kg),
#: the one the fixed robust designs are made on, the H-infinity design's input disturbance
#: ``w_d`` and the fraction of the torque limit a minimum-time slew's feed-forward may use.
_GRID = (0.0, 0.025, 0.05, 0.1)
_ROBUST_NOMINAL = 0.025
_HINF_INPUT_DISTURBANCE = 3.0
_MIN_TIME_HEADROOM = 0.9
#: The designs of :func:`family_designs`: fixed ones, and those scheduled on the payload estimate.
_FAMILY_FIXED = ("robust_pid", "hinf", "lqg_ltr")
_SCHEDULED = ("scheduled", "min_time")
FAMILY_CONTROLLERS = (*_FAMILY_FIXED, *_SCHEDULED)


def vibration_designs() -> dict:
    """The controllers of :data:`CONTROLLERS` but notebook 10's family's (:func:`family_designs`),
    designed once and kept for the session.

    :func:`flexarm.vibration.design_controllers` on :func:`flexarm.vibration.identified_models`
    (notebook 09's identification at 0 g, cached on disk): some 10 s the first time a session
    selects the plant ``"arm_loop"`` (a minute more if the identification is not cached yet),
    nothing after. Returns the dict of :class:`flexarm.vibration.ControllerDesign`.
    """
    return dict(_designs())


@lru_cache(maxsize=1)
def _designs():
    from .. import vibration

    return tuple(vibration.design_controllers(vibration.identified_models()).items())


def family_designs() -> dict:
    """Notebook 10's designs on its family of models identified at 0, 25, 50 and 100 g.

    :func:`flexarm.vibration.scheduled_family` (the identifications are cached on disk; a
    few minutes each the first time, when they are not), then as notebook 10 builds them:
    ``"robust_pid"`` (:func:`flexarm.vibration.two_dof_design` on the 50 g model, its PID on
    the 100 g inertia), ``"hinf"`` and ``"lqg_ltr"`` (:func:`flexarm.vibration.robust_designs`
    on the 25 g model), all :class:`flexarm.vibration.ControllerDesign`; and ``"scheduled"``
    and ``"min_time"``, :class:`flexarm.vibration.ScheduledDesign` of ``"robust_pid"``'s first
    slew, which the explorer designs per payload from the payload they estimate. Built the
    first time a session selects the plant ``"arm_loop"`` (0.4 s once the models are on
    disk), kept until :func:`flexarm.widgets.clear_caches`.
    """
    return dict(_family())


@lru_cache(maxsize=1)
def _family():
    from .. import arm_loop, vibration

    task, settings = _slew_task(0.0), arm_loop.LoopSettings()
    family = vibration.scheduled_family(list(_GRID), damping_ratio=_LOOP_DAMPING, progress=False)
    mid = family.models[_GRID.index(0.05)]
    robust_pid = vibration.two_dof_design(
        mid, task, settings=settings, pid_inertia=family.inertias[-1], name="robust_pid"
    )
    robust = vibration.robust_designs(
        list(family.models), task, settings=settings, nominal=_GRID.index(_ROBUST_NOMINAL),
        input_disturbance=_HINF_INPUT_DISTURBANCE,
    )  # fmt: skip
    return (
        ("robust_pid", robust_pid),
        ("hinf", robust["hinf"]),
        ("lqg_ltr", robust["lqg_ltr"]),
        ("scheduled", vibration.ScheduledDesign("scheduled", family, robust_pid)),
        ("min_time", vibration.ScheduledDesign(
            "min_time", family, robust_pid, minimum_time=True, headroom=_MIN_TIME_HEADROOM
        )),
    )  # fmt: skip


@lru_cache(maxsize=64)
def _payload_estimate(payload: float, n_segments: int) -> float:
    """The payload (kg) the scheduled designs estimate from the first slew at ``payload``:
    :meth:`flexarm.vibration.ScheduledDesign.estimate`'s inertia (RLS on the hub angle and the
    applied torque of ``"robust_pid"``'s slew), read as a payload on the family's identified
    inertias (:meth:`flexarm.vibration.ScheduledFamily.payload_of`). The window ends before the
    load step: the estimate does not see the load torque."""
    sch = family_designs()["scheduled"]
    settings = _loop_settings(n_segments)
    j = sch.estimate(payload, _slew_task(0.0), damping_ratio=_LOOP_DAMPING, settings=settings)
    return sch.family.payload_of(j)


@lru_cache(maxsize=32)
def _design(name: str, payload: float, n_segments: int):
    """``(design, task without the load)`` of controller ``name`` at ``payload``: a fixed design
    and the explorer's slew, or a scheduled one's design for its estimate and its task (a
    minimum-time slew is shorter); ``(None, reason)`` when the design does not exist."""
    task = _slew_task(0.0)
    if name in _SCHEDULED:
        des, task = family_designs()[name].for_payload(
            payload, task, damping_ratio=_LOOP_DAMPING, settings=_loop_settings(n_segments)
        )
        return des, task
    designs = family_designs() if name in _FAMILY_FIXED else vibration_designs()
    if name not in designs:
        errors = vibration_designs()["bang_bang"].parameters.get("tip_pid_errors")
        return None, f"no {name!r} design: {errors}"
    return designs[name], task


def _slew_task(load_torque: float):
    from .. import vibration

    # the slew of notebook 10, with the explorer's load-torque step and no impulse
    return vibration.SlewTask(step=load_torque, impulse=0.0)


def _loop_settings(n_segments: int):
    from .. import arm_loop

    return arm_loop.LoopSettings(n_segments=n_segments)


@lru_cache(maxsize=32)
def _arm_loop_run(name: str, payload: float, n_segments: int, load_torque: float):
    """The slew of design ``name`` on the arm: (LoopResult, SlewMetrics or None, message)."""
    import dataclasses

    from .. import vibration

    design, task = _design(name, payload, n_segments)
    if design is None:
        return None, None, task
    task = dataclasses.replace(task, step=load_torque)
    run = vibration.run_task(
        design,
        task,
        payload=payload,
        damping_ratio=_LOOP_DAMPING,
        settings=_loop_settings(n_segments),
    )
    return run, task, ""


@lru_cache(maxsize=32)
def _arm_loop_frf(name: str, payload: float, n_segments: int):
    """|H| hub load torque -> tip deflection, uncontrolled and with design ``name``'s linear
    controller, and the loop's largest pole modulus: (f, |H| open, |H| closed, max pole).

    Evaluated directly on the state spaces of :func:`flexarm.arm_loop.arm_state_space` and
    :func:`flexarm.arm_loop.linear_controller` by :func:`flexarm.vibration.frequency_response`
    (the arm's modes block by block, a hundredth of ``control.frequency_response``'s time on
    the 40-state arm);
    ``tests/test_widgets.py`` checks them against python-control's on the interconnection."""
    from .. import arm_loop, vibration

    params = ArmParameters(payload=payload, damping_ratio=_LOOP_DAMPING)
    settings = _loop_settings(n_segments)
    ts = settings.dt
    f = np.linspace(0.1, 100.0, 1000)
    omega = 2 * np.pi * f
    arm = arm_loop.arm_state_space(params, settings)  # the load torque enters as the motor's
    Ap, Bp, Cp = (np.asarray(m, dtype=float) for m in (arm.A, arm.B[:, :1], arm.C))
    p = vibration.frequency_response(Ap, Bp, Cp, np.zeros((Cp.shape[0], 1)), ts, omega, blocks=2)
    p = p[:, :, 0]  # (n_omega, sensors)
    row = arm_loop.SENSORS.index("tip_deflection")
    h_open = np.abs(p[:, row])
    design = _design(name, payload, n_segments)[0]
    if design is None or design.controller is None:
        return (*read_only(f, h_open, np.full_like(h_open, np.nan)), float("nan"))
    k = arm_loop.linear_controller(design.controller, design.inputs, ts)
    # the controller's sensor inputs read the arm's outputs (the reference is 0 for the FRF)
    pick = np.zeros((len(design.inputs), len(arm_loop.SENSORS)))
    for i, name_in in enumerate(design.inputs):
        if name_in != "reference":
            pick[i, arm_loop.SENSORS.index(name_in)] = 1.0
    Ak, Bk, Ck, Dk = (np.asarray(m, dtype=float) for m in (k.A, k.B @ pick, k.C, k.D @ pick))
    kz = vibration.frequency_response(Ak, Bk, Ck, Dk, ts, omega)[:, 0, :]  # (n_omega, sensors)
    # torque = K y + load, y = P torque: y = P load / (1 - K P)
    h_closed = np.abs(p[:, row] / (1.0 - np.sum(kz * p, axis=1)))
    a_loop = np.block([[Ap + Bp @ Dk @ Cp, Bp @ Ck], [Bk @ Cp, Ak]])
    max_pole = float(np.max(np.abs(np.linalg.eigvals(a_loop))))
    return (*read_only(f, h_open, h_closed), max_pole)


@lru_cache(maxsize=16)
def _rigid_slew(duration: float) -> np.ndarray:
    """The rigid-body hub angle (rad) of the explorer's slew lasting ``duration`` (s)."""
    import dataclasses

    from .. import vibration

    task = dataclasses.replace(_slew_task(0.0), duration=duration)
    ts = _loop_settings(20).dt
    # any inertia: the amplitude angle J / (T / 2)^2 moves every inertia through the same angle
    u = vibration.bang_bang_command(task, task.angle / (duration / 2) ** 2, ts)
    return vibration.rigid_trajectory(u, ts, 1.0)


@lru_cache(maxsize=16)
def _arm_loop_core(k: ExplorerSettings) -> Core:
    from .. import vibration

    messages = []
    # the uncontrolled slew without the load: under a load-torque step the open-loop arm only spins up
    opened, _, msg = _arm_loop_run("bang_bang", k.payload, k.n_segments, 0.0)
    closed, task, msg_c = _arm_loop_run(k.controller, k.payload, k.n_segments, k.load_torque)
    messages += [msg, msg_c]
    f, h_open, h_closed, max_pole = _arm_loop_frf(k.controller, k.payload, k.n_segments)
    if max_pole > 1.0 + 1e-9:
        messages.append(f"unstable closed loop: largest pole |z| = {max_pole:.6f}")
    elif max_pole >= 1.0 - 1e-9:
        messages.append("a closed-loop pole on the unit circle (|z| = 1): marginally stable")
    length = opened.params.length
    t = opened.t
    # the rigid slew at the tip, of the task the controller runs (a minimum-time slew's is shorter)
    duration = (task if task is not None else _slew_task(0.0)).duration
    reference = read_only(length * _rigid_slew(duration))[0]
    nan = read_only(np.full(len(t), np.nan))[0]
    settle, rms = float("nan"), float("nan")
    y_closed, torque = nan, nan
    if closed is not None:
        y_closed, torque = closed.clean.tip_displacement, closed.torque_applied
        ref_spec = vibration.spectrum(t, opened.clean.tip_deflection, start=0.0, end=task.step_time)
        m = vibration.slew_metrics(closed, _design(k.controller, k.payload, k.n_segments)[0], task, ref_spec,
                                   resonances(opened.params))
        settle, rms = m.settling_time, m.residual_rms
    return Core(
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
        payload_estimate=_payload_estimate(k.payload, k.n_segments),
    )


#: The fields the plant "arm_loop" depends on (the others are the PID plants').
_ARM_LOOP_FIELDS = ("plant", "controller", "payload", "n_segments", "load_torque")


def loop_core(s: ExplorerSettings) -> Core:
    """What :func:`flexarm.widgets.explore` computes for the plant ``"arm_loop"``, cached."""
    return _arm_loop_core(only(s, _ARM_LOOP_FIELDS))


def designs_made() -> bool:
    """Whether :func:`vibration_designs` and :func:`family_designs` have made the designs this session."""
    return bool(_designs.cache_info().currsize and _family.cache_info().currsize)


def clear() -> None:
    """Forget the cached runs, FRFs, estimates and :func:`family_designs` (not the designs of
    :func:`vibration_designs`, some 10 s to make)."""
    for f in (_arm_loop_run, _arm_loop_frf, _arm_loop_core, _rigid_slew, _payload_estimate, _design, _family):
        f.cache_clear()
