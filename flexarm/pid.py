"""Digital PID control of the identified models (Section 4): controller, tuner, closed loops.

The controller is MATLAB's discrete ``pid`` in parallel form with forward-Euler integral and
derivative (:class:`DiscretePID`); :func:`tune_pid` is an automatic loop-shaping tuner in the
spirit of MATLAB's ``pidtune`` (python-control has none); :func:`closed_loop` runs the loop of
Figs. 15 and 19 sample by sample around a discrete LTI plant (the ARX model of Eq. 16) or a
NARX network; :func:`step_metrics` measures overshoot, steady-state error, rise and settling.
:func:`arm_plant` turns the finite-difference arm itself into a discrete plant, for the
"beyond the paper" check of a controller on the system its model stands for.
"""

from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from . import narx_kernel
from ._checks import as_signal, check_finite, check_finite_positive, check_real, same_length
from .errors import DivergenceError
from .params import ArmParameters

__all__ = [
    "DIVERGENCE_BOUND",
    "ClosedLoopResult",
    "DivergenceError",
    "DiscretePID",
    "PIDTuning",
    "StepMetrics",
    "arm_plant",
    "attenuation_db",
    "closed_loop",
    "closed_loop_poles",
    "linearize_narx",
    "loop_transfer",
    "step_metrics",
    "tune_pid",
]

FORMS = ("P", "PI", "PD", "PID")


# --- the controller ------------------------------------------------------------------------


class DiscretePID:
    """Discrete PID in parallel form, ``C(z) = Kp + Ki Ts/(z-1) + Kd / (Tf + Ts/(z-1))``.

    This is MATLAB's ``pid(Kp, Ki, Kd, Tf, Ts)`` with ``IFormula = DFormula = 'ForwardEuler'``.

    Parameters
    ----------
    kp, ki, kd : float
        Proportional, integral (1/s) and derivative (s) gains; any finite sign (a plant of
        negative gain, like Eq. 16, needs negative gains).
    dt : float
        Sampling period Ts (s).
    tf : float, optional
        Derivative filter time constant Tf (s). The forward-Euler filter has its pole at
        ``z = 1 - Ts/Tf``, so ``Tf > Ts/2`` is required for stability. Default ``Ts``: the
        pole sits at ``z = 0`` and the derivative is the plain backward difference
        ``Kd (e_k - e_k-1) / Ts``. Ignored when ``kd = 0``.
    u_limits : (float, float), optional
        Saturation ``(u_min, u_max)`` of the control signal, with clamping anti-windup: the
        integrator holds while the output is saturated and the error would drive it further.

    Raises
    ------
    ValueError
        For non-finite gains, ``dt <= 0``, ``tf <= dt/2`` (with ``kd != 0``), or limits that
        are not an increasing pair.

    Examples
    --------
    >>> c = DiscretePID(2.0, 10.0, 0.0, dt=0.1)
    >>> [round(c.step(1.0), 3) for _ in range(3)]
    [2.0, 3.0, 4.0]
    """

    def __init__(self, kp, ki=0.0, kd=0.0, dt=4e-5, tf=None, u_limits=None):
        self.kp = check_finite("kp", kp)
        self.ki = check_finite("ki", ki)
        self.kd = check_finite("kd", kd)
        self.dt = check_finite_positive("dt", dt)
        if tf is None:
            tf = self.dt
        self.tf = check_finite_positive("tf", tf)
        if self.kd != 0.0 and self.tf <= self.dt / 2:
            raise ValueError(
                f"tf must be > dt/2 = {self.dt / 2!r} s (the forward-Euler derivative filter "
                f"has its pole at 1 - dt/tf), got {self.tf!r}"
            )
        if u_limits is not None:
            lo, hi = (check_real(f"u_limits[{i}]", v) for i, v in enumerate(u_limits))
            if not lo < hi:
                raise ValueError(f"u_limits must be (u_min, u_max) with u_min < u_max, got {u_limits!r}")
            u_limits = (lo, hi)
        self.u_limits = u_limits
        self.reset()

    def reset(self) -> None:
        """Zero the integrator and the derivative filter state."""
        self._integral = 0.0  # output of Ki Ts/(z-1)
        self._filtered = 0.0  # s_k, low-passed error of the derivative filter

    def copy(self) -> DiscretePID:
        """An independent copy (same gains and state)."""
        return copy.copy(self)

    def step(self, error: float) -> float:
        """Advance one sample: take ``e_k`` and return ``u_k`` (saturated if limits are set).

        The derivative is ``d_k = Kd/Tf (e_k - s_k)`` with ``s_k+1 = s_k + Ts/Tf (e_k - s_k)``,
        the integral ``i_k+1 = i_k + Ki Ts e_k``: both are exactly the transfer function of
        :meth:`to_tf`.
        """
        e = float(error)
        ts = self.dt
        u = self.kp * e + self._integral
        if self.kd != 0.0:
            u += self.kd / self.tf * (e - self._filtered)
            self._filtered += ts / self.tf * (e - self._filtered)
        if self.u_limits is not None:
            lo, hi = self.u_limits
            u_sat = min(max(u, lo), hi)
            # clamping: integrate unless saturated and the integral would push further out
            if not (u_sat != u and self.ki * e * (u - u_sat) > 0.0):
                self._integral += self.ki * ts * e
            return u_sat
        self._integral += self.ki * ts * e
        return u

    def to_tf(self):
        """``C(z)`` as a :class:`control.TransferFunction` with ``dt`` (saturation ignored)."""
        import control

        num, den = self.tf_coefficients()
        return control.TransferFunction(num, den, self.dt)

    def tf_coefficients(self):
        """Numerator and denominator of ``C(z)``, descending powers of ``z``, monic denominator.

        With ``D(z) = Tf z + Ts - Tf`` the common denominator is ``(z-1) D(z)``; terms with a
        zero gain are left out, so a PI has the single pole ``z = 1`` and a PD none there.
        """
        kp, ki, kd, ts, tf = self.kp, self.ki, self.kd, self.dt, self.tf
        zm1 = np.array([1.0, -1.0])
        dz = np.array([tf, ts - tf])
        if kd == 0.0 and ki == 0.0:
            return np.array([kp]), np.array([1.0])
        if kd == 0.0:
            return np.polyadd(kp * zm1, [ki * ts]), zm1
        if ki == 0.0:
            return np.polyadd(kp * dz, kd * zm1) / tf, dz / tf
        num = np.polyadd(np.polyadd(kp * np.polymul(zm1, dz), ki * ts * dz), kd * np.polymul(zm1, zm1))
        return num / tf, np.polymul(zm1, dz) / tf

    def frequency_response(self, omega) -> np.ndarray:
        """``C(e^{j omega Ts})`` at the angular frequencies ``omega`` (rad/s).

        At ``omega = 0`` (``z = 1``) it is ``Kp`` without an integral term, infinite with one.
        """
        zm1 = np.exp(1j * np.asarray(omega, dtype=float) * self.dt) - 1.0
        at_one = zm1 == 0
        c = self._response_at(self.dt / np.where(at_one, 1.0, zm1))
        c[at_one] = self.kp if self.ki == 0.0 else complex(math.inf)  # Kd/(Tf + q) -> 0 there
        return c

    def _response_at(self, q) -> np.ndarray:
        """``C`` in its parallel form at ``q = Ts/(z-1)``: ``Kp + Ki q + Kd/(Tf + q)``. Terms
        of zero gain are left out, as in :meth:`tf_coefficients`; the form has no cancelling
        polynomials, so it stays exact near ``z = 1``."""
        c = np.full(np.shape(q), self.kp, dtype=complex)
        if self.ki != 0.0:
            c += self.ki * q
        if self.kd != 0.0:
            c += self.kd / (self.tf + q)
        return c

    def _state_space(self):
        """``(A, B, C, D)`` of ``C(z)``: the controllable canonical form of
        :meth:`tf_coefficients`, element for element what ``scipy.signal.tf2ss`` gives (and
        so ``control.ss(self.to_tf())`` without slycot), without the conversion overhead."""
        num, den = self.tf_coefficients()  # den monic
        n = len(den) - 1
        num = np.concatenate([np.zeros(n + 1 - len(num)), num])
        A = np.zeros((n, n))
        if n:
            A[0] = -den[1:]
            A[1:, :-1] = np.eye(n - 1)
        B = np.eye(n, 1)
        C = (num[1:] - num[0] * den[1:]).reshape(1, n)
        return A, B, C, np.array([[num[0]]])

    def __repr__(self) -> str:
        lim = "" if self.u_limits is None else f", u_limits={self.u_limits!r}"
        return (
            f"DiscretePID(kp={self.kp:.6g}, ki={self.ki:.6g}, kd={self.kd:.6g}, "
            f"dt={self.dt!r}, tf={self.tf:.6g}{lim})"
        )


