"""The plant "arm_loop": the vibration controllers on the FD arm in the lab loop, and its FRF."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .._checks import read_only
from ..params import ArmParameters
from ._parts import Core, resonances
from ._settings import ExplorerSettings, only

__all__ = ["clear", "designs_made", "loop_core", "vibration_designs"]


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
    from .. import vibration

    return tuple(vibration.design_controllers(vibration.identified_models()).items())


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
    from .. import vibration

    designs = vibration_designs()
    if name not in designs:
        return None, None, f"no {name!r} design: {designs['bang_bang'].parameters.get('tip_pid_errors')}"
    task = _slew_task(load_torque)
    run = vibration.run_task(
        designs[name],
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
    kz = vibration.frequency_response(Ak, Bk, Ck, Dk, ts, omega)[:, 0, :]  # (n_omega, sensors)
    # torque = K y + load, y = P torque: y = P load / (1 - K P)
    h_closed = np.abs(p[:, row] / (1.0 - np.sum(kz * p, axis=1)))
    a_loop = np.block([[Ap + Bp @ Dk @ Cp, Bp @ Ck], [Bk @ Cp, Ak]])
    max_pole = float(np.max(np.abs(np.linalg.eigvals(a_loop))))
    return (*read_only(f, h_open, h_closed), max_pole)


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
    reference = read_only(length * vibration_designs()["bang_bang"].reference)[0]  # the rigid slew at the tip
    nan = read_only(np.full(len(t), np.nan))[0]
    settle, rms = float("nan"), float("nan")
    y_closed, torque = nan, nan
    if closed is not None:
        y_closed, torque = closed.clean.tip_displacement, closed.torque_applied
        ref_spec = vibration.spectrum(t, opened.clean.tip_deflection, start=0.0, end=task.step_time)
        m = vibration.slew_metrics(closed, vibration_designs()[k.controller], task, ref_spec,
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
    )


#: The fields the plant "arm_loop" depends on (the others are the PID plants').
_ARM_LOOP_FIELDS = ("plant", "controller", "payload", "n_segments", "load_torque")


def loop_core(s: ExplorerSettings) -> Core:
    """What :func:`flexarm.widgets.explore` computes for the plant ``"arm_loop"``, cached."""
    return _arm_loop_core(only(s, _ARM_LOOP_FIELDS))


def designs_made() -> bool:
    """Whether :func:`vibration_designs` has designed the controllers this session."""
    return bool(_designs.cache_info().currsize)


def clear() -> None:
    """Forget the cached runs and FRFs (not the designs of :func:`vibration_designs`)."""
    for f in (_arm_loop_run, _arm_loop_frf, _arm_loop_core):
        f.cache_clear()
