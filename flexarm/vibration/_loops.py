"""Loops of a controller around the identified model or the FD arm: poles and margins."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .. import arm_loop
from .._checks import check_finite_system, check_instance, check_int, check_memory
from ..params import ArmParameters
from ._common import controller_parts, frequency_response, loop_matrix, output_rows
from ._models import IdentifiedModels

__all__ = [
    "STABILITY_MARGIN",
    "closed_loop_spectral_radius",
    "disturbance_attenuation",
    "disturbance_response",
    "floor_time",
    "integrator_time_constant",
    "loop_margins",
    "modal_damping",
    "weakest_stabilising_pd",
]

#: A loop is stable when its spectral radius is below ``1 - STABILITY_MARGIN``; a pole
#: between that and 1 is an integrator (time constant above ``Ts / STABILITY_MARGIN`` = 10 s
#: at 1 ms), reported as such, not counted as stable.
STABILITY_MARGIN = 1e-4

#: The disturbance inputs of the arm (:func:`flexarm.arm_loop.arm_state_space`'s inputs).
DISTURBANCES = ("torque", "tip_force")


def _arm(params, settings):
    """``A``, ``B`` (columns torque and tip force) and the sensor rows of the FD arm."""
    check_instance("params", params, ArmParameters)
    arm = arm_loop.arm_state_space(params, settings)
    return np.asarray(arm.A), np.asarray(arm.B), dict(zip(arm_loop.SENSORS, np.asarray(arm.C), strict=True))


def _arm_response(params, settings, omega):
    """The FD arm's frequency response ``(len(omega), sensors, loads)``, mode by mode.

    :func:`flexarm.arm_loop.arm_state_space` is block diagonal, a 2 x 2 block per mode, so
    ``(z I - A_j)^-1`` is written out: exact (the rigid body's defective block included) and
    a hundred times faster than a dense solve of the 42-state arm at every frequency.
    """
    A, B, rows = _arm(params, settings)
    C = np.array([rows[k] for k in arm_loop.SENSORS])
    z = np.exp(1j * np.asarray(omega, dtype=float) * settings.dt)[:, None]
    a, b = A[0::2, 0::2].diagonal(), A[0::2, 1::2].diagonal()
    c, d = A[1::2, 0::2].diagonal(), A[1::2, 1::2].diagonal()
    det = (z - a) * (z - d) - b * c  # (n_w, modes)
    b0, b1 = B[0::2], B[1::2]  # (modes, loads)
    x0 = ((z - d)[:, :, None] * b0 + b[None, :, None] * b1) / det[:, :, None]  # (n_w, modes, loads)
    x1 = (c[None, :, None] * b0 + (z - a)[:, :, None] * b1) / det[:, :, None]
    return np.einsum("sm,wml->wsl", C[:, 0::2], x0) + np.einsum("sm,wml->wsl", C[:, 1::2], x1)


def _controller_response(controller, inputs, ts, omega):
    """The controller's response from its sensor inputs to the torque: ``(len(omega), sensors)``
    and the sensors' indices in :data:`flexarm.arm_loop.SENSORS`."""
    Ac, Bc, Cc, Dc = controller_parts(controller, inputs, ts)
    cols = [i for i, name in enumerate(inputs) if name != "reference"]
    k = frequency_response(Ac, Bc[:, cols], Cc, Dc[:, cols], ts, omega)[:, 0, :]
    return k, [arm_loop.SENSORS.index(inputs[i]) for i in cols]


def _closed_loop(controller, inputs, params, settings):
    """The closed loop around the FD arm: ``(A_cl, B_cl, rows_cl, n_arm)``, ``B_cl`` with the
    arm's two load inputs (torque, tip force) and ``rows_cl`` the sensors on the loop's states.
    ``controller`` None: the arm alone."""
    A, B, rows = _arm(params, settings)
    n = A.shape[0]
    if controller is None:
        return A, B, rows, n
    ts = settings.dt
    Acl = loop_matrix(controller, inputs, ts, A, B[:, 0], rows)
    m = Acl.shape[0] - n
    Bcl = np.vstack([B, np.zeros((m, B.shape[1]))])
    rows_cl = {k: np.concatenate([v, np.zeros(m)]) for k, v in rows.items()}
    return Acl, Bcl, rows_cl, n


def floor_time(angle: float, inertia: float, torque_limit: float) -> float:
    """The minimum time of a rest-to-rest slew of a rigid ``inertia`` by ``angle`` at ``torque_limit``.

    Bang-bang at the limit, half accelerating and half braking: ``2 sqrt(angle J / tau_max)``
    (s). No controller of a flexible arm slews faster without exceeding the torque.

    >>> round(floor_time(0.5, 0.04925, 1.0), 4)
    0.3138
    """
    from .._checks import check_finite_positive

    angle = check_finite_positive("angle", angle)
    inertia = check_finite_positive("inertia", inertia)
    torque_limit = check_finite_positive("torque_limit", torque_limit)
    return 2.0 * math.sqrt(angle * inertia / torque_limit)


def integrator_time_constant(poles, dt: float) -> float:
    """The time constant (s) of the slowest pole with ``1 - STABILITY_MARGIN <= |p| < 1``, nan if none.

    ``-Ts / ln |p|``: such a pole is an integrator in all but name (a PID's integral with a
    tiny gain, a rigid body held by next to nothing), so it is reported, not called stable.
    """
    from .._checks import check_finite_positive

    dt = check_finite_positive("dt", dt)
    mag = np.abs(np.asarray(poles))
    near = mag[(mag >= 1.0 - STABILITY_MARGIN) & (mag < 1.0)]
    return float(-dt / np.log(near.max())) if near.size else math.nan


def modal_damping(controller, inputs, params: ArmParameters, settings=None, n_modes: int = 3):
    """The damping ratios of the FD arm's flexible modes ``1..n_modes`` in the closed loop.

    The linear loop of ``controller`` around :func:`flexarm.arm_loop.arm_state_space`
    (``controller`` None: the arm alone). Each closed-loop pole ``z`` maps to ``s = ln(z) /
    Ts``; mode ``j``'s pole is the one (upper half plane, within a factor 2 of the arm's own
    frequency) whose eigenvector holds the largest share of its energy in mode ``j``'s modal
    states (relative to its energy in all the arm's modal states: the controller's states
    have other units), so that an estimator's or filter's pole near the frequency is not taken
    for the arm's. Its damping ratio is ``-Re s / |s|``.

    Returns
    -------
    zeta : numpy.ndarray
        ``n_modes`` damping ratios (nan where no pole qualifies).
    spectral_radius : float
        The largest closed-loop pole modulus.
    poles : numpy.ndarray
        Every closed-loop pole.
    """
    check_instance("params", params, ArmParameters)
    settings = arm_loop.LoopSettings() if settings is None else settings
    check_instance("settings", settings, arm_loop.LoopSettings)
    n_modes = check_int("n_modes", n_modes, low=1)
    Acl, _, _, n = _closed_loop(controller, inputs, params, settings)
    ts = settings.dt
    poles, vecs = np.linalg.eig(Acl)
    # arm states are (eta_j, eta_j - eta_j-) mode by mode, mode 0 the rigid body
    energy = np.abs(vecs[:n]) ** 2
    share = (energy[0::2] + energy[1::2]) / np.maximum(energy.sum(axis=0), 1e-300)  # per arm mode
    from .. import fd

    f_arm = fd.natural_frequencies(params, settings.n_segments, n_modes)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(poles.astype(complex)) / ts
    f = np.abs(s) / (2 * np.pi)
    zeta = np.full(n_modes, math.nan)
    free = poles.imag > 0
    for j in range(n_modes):  # in order, each pole taken once
        ok = free & (f > f_arm[j] / 2) & (f < 2 * f_arm[j])
        if ok.any():
            k = np.flatnonzero(ok)[np.argmax(share[j + 1, ok])]
            zeta[j] = -s[k].real / abs(s[k])
            free[k] = False
    return zeta, float(np.max(np.abs(poles))), poles


def weakest_stabilising_pd(params: ArmParameters, settings=None):
    """The reference loop of the attenuations: the arm under only the weak hub PD that
    stabilises it in the identification experiment (:func:`flexarm.ident.pd_controller`,
    its rigid mode at 0.5 Hz, damping 0.7, on the arm's inertia). Returns ``(controller,
    inputs)``."""
    from .. import ident

    check_instance("params", params, ArmParameters)
    settings = arm_loop.LoopSettings() if settings is None else settings
    check_instance("settings", settings, arm_loop.LoopSettings)
    j = params.total_inertia
    wc = 2 * math.pi * ident.PD_BANDWIDTH_HZ
    pd = ident.pd_controller(settings.dt, j * wc * wc, 2 * ident.PD_DAMPING * j * wc)
    return pd, ("reference", "hub_angle")


def disturbance_response(
    controller,
    inputs,
    params: ArmParameters,
    omega,
    *,
    settings=None,
    disturbance: str = "torque",
    output: str = "tip_deflection",
) -> np.ndarray:
    """The closed-loop frequency response from a load on the arm to a sensor, at ``omega`` (rad/s).

    ``disturbance`` is ``"torque"`` (a hub load torque, which enters where the drive's torque
    does) or ``"tip_force"`` (N on the tip); the loop of ``controller`` (None: the arm alone)
    around :func:`flexarm.arm_loop.arm_state_space`, saturation aside. Complex, one value per
    frequency (m per N m or per N for the tip deflection).
    """
    check_instance("params", params, ArmParameters)
    settings = arm_loop.LoopSettings() if settings is None else settings
    check_instance("settings", settings, arm_loop.LoopSettings)
    if disturbance not in DISTURBANCES:
        raise ValueError(f"disturbance must be one of {DISTURBANCES}, got {disturbance!r}")
    if output not in arm_loop.SENSORS:
        raise ValueError(f"output must be one of {arm_loop.SENSORS}, got {output!r}")
    col = DISTURBANCES.index(disturbance)
    response = _loads_response(controller, inputs, params, settings, omega)
    return response[:, arm_loop.SENSORS.index(output), col]


def _loads_response(controller, inputs, params, settings, omega):
    """``(len(omega), sensors, loads)``: the closed loop from the loads to every sensor.

    With ``u = K y_s`` (the controller on its sensors) and ``y = P_u u + P_d d``: ``u = K
    P_s,d d / (1 - K P_s,u)``, so ``T = P_d + P_u K P_s,d / (1 - K P_s,u)``: the loop
    ``1 / (1 + L)`` of :func:`loop_margins`, on the arm's modal response.
    """
    P = _arm_response(params, settings, omega)
    if controller is None:
        return P
    k, idx = _controller_response(controller, inputs, settings.dt, omega)
    kp = np.einsum("ws,wsl->wl", k, P[:, idx, :])  # K P_s,(u, d)
    u = kp / (1.0 - kp[:, :1])  # torque per unit load (the torque column: 1 / (1 - K P_s,u) - 1)
    return P + P[:, :, :1] * u[:, None, :]


def disturbance_attenuation(
    controller, inputs, params: ArmParameters, settings=None, n_modes: int = 3, n_frequencies: int = 400
):
    """Attenuation (dB) of the disturbance responses at the arm's modes ``1..n_modes``.

    For both loads (hub torque and tip force) to the tip deflection: the peak of ``|T(j
    omega)|`` on ``n_frequencies`` points within ``[0.6, 1.4]`` times each FD mode's frequency
    (the closed loop may move the peak), closed loop with ``controller`` against the arm
    under the weakest stabilising hub PD (:func:`weakest_stabilising_pd`): the same
    excitation for every design, at every payload. The smaller of the two loads'
    attenuations is returned per mode: positive is less vibration.

    Returns
    -------
    numpy.ndarray
        ``n_modes`` attenuations (dB).
    """
    check_instance("params", params, ArmParameters)
    settings = arm_loop.LoopSettings() if settings is None else settings
    check_instance("settings", settings, arm_loop.LoopSettings)
    n_modes = check_int("n_modes", n_modes, low=1)
    n = check_int("n_frequencies", n_frequencies, low=10)
    ref = _reference_peaks(params, settings, n_modes, n)
    return 20 * np.log10(np.min(ref / _mode_peaks(controller, inputs, params, settings, n_modes, n), axis=1))


def _mode_peaks(controller, inputs, params, settings, n_modes, n):
    """``(n_modes, 2)``: the peak |tip deflection / load| near each mode, per load."""
    from .. import fd

    f_arm = fd.natural_frequencies(params, settings.n_segments, n_modes)
    nyq = 0.49 / settings.dt
    omega = 2 * math.pi * np.concatenate([np.linspace(0.6 * f, min(1.4 * f, nyq), n) for f in f_arm])
    response = _loads_response(controller, inputs, params, settings, omega)
    g = np.abs(response[:, arm_loop.SENSORS.index("tip_deflection")])
    return g.reshape(n_modes, n, 2).max(axis=1)


@lru_cache(maxsize=32)
def _reference_peaks(params, settings, n_modes, n):
    ref, ref_inputs = weakest_stabilising_pd(params, settings)
    return _mode_peaks(ref, ref_inputs, params, settings, n_modes, n)


def closed_loop_spectral_radius(controller, inputs, *, params=None, models=None, settings=None) -> float:
    """The largest closed-loop pole modulus of a controller around the arm or a model.

    Parameters
    ----------
    controller : DiscretePID or control.StateSpace
        As for :func:`flexarm.arm_loop.simulate`.
    inputs : tuple of str
        Its inputs.
    params : ArmParameters, optional
        Close the loop around the FD arm (:func:`flexarm.arm_loop.arm_state_space`)...
    models : IdentifiedModels, optional
        ... or around the identified model (inputs from hub_angle, tip_deflection and
        tip_displacement). Exactly one of the two.
    settings : LoopSettings, optional
        The loop (sample time); default ``LoopSettings()``.

    Returns
    -------
    float
        Below 1: the linear loop (saturation aside) is stable.
    """
    settings = arm_loop.LoopSettings() if settings is None else settings
    check_instance("settings", settings, arm_loop.LoopSettings)
    ts = settings.dt
    if (params is None) == (models is None):
        raise ValueError("give exactly one of params (the FD arm) and models (the identified model)")
    if params is not None:
        arm = arm_loop.arm_state_space(params, settings)
        A, B = np.asarray(arm.A), np.asarray(arm.B)[:, 0]
        rows = dict(zip(arm_loop.SENSORS, np.asarray(arm.C), strict=True))
    else:
        check_instance("models", models, IdentifiedModels)
        check_finite_system("models.plant", models.plant)
        A, B = np.asarray(models.plant.A), np.asarray(models.plant.B)[:, 0]
        rows = _model_rows(models, inputs)
    return float(np.max(np.abs(np.linalg.eigvals(loop_matrix(controller, inputs, ts, A, B, rows)))))


def _model_rows(models, inputs):
    """The identified model's output rows, once ``inputs`` are known to be among them."""
    rows = output_rows(models)
    missing = [n for n in inputs if n != "reference" and n not in rows]
    if missing:
        raise ValueError(f"inputs must be sensors of the identified model {tuple(rows)}, got {missing!r}")
    return rows


def loop_margins(
    controller,
    inputs,
    models: IdentifiedModels | None = None,
    *,
    params: ArmParameters | None = None,
    settings=None,
    n_frequencies: int = 4000,
) -> tuple[float, float]:
    """Gain margin (dB) and phase margin (deg) of a loop on the identified model or the FD arm.

    ``models``: the identified model; ``params``: the FD arm of
    :func:`flexarm.arm_loop.arm_state_space` at that payload (exactly one of the two). The
    loop is broken at the torque: ``L(z) = -K_y(z) P(z)``, with ``P`` the plant
    model from the torque to the controller's sensor inputs and ``K_y`` the controller from
    them to the torque (the reference aside), so that the loop is ``1 / (1 + L)``. The
    margins are read from its frequency response on ``n_frequencies`` log-spaced points from
    0.01 Hz to the Nyquist frequency (the crossings interpolated linearly between points, as
    :func:`control.stability_margins` reads them, which the tests check; that function
    evaluates an FRD through splines and takes a second per loop here):
    the gain margin is the smallest factor *above* 1 by which the gain can grow (a loop
    around the rigid-body double integrator is conditionally stable: its phase starts at
    -180 deg, where the gain could also fall), the phase margin the smallest angle between
    ``L`` and -1 over the gain crossovers (wrapped, so never negative); ``inf`` when there is
    none. Whether the loop is stable is not read from these: the identified model has a
    rigid-body pole pair on the unit circle, and the closed-loop poles decide
    (:func:`closed_loop_spectral_radius`).
    """
    if (params is None) == (models is None):
        raise ValueError("give exactly one of models (the identified model) and params (the FD arm)")
    n = check_int("n_frequencies", n_frequencies, low=10)
    check_memory("n_frequencies", n, 64.0 * n, "the frequency response")
    sensors = [name for name in inputs if name != "reference"]
    if models is not None:
        check_instance("models", models, IdentifiedModels)
        check_finite_system("models.plant", models.plant)
        ts = models.dt
        rows = _model_rows(models, inputs)
        omega = np.logspace(np.log10(2 * np.pi * 0.01), np.log10(np.pi / ts * 0.999), n)
        A, B = np.asarray(models.plant.A), np.asarray(models.plant.B)[:, 0]
        Cy = np.array([rows[name] for name in sensors])
        p = frequency_response(A, B, Cy, np.zeros((len(sensors), 1)), ts, omega)[:, :, 0]  # (n, sensors)
    else:
        settings = arm_loop.LoopSettings() if settings is None else settings
        check_instance("settings", settings, arm_loop.LoopSettings)
        check_instance("params", params, ArmParameters)
        ts = settings.dt
        omega = np.logspace(np.log10(2 * np.pi * 0.01), np.log10(np.pi / ts * 0.999), n)
        p = _arm_response(params, settings, omega)[:, [arm_loop.SENSORS.index(k) for k in sensors], 0]
    kc, _ = _controller_response(controller, inputs, ts, omega)
    loop = -np.sum(kc * p, axis=1)
    gms, pms = _crossings(loop)
    up = gms[gms > 1.0]
    gm_db = 20 * math.log10(up.min()) if up.size else math.inf
    pms = np.abs(np.mod(pms + 180.0, 360.0) - 180.0)  # the angle from -1, wrapped
    pm = float(np.min(pms)) if pms.size else math.inf
    return float(gm_db), pm


def _crossings(loop):
    """Gain margins ``1 / |L|`` where ``L`` crosses the negative real axis, and phase margins
    ``180 + arg L`` (deg) where ``|L|`` crosses 1, each interpolated linearly between points."""
    re, im, mag = loop.real, loop.imag, np.abs(loop)
    k = np.flatnonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (np.sign(im[:-1]) != 0))
    a = im[k] / (im[k] - im[k + 1])
    x = re[k] + a * (re[k + 1] - re[k])
    gms = -1.0 / x[x < 0]
    k = np.flatnonzero(np.sign(mag[:-1] - 1) != np.sign(mag[1:] - 1))
    a = (1 - mag[k]) / (mag[k + 1] - mag[k])
    ph = np.angle(loop[k]) + a * np.angle(loop[k + 1] / loop[k])
    return gms, np.degrees(ph) + 180.0
