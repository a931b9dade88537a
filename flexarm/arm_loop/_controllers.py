"""The controllers the loop runs, as one linear form with anti-windup."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._checks import check_finite_positive, check_finite_system, check_instance
from ..pid.controller import DiscretePID
from ._settings import INPUTS, check_names

__all__ = ["LoopController", "linear_controller", "loop_controller", "selection", "tracking_gain"]


@dataclass(frozen=True)
class LoopController:
    """``x+ = A x + B v + L (u_sat - u)``, ``u = C x + D v`` on ``v = select @ [r, y]``;
    states flagged in ``clamp`` hold while saturated if their step would push ``u`` further."""

    A: np.ndarray  # (n_states, n_states)
    B: np.ndarray  # (n_states, n_inputs)
    C: np.ndarray  # (n_states,)
    D: np.ndarray  # (n_inputs,)
    select: np.ndarray  # (n_inputs, 6) over INPUTS
    L: np.ndarray  # (n_states,)
    clamp: np.ndarray  # (n_states,) bool


def selection(names) -> np.ndarray:
    """The 0/1 matrix picking the signals ``names`` out of ``[reference, *sensors]`` (INPUTS)."""
    sel = np.zeros((len(names), len(INPUTS)))
    for i, name in enumerate(names):
        sel[i, INPUTS.index(name)] = 1.0
    return sel


def loop_controller(controller, inputs, ts, limit, anti_windup, anti_windup_gain):
    """``(LoopController, inputs)``: ``controller`` in the one form the kernels run.

    Checks the controller against the loop (``dt == ts``, one output, one input a name of
    ``inputs``) and picks its anti-windup; see :func:`flexarm.arm_loop.simulate`.
    """
    import control

    if controller is None:
        if inputs not in (None, ()):
            raise ValueError(f"inputs must be None or () with controller=None (off), got {inputs!r}")
        z = np.zeros(0)
        off = LoopController(np.zeros((0, 0)), np.zeros((0, 0)), z, z, np.zeros((0, 6)), z, z.astype(bool))
        return off, ()
    if inputs is None:
        raise ValueError(f"inputs must name the controller's input signals (from {INPUTS}), got None")
    if isinstance(inputs, str) or not hasattr(inputs, "__iter__"):
        raise ValueError(f"inputs must be a tuple of names from {INPUTS}, got {inputs!r}")
    inputs = tuple(inputs)
    if not all(isinstance(v, str) for v in inputs):
        raise ValueError(f"inputs must be a tuple of names from {INPUTS}, got {inputs!r}")
    inputs = tuple(inputs)
    check_names("inputs", inputs, INPUTS)
    if len(set(inputs)) != len(inputs):
        raise ValueError(f"inputs must not repeat a name, got {inputs!r}")
    if isinstance(controller, DiscretePID):
        if not math.isclose(controller.dt, ts, rel_tol=1e-9):
            raise ValueError(
                f"controller.dt must equal settings.dt = {ts!r} s, got {controller.dt!r} s"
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
        ctrl = LoopController(A, B, np.array([1.0, c_f]), np.array([d]), select, np.zeros(2), clamp)
        return ctrl, inputs
    check_instance(
        "controller", controller, (control.StateSpace, control.TransferFunction),
        "None, a DiscretePID, or a discrete control.StateSpace or control.TransferFunction",
    )  # fmt: skip
    check_finite_system("controller", controller)
    dt = controller.dt
    if dt is None or dt is True or dt is False or dt == 0 or not math.isclose(dt, ts, rel_tol=1e-9):
        raise ValueError(
            f"controller.dt must equal settings.dt = {ts!r} s (a discrete controller), got {dt!r}"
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
    if not anti_windup or (math.isinf(limit) and anti_windup_gain is None):  # an ideal drive never saturates
        L = np.zeros(n)
    elif anti_windup_gain is not None:
        try:
            L = np.asarray(anti_windup_gain, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            L = None
        if L is None or L.shape != (n,) or not np.all(np.isfinite(L)):
            raise ValueError(
                f"anti_windup_gain must be {n} finite numbers (one per controller state), "
                f"got {anti_windup_gain!r}"
            )
    else:
        L = _conditioning_gain(A, B, C, D)
    return LoopController(A, B, C, D, selection(inputs), L, np.zeros(n, dtype=bool)), inputs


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


def linear_controller(controller, inputs, dt: float = 1e-3):
    """The linear discrete system :func:`simulate` runs for ``controller``, saturation aside.

    Parameters
    ----------
    controller : DiscretePID, control.StateSpace or control.TransferFunction
        As for :func:`simulate`.
    inputs : tuple of str
        Its input signals, from :data:`INPUTS`, as for :func:`simulate`.
    dt : float
        The loop's sampling period (s); the controller's ``dt`` must equal it.

    Returns
    -------
    control.StateSpace
        Inputs named ``inputs`` (in rad, rad/s, m, m/s^2 as :data:`INPUTS` says), output
        ``"torque"`` (N m), at the given ``dt``: the realisation the loop steps (a
        DiscretePID in its parallel form, states integral and filtered error, on ``reference
        - sensor``). What a controller exports for others to check.

    Raises
    ------
    ValueError
        As :func:`simulate` does for the controller and its inputs.
    """
    import control

    ts = check_finite_positive("dt", dt)
    ctrl, inputs = loop_controller(controller, inputs, ts, math.inf, False, None)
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
    check_instance("controller", controller, (control.StateSpace, control.TransferFunction),
                   "a control.StateSpace or control.TransferFunction")  # fmt: skip
    ss = control.ss(check_finite_system("controller", controller))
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
