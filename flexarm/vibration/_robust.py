"""Fixed robust designs for 0-100 g: H-infinity mixed sensitivity, and LQG with loop-transfer recovery."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._checks import check_finite_positive, check_instance
from ._common import frequency_response, output_rows
from ._design import lqg_design
from ._loops import loop_margins, margins_of
from ._models import IdentifiedModels

__all__ = [
    "HinfDesign",
    "hinf_design",
    "lqg_ltr_design",
    "lqr_margins",
    "multiplicative_uncertainty",
    "w_plane",
]


def w_plane(sys, dt: float):
    """The continuous ``w``-plane equivalent of a discrete state space: the inverse bilinear map.

    ``z = (1 + s dt / 2) / (1 - s dt / 2)``: with ``E = (I + A)^-1`` and ``a = 2 / dt``,
    ``A_w = a E (A - I)``, ``B_w = sqrt(2 a) E B``, ``C_w = sqrt(2 a) C E``, ``D_w = D - C E B``,
    so that ``G_w(j w_w) = G(exp(j w dt))`` at ``w_w = a tan(w dt / 2)`` exactly (the tests
    check it). An H-infinity norm is the peak over frequency, so it is the same in both planes:
    a controller designed in the ``w``-plane and mapped back by the forward bilinear map
    (``control.sample_system(..., method="tustin")``) achieves the same ``gamma`` on the
    discrete plant, at the loop's ``dt``, without a discretisation error. ``A`` must not have
    an eigenvalue at -1.
    """
    import control

    ts = check_finite_positive("dt", dt)
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    if np.min(np.abs(np.linalg.eigvals(A) + 1.0)) < 1e-9:
        raise ValueError("sys must have no pole at z = -1 for the bilinear map, got one")
    a = 2.0 / ts
    E = np.linalg.inv(np.eye(n) + A)
    k = math.sqrt(2.0 * a)
    return control.ss(a * E @ (A - np.eye(n)), k * E @ B, k * C @ E, D - C @ E @ B)


def multiplicative_uncertainty(nominal, others, dt: float, omega) -> np.ndarray:
    """``l(w) = max_i |G_i / G_0 - 1|`` of SISO discrete models against ``nominal``, at ``omega`` (rad/s)."""
    omega = np.asarray(omega, dtype=float)
    g0 = _frf(nominal, dt, omega)
    return np.max([np.abs(_frf(g, dt, omega) / g0 - 1.0) for g in others], axis=0)


def _frf(sys, dt, omega):
    return frequency_response(sys.A, sys.B, sys.C, sys.D, dt, omega)[:, 0, 0]


@dataclass(frozen=True)
class HinfDesign:
    """An H-infinity mixed-sensitivity design (:func:`hinf_design`).

    Attributes
    ----------
    controller : control.StateSpace
        Discrete, inputs ``("reference", "hub_angle")``, output the torque: ``u = K (r - theta)``.
    gamma : float
        The closed-loop H-infinity norm ``mixsyn`` reports for ``[W1 S; W2 K S; W3 T]``.
    design_controller : control.StateSpace
        ``K`` as ``mixsyn`` returned it (``w``-plane, before the integrator and reduction).
    plant_w : control.StateSpace
        The shaped ``w``-plane plant ``K`` was designed on.
    weights : tuple
        ``(W1, W2, W3)`` (``w``-plane transfer functions).
    nominal_scale : float
        The gain the nominal model was scaled by (see :func:`hinf_design`).
    full_order, order : int
        The controller's order before and after balanced truncation.
    nominal_stable : bool
        Whether ``mixsyn``'s own closed loop (in the ``w``-plane) is stable. On the identified
        arm models it is not (see :func:`hinf_design`, Notes): the design is not finished.
    """

    controller: object
    gamma: float
    design_controller: object
    plant_w: object
    weights: tuple
    nominal_scale: float
    full_order: int
    order: int
    nominal_stable: bool


def hinf_design(
    models: list,
    *,
    nominal: int | None = None,
    bandwidth_hz: float = 2.0,
    max_sensitivity: float = 2.0,
    max_controller_gain: float = 100.0,
    low_frequency_gain: float = 1e-3,
    integral_hz: float = 0.3,
    reduced_order: int | None = None,
    rigid_shift: float = 0.05,
):
    """H-infinity mixed sensitivity on the hub angle (``control.mixsyn``), on a set of identified models.

    The plant is torque -> hub angle of ``models[nominal]`` (default the middle one), mapped to
    the ``w``-plane (:func:`w_plane`) and its gain scaled so that its rigid-body compliance
    ``1 / J`` is the mean of the set's smallest and largest (the spread of ``1 / J``, the
    dominant low-frequency uncertainty, is then split evenly). Weights (``w``-plane, rad/s):
    ``W1 = (s / M_s + w_b) / (s + w_b A)`` on S (performance up to ``w_b``, peak ``M_s``),
    ``W2`` on ``K S`` (``1 / max_controller_gain``, rising tenfold from 30 Hz: roll-off),
    ``W3 = 0.5 (s / (0.5 w_b) + 1) / (s / w_200Hz + 1)`` on T. Integral action: the plant is
    shaped by ``W_i = (s + w_i) / (s + 1e-3 w_i)`` for the design, and the controller run is
    ``(s + w_i) / s`` times ``K``: an exact integrator, so a constant load torque leaves no
    hub error. Then the forward bilinear map at ``dt``, and balanced truncation
    (``control.balred``, slycot) to ``reduced_order`` states when given.

    Returns
    -------
    HinfDesign

    Notes
    -----
    Status: not finished. On the identified models ``mixsyn`` (slycot's hinfsyn) returns a
    controller whose own closed loop is unstable (``nominal_stable`` False: a pole at Re s =
    +0.22 rad/s), and on the FD arm the loop is unstable at 0, 10, 25 and 100 g (rho up to
    1.0027) with ``zeta_mode1`` 0.067 at 0 g falling to -0.002 at 100 g. The identified
    rigid-body pair just outside the unit circle and the weights' poles near s = 0 are the
    suspects; the measured multiplicative uncertainty of 0-100 g around the scaled nominal
    (:func:`multiplicative_uncertainty`) is about 0.5 at low frequency but 13-17 near the
    hub's antiresonance (about 1.8 Hz) and mode 1 (9-15 Hz), which no ``W3`` covers with a
    useful bandwidth: hub-angle feedback of this arm is robust by its collocated structure,
    which unstructured multiplicative uncertainty does not see.
    """
    import control

    if not isinstance(models, list | tuple) or len(models) < 1:
        raise ValueError(f"models must be a non-empty list of IdentifiedModels, got {models!r:.60}")
    for i, m in enumerate(models):
        check_instance(f"models[{i}]", m, IdentifiedModels)
    k = len(models) // 2 if nominal is None else nominal
    if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < len(models):
        raise ValueError(f"nominal must be an index in [0, {len(models) - 1}], got {nominal!r}")
    fb = check_finite_positive("bandwidth_hz", bandwidth_hz)
    ms = check_finite_positive("max_sensitivity", max_sensitivity)
    if ms <= 1:
        raise ValueError(f"max_sensitivity must exceed 1, got {ms!r}")
    kmax = check_finite_positive("max_controller_gain", max_controller_gain)
    a_low = check_finite_positive("low_frequency_gain", low_frequency_gain)
    fi = check_finite_positive("integral_hz", integral_hz)
    rigid_shift = check_finite_positive("rigid_shift", rigid_shift, allow_zero=True)
    ts = models[k].dt
    compliance = [1.0 / m.inertia for m in models]
    scale = models[k].inertia * 0.5 * (min(compliance) + max(compliance))
    s = control.tf("s")
    wb, wi = 2 * math.pi * fb, 2 * math.pi * fi
    shaping = (s + wi) / (s + 1e-3 * wi)
    gw = w_plane(models[k].hub_angle, ts)
    # the identified rigid pair sits just right of the imaginary axis (|z| = 1 + 2e-7), where
    # hinfsyn's Riccati solutions break down (its "optimal" loop is then unstable): the design
    # plant is shifted left by rigid_shift (rad/s), G(s + delta), which moves it off the axis
    # and changes the flexible modes' damping by delta / omega_n only
    gw = control.ss(np.asarray(gw.A) - rigid_shift * np.eye(gw.nstates), gw.B, gw.C, gw.D)
    plant = control.ss(gw * scale * control.ss(shaping))
    W1 = (s / ms + wb) / (s + wb * a_low)
    W2 = (1.0 / kmax) * (s / (2 * math.pi * 30) + 1) / (s / (2 * math.pi * 300) + 1)
    W3 = 0.5 * (s / (0.5 * wb) + 1) / (s / (2 * math.pi * 200) + 1)
    K, closed, info = control.mixsyn(plant, W1, W2, W3)
    nominal_stable = bool(np.all(closed.poles().real < 0))
    gamma = float(info[0])
    Kw = control.ss(control.ss((s + wi) / s) * K)
    full = Kw.nstates
    if reduced_order is not None:
        if (
            isinstance(reduced_order, bool)
            or not isinstance(reduced_order, int)
            or not 1 <= reduced_order < full
        ):
            raise ValueError(f"reduced_order must be an integer in [1, {full - 1}], got {reduced_order!r}")
        # balred splits off the unstable part (the integrator) and truncates the stable rest
        Kw = control.balred(Kw, reduced_order, method="truncate")
    Kd = control.sample_system(Kw, ts, method="tustin")
    A, B, C, D = (np.asarray(x, dtype=float) for x in (Kd.A, Kd.B, Kd.C, Kd.D))
    ctrl = control.ss(A, np.hstack([B, -B]), C, np.hstack([D, -D]), ts)
    return HinfDesign(ctrl, gamma, K, plant, (W1, W2, W3), scale, full, ctrl.nstates, nominal_stable)


def lqg_ltr_design(models: IdentifiedModels, q: float, **lqg):
    """The LQG of :func:`lqg_design` with loop-transfer recovery at the plant input.

    Loop-transfer recovery (Doyle and Stein): the Kalman filter assumes a fictitious white
    noise of variance ``q`` (N^2 m^2) on the plant's input matrix (``disturbance_std =
    sqrt(q)``); as ``q`` grows the loop broken at the torque tends to the LQR's own loop
    ``K (zI - A)^-1 B`` and its margins (in discrete time with a predictor-form filter the
    recovery is partial: a one-sample delay stays).

    Returns
    -------
    controller, anti_windup_gain, gains
        As :func:`lqg_design`; ``gains`` adds ``"margins"`` (the LQG loop's gain and phase margin
        on the identified model) and ``"lqr_margins"`` (the LQR's, the target).
    """
    check_instance("models", models, IdentifiedModels)
    q = check_finite_positive("q", q)
    if "disturbance_std" in lqg:
        raise ValueError("disturbance_std is set by q in lqg_ltr_design; give q, not disturbance_std")
    ctrl, aw, gains = lqg_design(models, disturbance_std=math.sqrt(q), **lqg)
    gains["margins"] = loop_margins(ctrl, ("reference", "hub_angle", "tip_deflection"), models)
    gains["lqr_margins"] = lqr_margins(models, gains["K"])
    return ctrl, aw, gains


def lqr_margins(models: IdentifiedModels, K, n_frequencies: int = 4000):
    """Gain (dB) and phase (deg) margins of the state-feedback loop ``K (zI - A_a)^-1 B_a`` of
    :func:`lqg_design`'s integral-augmented model (``K`` with ``k_i`` last)."""
    ts = models.dt
    A, B = np.asarray(models.plant.A), np.asarray(models.plant.B)
    n = A.shape[0]
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n], Aa[n, n] = A, 1.0
    Aa[n, :n] = ts * output_rows(models)["hub_angle"]
    Ba = np.vstack([B, [[0.0]]])
    omega = np.logspace(np.log10(2 * np.pi * 0.01), np.log10(np.pi / ts * 0.999), n_frequencies)
    loop = frequency_response(Aa, Ba, np.asarray(K, dtype=float)[None, :], np.zeros((1, 1)), ts, omega)[
        :, 0, 0
    ]
    return margins_of(loop)