# --- plants ----------------------------------------------------------------------------------


def _discrete_lti(name, plant, dt=None):
    """Check that ``plant`` is a SISO discrete-time python-control LTI system; return it."""
    import control

    if not isinstance(plant, control.TransferFunction | control.StateSpace):
        raise ValueError(
            f"{name} must be a control.TransferFunction or control.StateSpace, got {type(plant).__name__}"
        )
    if not plant.issiso():
        raise ValueError(f"{name} must be SISO, got {plant.ninputs} inputs and {plant.noutputs} outputs")
    if plant.dt is None or plant.dt is True or plant.dt == 0:
        raise ValueError(
            f"{name} must be discrete-time with a numeric sampling time, got dt={plant.dt!r} "
            "(discretise a continuous plant first, e.g. with control.sample_system)"
        )
    if dt is not None and not math.isclose(plant.dt, dt, rel_tol=1e-9):
        raise ValueError(f"sampling times differ: {name}.dt = {plant.dt!r} s, controller dt = {dt!r} s")
    return plant


def _proper_ss(name, plant, dt=None):
    """``(plant, (A, B, C, D))`` for a SISO discrete LTI plant without direct feed-through.

    A unity-feedback loop around a plant with ``D != 0`` would be algebraic (``y_k`` would
    depend on ``u_k``, which depends on ``y_k``), so every loop, tuner and pole computation
    here refuses one.
    """
    plant = _discrete_lti(name, plant, dt)
    matrices = _ss_matrices(plant)
    if np.any(matrices[3] != 0.0):
        raise ValueError(
            f"{name} must be strictly proper (no direct feed-through, D = 0), "
            f"got D = {matrices[3].item()!r}: the loop around it would be algebraic"
        )
    return plant, matrices


def _tf_polys(plant):
    """Numerator and denominator (descending powers of z, monic) of a SISO LTI plant."""
    import control

    tf = control.tf(plant) if not isinstance(plant, control.TransferFunction) else plant
    num = np.atleast_1d(np.squeeze(np.asarray(tf.num[0][0], dtype=float)))
    den = np.atleast_1d(np.squeeze(np.asarray(tf.den[0][0], dtype=float)))
    num = np.trim_zeros(num, "f") if np.any(num) else np.array([0.0])
    return num / den[0], den / den[0]


def arm_plant(
    params: ArmParameters = ArmParameters(),
    dt: float = 4e-5,
    *,
    n_segments: int = 20,
    u_scale: float = 1.0,
    y_scale: float = 1.0,
    output: str = "tip_displacement",
):
    """The finite-difference arm as a discrete state-space plant (normalised units optional).

    Parameters
    ----------
    params : ArmParameters
        The arm (payload included).
    dt : float
        Sampling period (s): the FD time step, which is the controller's sampling period.
    n_segments : int
        FD segments.
    u_scale, y_scale : float
        The scales of :func:`flexarm.datasets.paper_record`: torque = ``u * u_scale`` (N m) and
        the output in units of ``y_scale`` (m), so the plant maps the normalised input of the
        identified models to their normalised output.
    output : {"tip_displacement", "tip_deflection"}
        The measured output.

    Returns
    -------
    control.StateSpace
        ``2 (n_segments + 1)`` states, strictly proper; its response from rest equals
        :func:`flexarm.fd.simulate` (torque ``u_k`` held over ``[k dt, (k+1) dt)``).

    Notes
    -----
    The leapfrog recursion ``q_k+1 = 2 q_k - q_k-1 + dt^2 M^-1 (e_0 tau_k - K q_k)``
    decouples in the modes of :func:`flexarm.fd.assemble` into ``eta_k+1 = (2 - dt^2 w_j^2)
    eta_k - eta_k-1 + dt^2 f_j tau_k``; each mode is a 2-state block ``[eta_k, eta_k-1]``.
    """
    import control

    from . import fd

    if output not in ("tip_displacement", "tip_deflection"):
        raise ValueError(f"output must be 'tip_displacement' or 'tip_deflection', got {output!r}")
    u_scale = check_finite_positive("u_scale", u_scale)
    y_scale = check_finite_positive("y_scale", y_scale)
    sys_ = fd.assemble(params, n_segments)
    h = fd.check_time_step(dt, params, n_segments)
    force = sys_.torque_participation
    hub, tip = sys_.output_gains([0, sys_.n_segments])
    gain = tip - params.length * hub if output == "tip_deflection" else tip
    m = len(sys_.eigenvalues)
    A = np.zeros((2 * m, 2 * m))
    B = np.zeros((2 * m, 1))
    C = np.zeros((1, 2 * m))
    for j, lam in enumerate(sys_.eigenvalues):
        A[2 * j, 2 * j] = 2.0 - h * h * lam
        A[2 * j, 2 * j + 1] = -1.0
        A[2 * j + 1, 2 * j] = 1.0
        B[2 * j, 0] = h * h * force[j] * u_scale
        C[0, 2 * j] = gain[j] / y_scale
    return control.ss(A, B, C, np.zeros((1, 1)), h)


