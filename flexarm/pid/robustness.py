"""Robustness of PID designs on the finite-difference arm itself: a sweep of tip payloads."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .._checks import as_signal, check_finite_positive, check_instance
from ..params import ArmParameters, payload_grams
from .controller import DiscretePID
from .loops import closed_loop
from .metrics import attenuation_db, step_metrics
from .tuning import closed_loop_poles

__all__ = ["UNIT_CIRCLE_TOLERANCE", "payload_sweep"]

#: A closed-loop pole counts as unstable when ``|p| > 1 + UNIT_CIRCLE_TOLERANCE``: outside the
#: unit circle, not on it (the FD arm has no damping, so a loop may keep poles on the circle).
UNIT_CIRCLE_TOLERANCE = 1e-9


def payload_sweep(
    controllers: Mapping[str, DiscretePID],
    payloads: Sequence[float],
    reference,
    load,
    *,
    params: ArmParameters = ArmParameters(),
    dt: float = 4e-5,
    u_scale: float = 1.0,
    y_scale: float = 1.0,
    step_window: tuple[float, float] | None = None,
    nperseg: int | None = None,
    n_segments: int = 20,
):
    """Each controller on the arm with each tip payload: stability, step and load response.

    For every payload (in the order given) and every controller (in the mapping's order), the
    arm :func:`flexarm.fd.arm_plant` with that payload is closed by the controller; the
    closed-loop poles decide stability, and only a stable loop is simulated: its step
    response (:func:`step_metrics`) and the attenuation at the arm's first resonance of the
    frequency response to ``load`` entering as a load torque, against the uncontrolled arm
    (:func:`attenuation_db` of two :func:`flexarm.validation.frf` estimates).

    Parameters
    ----------
    controllers : Mapping[str, DiscretePID]
        Label (the table's ``"controller designed on"``) -> controller, each with ``dt``.
    payloads : sequence of float
        Tip payloads (kg), >= 0. The table's ``"payload (g)"`` shows them in grams, a whole
        number of grams as an integer.
    reference : array_like
        The step reference (normalised output), 1-D, sampled at ``dt``.
    load : array_like
        The load torque (normalised input) for the frequency responses, 1-D, e.g. the
        bang-bang torque of :func:`flexarm.datasets.paper_record`; the reference is 0 then.
    params : ArmParameters
        The arm; each payload replaces its ``payload`` (kg).
    dt : float
        Sampling period (s), the controllers' and the FD time step.
    u_scale, y_scale : float
        Normalisation of :func:`flexarm.fd.arm_plant` (N m per input unit, m per output unit).
    step_window : (float, float), optional
        ``(t_start, t_stop)`` (s): the step metrics use the samples with ``t_start <= t <
        t_stop`` (default: the whole record).
    nperseg : int, optional
        Welch segment length of :func:`flexarm.validation.frf` (its default if None).
    n_segments : int
        FD segments of the arm.

    Returns
    -------
    pandas.DataFrame
        One row per (payload, controller), indexed by ``("payload (g)", "controller designed
        on")``, with the columns ``"first resonance (Hz)"`` (:func:`flexarm.modes.
        natural_frequencies`), ``"unstable closed-loop poles"`` (more than
        :data:`UNIT_CIRCLE_TOLERANCE` outside the unit circle), ``"max |closed-loop pole|"``,
        and, NaN for an unstable loop, ``"overshoot (%)"``, ``"steady-state error"`` and
        ``"attenuation at f1 (dB)"`` (the first two also NaN for a loop that does not settle
        in ``step_window``: :attr:`StepMetrics.settled`).

    Raises
    ------
    ValueError
        For no controllers or no payloads, a controller that is not a :class:`DiscretePID` or
        has another ``dt``, a negative or non-finite payload, bad signals, or the errors of
        :func:`flexarm.fd.arm_plant`.

    Notes
    -----
    Beyond the paper, which tests its controllers on the models they were tuned on: the
    arm the models stand for, and how its first resonance moves with a payload. The
    uncontrolled response is computed once per payload (it does not depend on the
    controller).
    """
    import pandas as pd

    from .. import fd, modes, validation

    check_instance("controllers", controllers, Mapping, "a mapping of label -> DiscretePID")
    for name, ctrl in controllers.items():
        check_instance(f"controllers[{name!r}]", ctrl, DiscretePID)
    if not controllers or not len(payloads):
        raise ValueError(
            f"controllers and payloads must not be empty, got {len(controllers)} controllers "
            f"and {len(payloads)} payloads"
        )
    for i, kg in enumerate(payloads):
        check_finite_positive(f"payloads[{i}]", kg, allow_zero=True)
    reference = as_signal("reference", reference)
    load = as_signal("load", load)
    dt = fd.check_time_step(dt, params, n_segments, name="dt")  # the arm runs at the FD step dt
    t = np.arange(len(reference)) * dt  # the loops' sample times
    if step_window is None:
        window = np.ones(len(t), dtype=bool)
    else:
        t_start, t_stop = step_window
        window = (t >= t_start) & (t < t_stop)
    zero = np.zeros_like(load)
    fs = 1.0 / dt
    rows = []
    for kg in payloads:
        arm_params = params.replace(payload=kg)
        grams = payload_grams(kg)
        arm = fd.arm_plant(arm_params, dt, n_segments=n_segments, u_scale=u_scale, y_scale=y_scale)
        f1 = modes.natural_frequencies(arm_params, 1)[0]
        free_frf = None
        for name, ctrl in controllers.items():
            poles = closed_loop_poles(arm, ctrl)
            unstable = int(np.sum(np.abs(poles) > 1.0 + UNIT_CIRCLE_TOLERANCE))
            row = {"payload (g)": grams, "controller designed on": name, "first resonance (Hz)": f1,
                   "unstable closed-loop poles": unstable, "max |closed-loop pole|": np.abs(poles).max(),
                   "overshoot (%)": np.nan, "steady-state error": np.nan, "attenuation at f1 (dB)": np.nan}
            if unstable == 0:
                res = closed_loop(arm, ctrl, reference)
                m = step_metrics(t[window], res.y[window], reference[window])
                if free_frf is None:
                    free = closed_loop(arm, DiscretePID(0.0, dt=dt), zero, load, "input").y
                    free_frf = validation.frf(load, free, fs, nperseg=nperseg)
                controlled = closed_loop(arm, ctrl, zero, load, "input").y
                h = validation.frf(load, controlled, fs, nperseg=nperseg).H
                row |= {"overshoot (%)": m.overshoot, "steady-state error": m.steady_state_error,
                        "attenuation at f1 (dB)": attenuation_db(free_frf.f, free_frf.H, h, [f1])[0]}
            rows.append(row)
    return pd.DataFrame(rows).set_index(["payload (g)", "controller designed on"])
