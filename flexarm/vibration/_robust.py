"""Fixed robust designs for 0-100 g: H-infinity mixed sensitivity, and LQG with loop-transfer recovery."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import arm_loop
from .._checks import as_signal, check_finite_positive, check_instance, check_int
from ._common import frequency_response, output_rows, unit_slew
from ._design import ControllerDesign, lqg_design
from ._loops import loop_margins, margins_of
from ._models import IdentifiedModels
from ._schedule import two_dof_design
from ._task import SlewTask, bang_bang_command, rigid_trajectory

__all__ = [
    "HinfDesign",
    "hinf_design",
    "lqg_ltr_design",
    "lqr_margins",
    "multiplicative_uncertainty",
    "w_plane",
]


def _nominal_index(models, nominal) -> int:
    """Check ``models`` (a non-empty list of :class:`IdentifiedModels`) and return the index
    of the nominal one: ``nominal``, or the middle model when it is None."""
    if not isinstance(models, list | tuple) or len(models) < 1:
        raise ValueError(f"models must be a non-empty list of IdentifiedModels, got {models!r:.60}")
    for i, m in enumerate(models):
        check_instance(f"models[{i}]", m, IdentifiedModels)
    k = len(models) // 2 if nominal is None else nominal
    if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < len(models):
        raise ValueError(f"nominal must be an index in [0, {len(models) - 1}], got {nominal!r}")
    return k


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
    ts = check_finite_positive("dt", dt)
    omega = as_signal("omega", omega, min_length=1)
    if isinstance(others, str | bytes) or not hasattr(others, "__iter__") or not list(others):
        raise ValueError(f"others must be a non-empty list of SISO models, got {others!r:.60}")
    g0 = _frf(nominal, ts, omega)
    return np.max([np.abs(_frf(g, ts, omega) / g0 - 1.0) for g in others], axis=0)


def _frf(sys, dt, omega):
    return frequency_response(sys.A, sys.B, sys.C, sys.D, dt, omega)[:, 0, 0]


@dataclass(frozen=True)
class HinfDesign:
    """An H-infinity design on the hub angle (:func:`hinf_design`).

    Attributes
    ----------
    controller : control.StateSpace
        Discrete, at the models' ``dt``, inputs ``("reference", "hub_angle")``, output the
        torque: ``u = K (r - theta)``, with an exact integrator.
    gamma : float
        The closed-loop H-infinity norm hinfsyn reports, from ``(r, d)`` to ``(W1 e, W2 u)``.
    design_controller : control.StateSpace
        ``K`` as hinfsyn returned it (``w``-plane, before the integrator and the reduction).
    plant_w : control.StateSpace
        The ``w``-plane nominal plant (torque -> hub angle) it was designed on.
    weights : tuple
        ``(W1, W2, w_d)``: the ``w``-plane weights on the error and the torque, and the
        input-disturbance gain.
    nominal_scale : float
        The gain the nominal model was scaled by (see :func:`hinf_design`).
    full_order, order : int
        The controller's order before and after balanced truncation.
    nominal_stable : bool
        Whether hinfsyn's own weighted closed loop is stable (``w``-plane).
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
    bandwidth_hz: float = 1.0,
    max_sensitivity: float = 2.0,
    max_controller_gain: float = 300.0,
    low_frequency_gain: float = 0.1,
    input_disturbance: float = 1.0,
    rolloff_hz: float = 100.0,
    reduced_order: int | None = None,
):
    """H-infinity mixed sensitivity on the hub angle (``control.hinfsyn``), on a set of identified models.

    The plant is torque -> hub angle of ``models[nominal]`` (default the middle one), its gain
    scaled so that its rigid-body compliance ``1 / J`` is the mean of the set's smallest and
    largest (the spread of ``1 / J``, the dominant low-frequency uncertainty, split evenly:
    +-48 % over 0-100 g), mapped to the ``w``-plane (:func:`w_plane`): designed there and mapped
    back by the same bilinear map at the models' ``dt``, the controller keeps its ``gamma``
    exactly (the identified models are discrete; no continuous approximation enters).

    The generalized plant is S/KS with an input disturbance (hinfsyn on ``P`` built with
    :func:`control.interconnect`): inputs the reference ``r`` and a torque disturbance ``d``
    (gain ``w_d``) at the plant input, outputs ``W1 e`` and ``W2 u``, ``e = r - theta``. The
    input disturbance keeps hinfsyn from cancelling the lightly damped modes with controller
    zeros (plain S/KS mixsyn does, which leaves them at the arm's own damping and breaks at
    every other payload), and covers the rank condition at the rigid-body pole pair on the
    imaginary axis. ``W1 = (s / M_s + w_b) / (s + a w_b)`` (performance to ``w_b``, peak
    ``M_s``, low-frequency gain ``1 / a``), ``W2 = (s / w_r + 1) / (max_controller_gain (s /
    (10 w_r) + 1))``. ``K`` holds ``W1``'s pole at ``-a w_b``; it is moved to ``s = 0`` (a rank
    one change of ``K``'s state matrix along that eigenvector): an exact integrator, so a
    constant load torque leaves no hub error. Balanced truncation (``control.balred``, slycot)
    to ``reduced_order`` when given, then the bilinear map at ``dt``.

    The spread of the set is not a weight: the multiplicative uncertainty of 0-100 g about the
    scaled nominal (:func:`multiplicative_uncertainty`) is about 0.5 at low frequency but up to
    117 at the 50 g hub's antiresonance (about 1.9 Hz) and 30-35 at 12-15 Hz (mode 1 of the
    lighter arms), which would ask ``|T| < 1 / 30`` at the modes; robust stability is checked on
    the FD arm at every payload instead (this default, on 50 g: stable at 25-75 g; notebook 10's,
    on 25 g with ``input_disturbance=3``: at 25-100 g; neither at 0 or 10 g).

    Returns
    -------
    HinfDesign
    """
    import control

    k = _nominal_index(models, nominal)
    fb = check_finite_positive("bandwidth_hz", bandwidth_hz)
    ms = check_finite_positive("max_sensitivity", max_sensitivity)
    if ms <= 1:
        raise ValueError(f"max_sensitivity must exceed 1, got {ms!r}")
    kmax = check_finite_positive("max_controller_gain", max_controller_gain)
    a_low = check_finite_positive("low_frequency_gain", low_frequency_gain)
    if a_low >= 1:
        raise ValueError(f"low_frequency_gain must be in (0, 1), got {a_low!r}")
    wd = check_finite_positive("input_disturbance", input_disturbance)
    fr = check_finite_positive("rolloff_hz", rolloff_hz)
    ts = models[k].dt
    compliance = [1.0 / m.inertia for m in models]
    scale = models[k].inertia * 0.5 * (min(compliance) + max(compliance))
    gw = w_plane(models[k].hub_angle, ts)
    gw = control.ss(gw.A, gw.B, np.asarray(gw.C) * scale, np.asarray(gw.D) * scale)
    s = control.tf("s")
    wb, wr = 2 * math.pi * fb, 2 * math.pi * fr
    W1 = (s / ms + wb) / (s + a_low * wb)
    W2 = (s / wr + 1) / (kmax * (s / (10 * wr) + 1))
    blocks = [
        control.ss(gw, inputs="ug", outputs="y", name="G"),
        control.ss(W1, inputs="e", outputs="z1", name="W1"),
        control.ss(W2, inputs="u", outputs="z2", name="W2"),
        control.ss([], [], [], [[wd]], inputs="d", outputs="dd", name="Wd"),
        control.summing_junction(inputs=["u", "dd"], output="ug", name="input"),
        control.summing_junction(inputs=["r", "-y"], output="e", name="error"),
    ]
    P = control.interconnect(blocks, inplist=["r", "d", "u"], outlist=["z1", "z2", "e"])
    K, closed, gamma, _ = control.hinfsyn(P, 1, 1)
    nominal_stable = bool(np.all(closed.poles().real < 0))
    A, B, C, D = (np.asarray(x, dtype=float) for x in (K.A, K.B, K.C, K.D))
    lam, vecs = np.linalg.eig(A)
    i = int(np.argmin(np.abs(lam + a_low * wb)))
    if abs(lam[i] + a_low * wb) > 1e-6 * a_low * wb:
        raise RuntimeError(
            f"hinfsyn's controller lost W1's pole at {-a_low * wb:.4g} rad/s (nearest {lam[i]:.4g})"
        )
    left = np.linalg.inv(vecs)[i]
    Ki = control.ss((A - lam[i] * np.outer(vecs[:, i], left)).real, B, C, D)
    full = Ki.nstates
    if reduced_order is not None:
        bad = isinstance(reduced_order, bool) or not isinstance(reduced_order, int)
        if bad or not 1 <= reduced_order < full:
            raise ValueError(f"reduced_order must be an integer in [1, {full - 1}], got {reduced_order!r}")
        # balred keeps the unstable part (the integrator at s = 0) and truncates the stable rest
        Ki = control.balred(Ki, reduced_order, method="truncate")
    Kd = control.sample_system(Ki, ts, method="tustin")
    A, B, C, D = (np.asarray(x, dtype=float) for x in (Kd.A, Kd.B, Kd.C, Kd.D))
    ctrl = control.ss(A, np.hstack([B, -B]), C, np.hstack([D, -D]), ts)
    return HinfDesign(ctrl, float(gamma), K, gw, (W1, W2, wd), scale, full, ctrl.nstates, nominal_stable)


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
    check_instance("models", models, IdentifiedModels)
    n_frequencies = check_int("n_frequencies", n_frequencies, low=10)
    K = as_signal("K", K)
    if len(K) != models.plant.nstates + 1:
        raise ValueError(f"K must hold {models.plant.nstates + 1} gains (the states, then k_i), got {len(K)}")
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