def linearize_narx(model, dt: float = 4e-5, u0: float | None = 0.0, y0: float = 0.0):
    """Linearise a NARX network about an equilibrium (an operating point held at rest).

    Parameters
    ----------
    model : NARXModel
        Anything with ``delays`` and ``numpy_weights()`` -> ``W1 (n, 2d), b1 (n,), W2 (n,),
        b2``: ``y(t) = W2 . tanh(W1 phi + b1) + b2`` with ``phi = [y(t-1)..y(t-d),
        u(t-1)..u(t-d)]``.
    dt : float
        Sampling period (s).
    u0 : float or None
        Input of the operating point (normalised torque). ``None``: the input that makes
        ``y0`` itself an equilibrium (the one nearest 0), so that the network is linearised
        where a loop holding the reference ``y0`` settles.
    y0 : float
        Output of the operating point. With a given ``u0`` a network may have several
        equilibria ``y* = f(y*, .., u0, ..)`` (the paper's has five at ``u0 = 0``): the one
        nearest ``y0`` is taken (default 0, the rest state a loop starts from).

    Returns
    -------
    control.TransferFunction
        The ARX model ``dy(t) = sum g_i dy(t-i) + sum h_i du(t-i)`` of the Jacobian at the
        equilibrium, in deviations from it: what Simulink's PID tuner does to a nonlinear
        plant before tuning. Its ``y_star`` and ``u_star`` attributes hold the operating point.

    Raises
    ------
    ValueError
        If no equilibrium lies in ``[y0 - 10, y0 + 10]`` (or, with ``u0=None``, no input in
        ``[-10, 10]`` holds ``y0``).
    """
    import control

    w = _narx_weights(model)
    d = w.delays
    dt = check_finite_positive("dt", dt)
    y0 = check_finite("y0", y0)
    if u0 is None:
        us = np.linspace(-10.0, 10.0, 20_001)
        ru = narx_kernel.output(w, narx_kernel.held_activation(w, y0, us)) - y0
        cand = [float(us[i]) for i in np.nonzero(ru == 0.0)[0]]
        for i in np.nonzero(np.sign(ru[:-1]) * np.sign(ru[1:]) < 0)[0]:
            cand.append(
                optimize.brentq(
                    lambda u: float(narx_kernel.output(w, narx_kernel.held_activation(w, y0, u)) - y0),
                    us[i],
                    us[i + 1],
                    xtol=1e-15,
                )
            )
        if not cand:
            raise ValueError(f"no input in [-10, 10] holds the NARX model at the equilibrium y0={y0!r}")
        u0 = min(cand, key=abs)
    u0 = check_finite("u0", u0)

    def residual(y):
        return narx_kernel.output(w, narx_kernel.held_activation(w, y, u0)) - y

    grid = np.linspace(y0 - 10.0, y0 + 10.0, 20_001)
    res = residual(grid)
    roots = [float(grid[i]) for i in np.nonzero(res == 0.0)[0]]
    for i in np.nonzero(np.sign(res[:-1]) * np.sign(res[1:]) < 0)[0]:
        roots.append(optimize.brentq(residual, grid[i], grid[i + 1], xtol=1e-15))
    if not roots:
        raise ValueError(f"no equilibrium of the NARX model in [{y0 - 10.0!r}, {y0 + 10.0!r}] at u0={u0!r}")
    y_star = min(roots, key=lambda r: abs(r - y0))
    g = narx_kernel.jacobian_at(w, narx_kernel.held_activation(w, y_star, u0))
    den = np.r_[1.0, -g[:d]]
    num = np.r_[0.0, g[d:]]
    lin = control.TransferFunction(num, den, dt)
    lin.y_star = float(y_star)
    lin.u_star = float(u0)
    return lin


def _narx_weights(model):
    """``model``'s weights as a :class:`flexarm.narx_kernel.NARXWeights`."""
    if not hasattr(model, "numpy_weights") or not hasattr(model, "delays"):
        raise ValueError(
            f"plant must be a control LTI system or a NARXModel (with delays and "
            f"numpy_weights()), got {type(model).__name__}"
        )
    d = int(model.delays)
    if d < 1:
        raise ValueError(f"plant.delays must be an integer >= 1, got {model.delays!r}")
    w = model.numpy_weights()
    return narx_kernel.NARXWeights(w["W1"], w["b1"], w["W2"], w["b2"], d)


def _is_lti(plant) -> bool:
    import control

    return isinstance(plant, control.TransferFunction | control.StateSpace)


# --- tuning ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class PIDTuning:
    """What :func:`tune_pid` returns: the controller and the margins it achieves."""

    controller: DiscretePID  # the tuned controller
    crossover: float  # gain-crossover frequency wc of the loop (rad/s)
    phase_margin: float  # achieved phase margin (deg), by control.stability_margins
    gain_margin: float  # achieved gain margin (factor; inf if the phase never crosses -180)
    max_sensitivity: float  # Ms = max |1/(1 + L)| on the frequency grid
    closed_loop_poles: np.ndarray  # poles of the closed loop (all inside the unit circle)
    target_phase_margin: float  # the phase margin asked for (deg)
    loop_sign: int  # +1 or -1: the sign of the plant gain the gains carry
    form: str  # "P", "PI", "PD" or "PID"

    @property
    def crossover_hz(self) -> float:
        """Crossover frequency in Hz."""
        return self.crossover / (2 * np.pi)

    @property
    def gain_margin_db(self) -> float:
        """Gain margin in dB."""
        return 20 * math.log10(self.gain_margin) if math.isfinite(self.gain_margin) else math.inf


def loop_transfer(plant, controller: DiscretePID):
    """The loop transfer function ``L(z) = C(z) G(z)`` (python-control)."""
    plant = _discrete_lti("plant", plant, controller.dt)
    return controller.to_tf() * plant


def _normalised(form, T, wc, dt, integral_ratio, n_filter, pi_fallback=False):
    """The controller ``C/Kp`` of the tuner's parametrisation (Kp = 1) at crossover ``wc``.

    ``T`` is the one free time constant: ``Ti`` for a PI (and a PID's ``pi_fallback``), ``Td``
    for a PD or PID (whose ``Ti = integral_ratio / wc``); a P has none.
    """
    if form == "P":
        return DiscretePID(1.0, 0.0, 0.0, dt)
    if form == "PI" or pi_fallback:
        return DiscretePID(1.0, 1.0 / T, 0.0, dt)
    ki = 0.0 if form == "PD" else wc / integral_ratio
    return DiscretePID(1.0, ki, T, dt, tf=max(T / n_filter, dt))


def _normalised_response(form, T, wc, dt, integral_ratio, n_filter, pi_fallback=False):
    """``C/Kp`` of :func:`_normalised` at ``z = e^{j wc dt}``, vectorised over ``T``."""
    T = np.asarray(T, dtype=float)
    q = dt / (np.exp(1j * wc * dt) - 1.0)  # Ts/(z-1)
    if form == "PI" or pi_fallback:
        return 1.0 + q / T
    ki = 0.0 if form == "PD" else wc / integral_ratio
    return 1.0 + ki * q + T / (np.maximum(T / n_filter, dt) + q)


def _wrap(deg):
    return (np.asarray(deg) + 180.0) % 360.0 - 180.0


#: log(w T) of the scan in :func:`_design_at`: 81 points from 1e-4 to 1e4.
_LOG_WT = np.log(np.logspace(-4, 4, 81))


def _design_at(w, sign, g_w, form, pm, dt, integral_ratio, n_filter):
    """Gains giving ``arg(C L) = -180 + pm`` and ``|C L| = 1`` at ``w``, or None if impossible."""
    need = float(_wrap(-180.0 + pm - np.degrees(np.angle(sign * g_w))))
    if form == "P":
        if abs(need) > 1e-6:
            return None
        c = DiscretePID(1.0, 0.0, 0.0, dt)
    else:
        c = None
        # C/Kp depends on one time constant T: its phase at w is scanned over
        # w T in [1e-4, 1e4] and the first crossing of `need` refined by brentq. A PID whose
        # fixed integral lag exceeds the phase needed falls back to Td = 0 and a free Ti.
        for fallback in (False, True) if form == "PID" else (False,):
            args = (form, w, dt, integral_ratio, n_filter, fallback)

            def excess(logT, args=args):
                resp = _normalised_response(args[0], np.exp(logT), *args[1:])
                return _wrap(np.degrees(np.angle(resp)) - need)

            grid = _LOG_WT - math.log(w)
            ph = excess(grid)
            idx = np.nonzero((np.sign(ph[:-1]) * np.sign(ph[1:]) <= 0) & (np.abs(np.diff(ph)) < 90.0))[0]
            if len(idx):
                i = idx[0]
                logT = optimize.brentq(lambda x, f=excess: float(f(x)), grid[i], grid[i + 1], xtol=1e-14)
                c = _normalised(form, math.exp(logT), w, dt, integral_ratio, n_filter, fallback)
                break
        if c is None:
            return None
    kp = sign / abs(g_w * c.frequency_response([w])[0])
    return DiscretePID(kp * c.kp, kp * c.ki, kp * c.kd, dt, tf=c.tf)


def _ss_matrices(sys_):
    import control

    ss = control.ss(sys_)
    return tuple(np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))


def _response(plant_ss, z):
    """``C (zI - A)^-1 B + D`` at the points ``z`` (batched solves)."""
    A, B, C, D = plant_ss
    z = np.atleast_1d(z)
    if len(A) == 0:
        return np.full(z.shape, D.item(), dtype=complex)
    M = z[:, None, None] * np.eye(len(A)) - A
    x = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (len(z),) + B.shape))
    return (C @ x)[:, 0, 0] + D.item()


def _closed_loop_poles(ctrl, plant_ss):
    """Eigenvalues of the unity-feedback loop of ``ctrl`` around the plant (state space)."""
    A, B, C, _ = plant_ss  # strictly proper: checked by _proper_ss in every caller
    Ac, Bc, Cc, Dc = ctrl._state_space()
    top = np.hstack([A - B @ Dc @ C, B @ Cc])
    bottom = np.hstack([-Bc @ C, Ac])
    return np.linalg.eigvals(np.vstack([top, bottom]))


def closed_loop_poles(plant, controller: DiscretePID) -> np.ndarray:
    """Poles of the unity-feedback loop of ``controller`` around an LTI ``plant``.

    The loop is stable when all lie strictly inside the unit circle. Saturation is ignored.

    Raises
    ------
    ValueError
        If the plant is not a strictly proper SISO discrete LTI system with the controller's dt.
    """

    if not isinstance(controller, DiscretePID):
        raise ValueError(f"controller must be a DiscretePID, got {type(controller).__name__}")
    return _closed_loop_poles(controller, _proper_ss("plant", plant, controller.dt)[1])


def _assess(ctrl, plant_ss, q, g):
    """Grid margins of ``L = C G`` (``q = Ts/(z-1)`` and ``g = G(z)`` on the grid): stability,
    phase margins at every crossing, Ms."""
    poles = _closed_loop_poles(ctrl, plant_ss)
    stable = bool(np.all(np.abs(poles) < 1.0 - 1e-12))
    L = ctrl._response_at(q) * g
    mag = np.abs(L)
    cross = np.nonzero(np.diff(np.sign(mag - 1.0)) != 0)[0]
    if len(cross):  # margins in [0, 360), a negative real L (angle +180 deg) giving 0
        pms = _wrap(np.degrees(np.angle(L[cross]))) + 180.0
    else:  # no gain crossing on the grid: no phase-margin limit (inf, not NaN)
        pms = np.array([np.inf])
    ms = float(np.max(1.0 / np.abs(1.0 + L)))
    return stable, float(np.min(pms)), ms, poles