def robust_designs(
    models: list,
    task: SlewTask | None = None,
    *,
    settings: arm_loop.LoopSettings | None = None,
    nominal: int | None = None,
    q: float = 0.1,
    **hinf,
) -> dict:
    """The fixed robust designs for 0-100 g, as :class:`ControllerDesign` (like :func:`design_controllers`'s).

    Parameters
    ----------
    models : list of IdentifiedModels
        Identified at payloads spanning the range (e.g. a :class:`ScheduledFamily`'s models).
    task : SlewTask, optional
        The slew (default ``SlewTask()``).
    settings : LoopSettings, optional
        The loop (its ``dt`` must be the models').
    nominal : int, optional
        The index of the model both are designed on (default the middle one).
    q : float
        The LTR's fictitious input-noise variance (N^2 m^2), see :func:`lqg_ltr_design`.
    **hinf
        Passed to :func:`hinf_design`.

    Returns
    -------
    dict
        ``"hinf"``: the ZVD-shaped feed-forward of :func:`two_dof_design` on the nominal model,
        its hub angle prediction tracked by :func:`hinf_design`'s controller (inputs
        ``("reference", "hub_angle")``); ``"lqg_ltr"``: :func:`lqg_ltr_design` on the nominal
        model, tracking the rigid-body trajectory of the bang-bang by feedback alone, as
        ``"lqg"`` of :func:`design_controllers` does.
    """
    from dataclasses import replace

    k = _nominal_index(models, nominal)
    task = SlewTask() if task is None else check_instance("task", task, SlewTask)
    settings = arm_loop.LoopSettings() if settings is None else settings
    check_instance("settings", settings, arm_loop.LoopSettings)
    mid = models[k]
    ts = settings.dt
    if not math.isclose(ts, mid.dt, rel_tol=1e-9):
        raise ValueError(f"settings.dt must equal the models' {mid.dt!r} s, got {ts!r}")
    h = hinf_design(list(models), nominal=k, **hinf)
    base = two_dof_design(mid, task, settings=settings, name="hinf")
    grams = round(mid.payload * 1000)
    designs = {
        "hinf": replace(
            base,
            controller=h.controller,
            inputs=("reference", "hub_angle"),
            anti_windup_gain=arm_loop.tracking_gain(h.controller, 0.2),
            description=f"ZVD-shaped feed-forward (the {grams} g model) plus an H-infinity S/KS "
            "controller with input disturbance and integral action on the hub angle, tracking the "
            "model's hub prediction",
            parameters={
                "amplitude": base.parameters["amplitude"],
                "shaper_length": base.parameters.get("shaper_length", 0.0),
                "gamma": h.gamma,
                "order": h.order,
                "full_order": h.full_order,
                "nominal_scale": h.nominal_scale,
                "nominal_payload_g": grams,
            },
        )
    }
    unit_angle, _ = unit_slew(mid.hub_angle, ts)
    u_bb = bang_bang_command(task, task.angle / unit_angle, ts)
    theta_r = rigid_trajectory(u_bb, ts, mid.inertia)
    lqg, aw, gains = lqg_ltr_design(mid, q, noise=settings.noise)
    designs["lqg_ltr"] = ControllerDesign(
        "lqg_ltr",
        "feedback",
        lqg,
        ("reference", "hub_angle", "tip_deflection"),
        theta_r,
        np.zeros(len(u_bb)),
        task.start + task.duration,
        aw,
        f"the LQG with loop-transfer recovery (input noise q = {q:g} N^2 m^2) on the {grams} g model",
        {
            "q": q,
            "gain_margin_model_db": gains["margins"][0],
            "phase_margin_model_deg": gains["margins"][1],
            "lqr_phase_margin_deg": gains["lqr_margins"][1],
            "nominal_payload_g": grams,
        },
    )
    return designs