def tune_pid(
    plant,
    phase_margin: float = 60.0,
    crossover: float | None = None,
    form: str = "PID",
    *,
    max_sensitivity: float = 1.7,
    integral_ratio: float = 10.0,
    filter_ratio: float = 10.0,
    u_limits=None,
) -> PIDTuning:
    """Tune a :class:`DiscretePID` for a discrete plant: a target phase margin at a crossover.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        SISO, discrete-time (its ``dt`` is the controller's). Unstable, integrating and
        negative-gain plants are allowed.
    phase_margin : float
        Target phase margin (deg), in (0, 90); 60 by default, as ``pidtune``.
    crossover : float, optional
        Gain-crossover frequency wc (rad/s), below the Nyquist frequency ``pi/dt``. Default:
        chosen as described below.
    form : {"P", "PI", "PD", "PID"}
        Controller structure.
    max_sensitivity : float
        Robustness bound used to choose wc: the largest ``|1/(1+L)|`` allowed (> 1). 1.7 keeps
        a gain margin of at least 1.7/0.7 = 2.4 (7.7 dB).
    integral_ratio : float
        ``wc Ti`` for a PID: the integral zero sits at ``wc / integral_ratio``, a decade below
        the crossover by default, so that it costs only ``atan(1/10) = 5.7`` degrees there
        (a faster integral makes the large overshoot of a type-2 loop around an integrating
        plant: the error of a step then has zero integral).
    filter_ratio : float
        ``N`` in ``Tf = max(Td/N, Ts)``.
    u_limits : (float, float), optional
        Passed to the controller (saturation with anti-windup; the design itself is linear).

    Returns
    -------
    PIDTuning

    Raises
    ------
    ValueError
        On a bad argument or plant (see :func:`closed_loop`), or if no design meets the
        target: the message says which condition failed (the phase needed cannot be
        supplied by this form at wc, the loop is unstable, another crossover has a smaller
        phase margin, or no wc keeps ``Ms <= max_sensitivity``).

    Notes
    -----
    The algorithm (python-control has no ``pidtune``; this is a documented stand-in):

    1. Parametrise the controller by one time constant: ``C = Kp (1 + Ts/(Ti (z-1)) +
       Td (z-1)/(Tf (z-1) + Ts))`` with ``Ti = integral_ratio / wc`` fixed and ``Td`` free,
       ``Tf = max(Td/N, Ts)``, for a PID; ``Td`` for a PD, ``Ti`` for a PI, none for a P.
    2. For a crossover wc, the phase the controller must supply is
       ``phi_c = -180 + PM - arg(s G(e^{j wc Ts}))`` (wrapped to (-180, 180]), with ``s = +-1``
       the sign of the plant gain. Scan the phase of ``C/Kp`` at wc over ``wc T`` in
       ``[1e-4, 1e4]``, refine its first crossing of ``phi_c`` (brentq; none: this form
       cannot supply the phase at wc), then set ``|Kp|`` so that ``|C G| = 1`` at wc. The
       gains carry the sign ``s``. When a PID's fixed integral lag is more than the phase
       needed, it falls back to ``Td = 0`` with ``Ti`` solved instead (a PI).
    3. Choose wc (when not given) for a balanced trade-off of speed against robustness: scan
       160 log-spaced frequencies from ``1e-5`` to ``0.9`` times the Nyquist frequency, for
       both signs ``s`` (so that a negative, integrating or unstable plant needs no DC gain),
       and keep the fastest design that (a) gives a stable closed loop, (b) has no other gain
       crossover with a phase margin more than 1 degree below the target, and (c) keeps the
       maximum sensitivity ``Ms <= max_sensitivity`` on a 4000-point grid. The scan runs from
       the fastest crossover down and stops at the first design that passes (at most one sign
       can pass at a crossover: the two ask for phases 180 degrees apart).
    4. Verify the choice independently: ``control.stability_margins`` must give a phase
       margin within 1 degree of the target, and the closed-loop poles (eigenvalues of the
       state-space loop, so that a 42-state plant such as :func:`arm_plant` needs no
       polynomials) must lie inside the unit circle.

    The paper tunes "by the interactive design mode" of MATLAB's PID tuner, whose
    algorithm is not published; it reports 6 % overshoot and a 0.002 steady-state error.
    """
    import control

    plant = _discrete_lti("plant", plant)
    dt = float(plant.dt)
    pm = check_real("phase_margin", phase_margin, low=0.0, high=90.0, low_open=True, high_open=True)
    if form not in FORMS:
        raise ValueError(f"form must be one of {FORMS}, got {form!r}")
    ms_max = check_real("max_sensitivity", max_sensitivity, low=1.0, low_open=True)
    ratio = check_finite_positive("integral_ratio", integral_ratio)
    n_filter = check_finite_positive("filter_ratio", filter_ratio)
    w_nyq = math.pi / dt
    if crossover is not None:
        crossover = check_real("crossover", crossover, low=0.0, high=w_nyq, low_open=True, high_open=True)
    plant, plant_ss = _proper_ss("plant", plant)
    omega = np.logspace(math.log10(w_nyq) - 6, math.log10(w_nyq * 0.9999), 4000)
    if isinstance(plant, control.TransferFunction):
        num_g, den_g = _tf_polys(plant)  # polynomials: exact and fast for the low-order models

        def g_at(w):
            z = np.exp(1j * np.asarray(w) * dt)
            return np.polyval(num_g, z) / np.polyval(den_g, z)
    else:  # a state-space plant (the FD arm has 42 states): no polynomials

        def g_at(w):
            resp = _response(plant_ss, np.exp(1j * np.asarray(w, dtype=float) * dt))
            return resp if np.ndim(w) else complex(resp[0])

    g = np.atleast_1d(g_at(omega))
    q_grid = dt / (np.exp(1j * omega * dt) - 1.0)  # Ts/(z-1): every candidate's C on the grid
    if not np.any(np.abs(g) > 0):
        raise ValueError("plant has a zero frequency response: no controller can act on it")

    if form == "P":
        # a P controller adds no phase: wc is where the plant's own phase is -180 + PM
        ph = _wrap(-180.0 + pm - np.degrees(np.angle(g)))
        candidates = []
        for s in (1, -1):
            phs = _wrap(ph + (180.0 if s < 0 else 0.0))
            for i in np.nonzero(np.diff(np.sign(phs)) != 0)[0]:
                if abs(phs[i] - phs[i + 1]) < 90.0:

                    def f(lw, s=s):
                        return float(_wrap(-180.0 + pm - np.degrees(np.angle(s * g_at(math.exp(lw))))))

                    lw = optimize.brentq(f, math.log(omega[i]), math.log(omega[i + 1]), xtol=1e-13)
                    candidates.append((math.exp(lw), s))
        if crossover is not None:
            candidates = [(w, s) for w, s in candidates if math.isclose(w, crossover, rel_tol=1e-3)]
            if not candidates:
                raise ValueError(
                    f"a P controller cannot give phase_margin={pm} deg at crossover={crossover!r} "
                    "rad/s: the plant's phase there is not -180 + phase_margin"
                )
    else:
        ws = (
            [crossover]
            if crossover is not None
            else list(np.logspace(math.log10(w_nyq) - 5, math.log10(0.9 * w_nyq), 160))
        )
        candidates = [(w, s) for w in ws for s in (1, -1)]

    # The fastest design wins, so scan from the fastest crossover down and stop at the first
    # that passes: the whole scan's choice at a fraction of its cost. (The two signs cannot both
    # pass at one crossover: they ask the controller for phases 180 degrees apart, and a PID's
    # phase spans less, from -90 to +90 degrees.) A failure keeps, for each reason, the
    # candidate that comes first in the scan's own order.
    reasons = {}

    def fail(key, i, value):
        if key not in reasons or i < reasons[key][0]:
            reasons[key] = (i, value)

    best = None
    for i in sorted(range(len(candidates)), key=lambda i: -candidates[i][0]):
        w, s = candidates[i]
        ctrl = _design_at(w, s, g_at(w), form, pm, dt, ratio, n_filter)
        if ctrl is None:
            fail("phase", i, w)
            continue
        stable, pm_grid, ms, poles = _assess(ctrl, plant_ss, q_grid, g)
        if not stable:
            fail("unstable", i, w)
            continue
        if pm_grid < pm - 1.0:
            fail("other crossover", i, (w, pm_grid))
            continue
        if crossover is None and ms > ms_max:
            fail("ms", i, (w, ms))
            continue
        best = (w, ctrl, ms, poles, s)
        break

    if best is None:
        where = f"crossover={crossover!r} rad/s" if crossover is not None else "any crossover scanned"
        parts = []
        if "phase" in reasons:
            parts.append(f"a {form} cannot supply the phase needed")
        if "unstable" in reasons:
            parts.append("the closed loop is unstable")
        if "other crossover" in reasons:
            worst = reasons["other crossover"][1][1]
            parts.append(f"another gain crossover has a phase margin of {worst:.3g} deg")
        if "ms" in reasons:
            parts.append(f"the maximum sensitivity exceeds max_sensitivity={ms_max}")
        if not candidates:  # a P: no crossing of the phase it needs
            parts.append("a P adds no phase, and the scan's grid shows the plant's phase crossing "
                         "-180 + phase_margin (for either sign of the gain) nowhere")
        raise ValueError(f"no {form} design with phase_margin={pm} deg at {where}: " + "; ".join(parts))
    w, ctrl, ms, poles, s = best
    if u_limits is not None:
        ctrl = DiscretePID(ctrl.kp, ctrl.ki, ctrl.kd, dt, tf=ctrl.tf, u_limits=u_limits)
    L = ctrl.to_tf() * plant
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        # margins of a loop with poles on the unit circle (integrators) divide by zero there
        warnings.simplefilter("ignore")
        gm, pm_ach, _, _, wgc, _ = control.stability_margins(L)
    gm = float(gm) if gm is not None and np.isfinite(gm) else math.inf
    if not abs(pm_ach - pm) <= 1.0:
        raise ValueError(
            f"the {form} design at crossover {w:.6g} rad/s achieves a phase margin of "
            f"{pm_ach:.4g} deg by control.stability_margins, not {pm} +- 1 deg"
        )
    if not np.all(np.abs(poles) < 1.0):
        raise ValueError(f"the {form} design at crossover {w:.6g} rad/s gives an unstable closed loop")
    return PIDTuning(
        controller=ctrl,
        crossover=float(w),
        phase_margin=float(pm_ach),
        gain_margin=gm,
        max_sensitivity=ms,
        closed_loop_poles=poles,
        target_phase_margin=pm,
        loop_sign=s,
        form=form,
    )


# --- closed loops ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ClosedLoopResult:
    """The loop of Figs. 15 and 19, sampled at ``t``: ``e = r - y``, ``u = C e``,
    ``y = G (u + d_in) + d_out``."""

    t: np.ndarray  # sample times (s)
    y: np.ndarray  # measured output (plant output plus an output disturbance)
    u: np.ndarray  # control signal from the PID (before an input disturbance is added)
    e: np.ndarray  # error r - y
    reference: np.ndarray  # the reference r
    disturbance: np.ndarray  # the disturbance d (zeros if none)
    disturbance_at: str  # "output" or "input"


def closed_loop(
    plant,
    controller: DiscretePID,
    reference,
    disturbance=None,
    disturbance_at: str = "output",
) -> ClosedLoopResult:
    """Run the unity-feedback loop of Figs. 15 and 19 sample by sample, from rest.

    Parameters
    ----------
    plant : control.TransferFunction, control.StateSpace or NARXModel
        A strictly proper SISO discrete-time LTI plant (the ARX model), or a NARX network
        (anything with ``delays`` and ``numpy_weights()``, see :func:`linearize_narx`). A
        NARX plant with a ``dt`` attribute has it checked against the controller's.
    controller : DiscretePID
        Copied and reset: the caller's controller is not changed.
    reference : array_like
        Reference ``r_k``, 1-D, finite (sampled at the controller's ``dt``).
    disturbance : array_like, optional
        ``d_k``, the same length as ``reference``.
    disturbance_at : {"output", "input"}
        Where ``d`` enters: added to the measured output, or to the plant input (a load
        torque).

    Returns
    -------
    ClosedLoopResult

    Raises
    ------
    ValueError
        For non-finite or mismatched signals, an unknown ``disturbance_at``, a plant that is
        not discrete-time or not SISO, a plant with direct feed-through (an algebraic loop),
        or sampling times that differ.

    Notes
    -----
    At each sample: the plant output ``y_k`` (which depends on inputs up to ``k-1`` only),
    ``e_k = r_k - y_k``, ``u_k = PID(e_k)``, then the plant advances with ``u_k + d_in,k``.
    The LTI path steps the state space ``x_k+1 = A x_k + B v_k``; the NARX path evaluates
    ``y_k = W2 . tanh(W1 phi_k + b1) + b2`` in the compiled loop of
    :func:`flexarm.narx_kernel.closed_loop`. Without saturation the LTI result equals
    ``control.feedback`` with ``control.forced_response`` (see the tests).
    """
    if not isinstance(controller, DiscretePID):
        raise ValueError(f"controller must be a DiscretePID, got {type(controller).__name__}")
    r = as_signal("reference", reference)
    d = np.zeros_like(r) if disturbance is None else as_signal("disturbance", disturbance)
    same_length(reference=r, disturbance=d)
    if disturbance_at not in ("output", "input"):
        raise ValueError(f"disturbance_at must be 'output' or 'input', got {disturbance_at!r}")
    ctrl = controller.copy()
    ctrl.reset()
    d_out = d if disturbance_at == "output" else np.zeros_like(r)
    d_in = d if disturbance_at == "input" else np.zeros_like(r)
    if _is_lti(plant):
        y, u = _loop_lti(plant, ctrl, r, d_out, d_in)
    else:
        y, u = _loop_narx(plant, ctrl, r, d_out, d_in)
    t = np.arange(len(r)) * ctrl.dt
    return ClosedLoopResult(t, y, u, r - y, r, d.copy(), disturbance_at)


#: Loops with at most this many plant states, and no saturation, run as transfer functions
#: through scipy.signal.lfilter (exact: the loop is LTI); larger unsaturated ones run in the
#: closed loop's eigenvectors (:func:`_loop_lti_modal`); saturated ones step the state space.
_FILTER_MAX_STATES = 8
#: A closed loop whose output passes this bound has diverged (an unstable loop).
DIVERGENCE_BOUND = 1e100


def _loop_lti(plant, ctrl, r, d_out, d_in):
    import control

    plant, _ = _proper_ss("plant", plant, ctrl.dt)
    ss = control.ss(plant)
    out = None
    if ctrl.u_limits is None and ss.nstates <= _FILTER_MAX_STATES:
        out = _loop_lti_filter(plant, ctrl, r, d_out, d_in)
    elif ctrl.u_limits is None:
        out = _loop_lti_modal(ss, ctrl, r, d_out, d_in)
    y, u = out if out is not None else _loop_lti_stepwise(ss, ctrl, r, d_out, d_in)
    _check_bounded(y)
    return y, u


def _check_bounded(y):
    bad = ~(np.abs(y) <= DIVERGENCE_BOUND)
    if bad.any():
        k = int(np.argmax(bad))
        raise DivergenceError(
            f"the closed loop diverged: |y| left {DIVERGENCE_BOUND:g} at sample {k} of {len(y)} "
            "(the loop is unstable)",
            sample=k,
            value=float(y[k]),
            bound=DIVERGENCE_BOUND,
            partial=y[:k].copy(),
        )


def _zinv(num, den):
    """Coefficients in powers of z^-1 for lfilter, from descending powers of z."""
    num = np.concatenate([np.zeros(len(den) - len(num)), num])
    return num, den


def _loop_lti_filter(plant, ctrl, r, d_out, d_in):
    """The unsaturated loop as transfer functions: with G = Ng/Dg and C = Nc/Dc,
    ``y (Dg Dc + Ng Nc) = Ng Nc r + Ng Dc d_in + Dg Dc d_out`` and ``u = C (r - y)``."""
    from scipy import signal

    ng, dg = _tf_polys(plant)
    nc, dc = ctrl.tf_coefficients()
    den = np.polyadd(np.polymul(dg, dc), np.polymul(ng, nc))
    with np.errstate(over="ignore", invalid="ignore"):
        y = signal.lfilter(*_zinv(np.polymul(ng, nc), den), r)
        if np.any(d_in):
            y += signal.lfilter(*_zinv(np.polymul(ng, dc), den), d_in)
        if np.any(d_out):
            y += signal.lfilter(*_zinv(np.polymul(dg, dc), den), d_out)
        u = signal.lfilter(*_zinv(nc, dc), r - y)
    return y, u


#: The modal path is used while the closed loop's eigenvectors are at most this ill-conditioned
#: (its rounding is of the order of eps * cond(V)); beyond it the loop is stepped.
_MODAL_MAX_COND = 1e8


def _loop_lti_modal(ss, ctrl, r, d_out, d_in):
    """The unsaturated loop in the eigenvectors of its closed-loop matrix (large plants, such
    as the FD arm): one complex first-order recursion per pole, each through lfilter.

    With ``w = r - d_out`` the loop is ``X+ = Acl X + Bw w + Bd d_in``, ``y = Cy X + d_out``,
    ``u = Cu X + Dc w``. Returns None when the eigenvectors are too ill-conditioned to trust.
    """
    from scipy import signal

    A, B, C = (np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C))
    Ac, Bc, Cc, Dc = ctrl._state_space()
    nc = Ac.shape[0]
    acl = np.block([[A - B @ Dc @ C, B @ Cc], [-Bc @ C, Ac]])
    bw = np.vstack([B @ Dc, Bc])[:, 0]
    bd = np.concatenate([B[:, 0], np.zeros(nc)])
    lam, V = np.linalg.eig(acl)
    if not np.linalg.cond(V) <= _MODAL_MAX_COND:
        return None
    Vi = np.linalg.inv(V)
    gw, gd = Vi @ bw, Vi @ bd
    cy = np.concatenate([C[0], np.zeros(nc)]) @ V
    cu = np.concatenate([-Dc[0, 0] * C[0], Cc[0]]) @ V
    w = r - d_out
    y = np.zeros(len(r))
    u = np.zeros(len(r))
    with np.errstate(over="ignore", invalid="ignore"):
        for j, pole in enumerate(lam):
            drive = gw[j] * w + gd[j] * d_in if np.any(d_in) else gw[j] * w
            z = signal.lfilter([0.0, 1.0], [1.0, -pole], drive)
            y += (cy[j] * z).real
            u += (cu[j] * z).real
    return y + d_out, u + Dc[0, 0] * w


def _loop_lti_stepwise(ss, ctrl, r, d_out, d_in):
    """The loop sample by sample (saturation, or too many states for a transfer function)."""
    A, B, C = (np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C))
    b = B[:, 0].copy()
    c = C[0].copy()
    x = np.zeros(len(b))
    n = len(r)
    y = np.full(n, np.nan)
    u = np.full(n, np.nan)
    step = ctrl.step
    dot = np.dot
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n):
            yk = dot(c, x) + d_out[k]
            if k % 256 == 0 and not abs(yk) <= DIVERGENCE_BOUND:
                y[k] = yk
                break  # diverged: reported by _check_bounded
            uk = step(r[k] - yk)
            x = A @ x + b * (uk + d_in[k])
            y[k] = yk
            u[k] = uk
    return y, u


def _loop_narx(model, ctrl, r, d_out, d_in):
    w = _narx_weights(model)
    model_dt = getattr(model, "dt", None)
    if model_dt is not None and not math.isclose(float(model_dt), ctrl.dt, rel_tol=1e-9):
        raise ValueError(f"sampling times differ: plant.dt = {model_dt!r} s, controller dt = {ctrl.dt!r} s")
    return narx_kernel.closed_loop(w, r, d_out, d_in, kp=ctrl.kp, ki=ctrl.ki, kd=ctrl.kd, dt=ctrl.dt,
                                   tf=ctrl.tf, u_limits=ctrl.u_limits)


# --- step-response metrics -------------------------------------------------------------------


@dataclass(frozen=True)
class StepMetrics:
    """Step-response characteristics, as :func:`control.step_info` defines them."""

    overshoot: float  # peak above the final value, % of the final value change
    steady_state_error: float  # |reference - final output| (output units)
    rise_time: float  # 10 % to 90 % of the final value change (s)
    settling_time: float  # time after the step until |y - y_final| stays < 2 % (s)
    peak: float  # largest output (output units)
    final_value: float  # the output at the end of the window


def step_metrics(
    t,
    y,
    reference,
    *,
    t_step: float | None = None,
    settling_threshold: float = 0.02,
    rise_limits=(0.1, 0.9),
) -> StepMetrics:
    """Overshoot, steady-state error, rise and settling time of a step response.

    Parameters
    ----------
    t, y : array_like
        Time (s) and response, 1-D, finite, the same length; the window should end after the
        response has settled (the final value is ``y[-1]``, as in ``control.step_info``).
    reference : float or array_like
        The step's final value, or the whole reference signal (its step time is then the
        first sample where it leaves its initial value, and its final value its last).
    t_step : float, optional
        Time of the step (s); default: from ``reference`` if it is a signal, else ``t[0]``.
        Samples before it are ignored and times are measured from it.
    settling_threshold : float
        Settling band, a fraction of the final value (0.02 as step_info).
    rise_limits : (float, float)
        Fractions of the final value between which the rise time is measured.

    Returns
    -------
    StepMetrics

    Raises
    ------
    ValueError
        For bad signals, a final value of zero, or a step time outside ``t``.

    Notes
    -----
    The response is taken to start from zero at the step, as in ``control.step_info``;
    overshoot, rise and settling are relative to the final value ``y_final`` (so they
    equal step_info's), the steady-state error is ``|r_final - y_final|``.
    """
    t = as_signal("t", t, min_length=2)
    y = as_signal("y", y, min_length=2)
    same_length(t=t, y=y)
    if np.ndim(reference) == 0:
        r_final = check_finite("reference", reference)
        t0 = t[0] if t_step is None else check_finite("t_step", t_step)
    else:
        ref = as_signal("reference", reference)
        same_length(t=t, reference=ref)
        r_final = float(ref[-1])
        changed = np.nonzero(ref != ref[0])[0]
        t0 = float(t[changed[0]] if len(changed) else t[0])
        if t_step is not None:
            t0 = check_finite("t_step", t_step)
    if not t[0] <= t0 <= t[-1]:
        raise ValueError(f"t_step must be within t = [{float(t[0])!r}, {float(t[-1])!r}] s, got {t0!r}")
    lo, hi = rise_limits
    thr = check_real("settling_threshold", settling_threshold, low=0.0, low_open=True)
    keep = t >= t0
    tt, yy = t[keep] - t0, y[keep]
    yf = float(yy[-1])
    if yf == 0.0:
        raise ValueError("the final value y[-1] is 0: overshoot and settling are undefined")
    sgn = np.sign(yf)
    i_lo = int(np.nonzero(sgn * (yy - lo * yf) >= 0)[0][0])
    i_hi = int(np.nonzero(sgn * (yy - hi * yf) >= 0)[0][0])
    outside = np.nonzero(np.abs(yy / yf - 1) >= thr)[0]
    settled = 0 if outside.size == 0 else outside[-1] + 1
    settling = float(tt[settled]) if settled < len(tt) else math.nan
    dy = abs((sgn * yy).max()) - abs(yf)
    overshoot = abs(100.0 * dy / yf) if dy > 0 else 0.0
    return StepMetrics(
        overshoot=float(overshoot),
        steady_state_error=abs(r_final - yf),
        rise_time=float(tt[i_hi] - tt[i_lo]),
        settling_time=settling,
        peak=float(yy[np.argmax(np.abs(yy))]),
        final_value=yf,
    )


# --- attenuation in the frequency domain -----------------------------------------------------


def attenuation_db(f, h_uncontrolled, h_controlled, freqs, half_width: float = 2.0) -> np.ndarray:
    """The reduction of a frequency response's peak near each of ``freqs``, in dB.

    ``20 log10( max |H_uncontrolled| / max |H_controlled| )`` over the band
    ``f0 +- half_width`` (Hz) around each ``f0`` of ``freqs``: positive is attenuation.

    Parameters
    ----------
    f : array_like
        Frequencies of the two estimates (Hz), e.g. :attr:`flexarm.validation.FRF.f`.
    h_uncontrolled, h_controlled : array_like
        Complex (or magnitude) responses on ``f``.
    freqs : array_like
        Band centres (Hz), e.g. the resonances.
    half_width : float
        Half-width of each band (Hz), at least one frequency step.

    Raises
    ------
    ValueError
        For mismatched lengths, or a band that holds no frequency of ``f``.
    """
    f = as_signal("f", f, min_length=2)
    hu = np.abs(np.asarray(h_uncontrolled, dtype=complex))
    hc = np.abs(np.asarray(h_controlled, dtype=complex))
    for name, h in (("h_uncontrolled", hu), ("h_controlled", hc)):
        if h.ndim != 1 or not np.all(np.isfinite(h)):
            raise ValueError(
                f"{name} must be a finite 1-D frequency response, got shape {h.shape} "
                f"with {int(np.sum(~np.isfinite(h)))} non-finite values"
            )
    same_length(f=f, h_uncontrolled=hu, h_controlled=hc)
    hw = check_finite_positive("half_width", half_width)
    out = []
    for f0 in np.atleast_1d(np.asarray(freqs, dtype=float)).tolist():
        band = np.abs(f - f0) <= hw
        if not band.any():
            raise ValueError(f"the band {f0!r} +- {hw!r} Hz holds no frequency of f")
        with np.errstate(divide="ignore"):
            out.append(20.0 * np.log10(hu[band].max() / hc[band].max()))
    return np.array(out)
