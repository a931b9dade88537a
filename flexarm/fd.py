"""Finite-difference simulation of the pinned-free flexible arm on a rigid hub (Eq. 2)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import linalg, signal

from ._checks import (
    as_signal,
    check_bool,
    check_finite_positive,
    check_instance,
    check_int,
    check_memory,
    read_only,
)
from .params import ArmParameters

__all__ = [
    "FDResult",
    "FDSystem",
    "arm_plant",
    "assemble",
    "check_time_step",
    "clear_caches",
    "max_stable_fd_step",
    "modal_maps",
    "natural_frequencies",
    "simulate",
    "simulate_stepwise",
]


@dataclass(frozen=True)
class FDSystem:
    """The spatially discretised arm, ``M q'' + K q = B tau`` (what :func:`assemble` returns).

    ``q = [theta, w_1, ..., w_n]``: the hub angle (rad) and the total displacement (m) of the
    nodes ``x_i = i*dx`` (``w_0 = 0``: the beam is pinned at the hub). Arrays are read-only.

    Attributes
    ----------
    params : ArmParameters
        The arm.
    n_segments : int
        ``n``, the number of segments of length ``dx = L / n``.
    mass : numpy.ndarray
        The diagonal of ``M``, ``[I_h, rho dx, ..., rho dx, rho dx / 2 + M_p]`` (kg m^2 for the
        hub, kg for the nodes), shape ``(n + 1,)``.
    stiffness : numpy.ndarray
        ``K``, symmetric positive semi-definite, shape ``(n + 1, n + 1)``.
    eigenvalues : numpy.ndarray
        ``omega_j^2`` of ``M^-1 K`` (rad^2/s^2), ascending; the first, the rigid-body mode,
        is exactly 0.
    modes : numpy.ndarray
        Orthonormal eigenvectors of ``M^(-1/2) K M^(-1/2)``, one a column in the order of
        ``eigenvalues``; mode ``j`` in ``q`` coordinates is ``modes[:, j] / sqrt(mass)``
        (``M``-orthonormal).
    """

    params: ArmParameters
    n_segments: int
    mass: np.ndarray
    stiffness: np.ndarray
    eigenvalues: np.ndarray
    modes: np.ndarray

    @property
    def dx(self) -> float:
        """Segment length (m)."""
        return self.params.length / self.n_segments

    @property
    def x(self) -> np.ndarray:
        """Node positions 0, dx, ..., L (m)."""
        return np.linspace(0.0, self.params.length, self.n_segments + 1)

    @property
    def torque_participation(self) -> np.ndarray:
        """``f_j``: how the hub torque drives each mode, ``eta_j'' + omega_j^2 eta_j = f_j tau``."""
        return self.modes[0, :] / np.sqrt(self.mass[0])

    @property
    def modal_damping(self) -> np.ndarray:
        """``2 zeta omega_j`` of each mode (1/s): ``eta_j'' + 2 zeta omega_j eta_j' + omega_j^2 eta_j
        = f_j tau``, with ``zeta = params.damping_ratio``; 0 for the rigid-body mode."""
        return 2.0 * self.params.damping_ratio * np.sqrt(self.eigenvalues)

    def output_gains(self, rows) -> np.ndarray:
        """``G`` with ``q[rows] = G @ eta``: the coordinates ``rows`` of q from the modal ones."""
        rows = np.atleast_1d(rows)
        return self.modes[rows, :] / np.sqrt(self.mass[rows])[:, None]


@dataclass(frozen=True)
class FDResult:
    """Result of :func:`simulate` and :func:`simulate_stepwise`. Arrays are sampled at ``t``.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times ``k h``, ``h = fd_step`` (s).
    torque : numpy.ndarray
        ``tau``, the hub torque applied over ``[t_k, t_k+1)`` (N m).
    hub_angle : numpy.ndarray
        ``theta(t)``, the slope ``dw/dx`` at the hub (rad).
    tip_displacement : numpy.ndarray
        ``w(L, t) = L theta + deflection``, the end-point displacement of Eq. (1) (m).
    tip_deflection : numpy.ndarray
        The elastic deflection of the tip, ``w(L, t) - L theta(t)`` (m).
    x : numpy.ndarray
        Node positions ``0, dx, ..., L`` (m).
    field : numpy.ndarray or None
        ``w(x_i, t_k)``, shape ``(len(t), n + 1)`` (m), with ``return_field=True``; else None.
    fd_step : float
        The solver's time step ``h`` (s).
    params : ArmParameters
        The arm simulated.
    n_segments : int
        Number of finite-difference segments.
    friction_torque : numpy.ndarray or None
        With a nonlinear drive (``not params.is_linear``): the hub friction torque held over
        ``[t_k, t_k+1)`` (N m); else None.
    motor_angle : numpy.ndarray or None
        With a gearbox (``params.motor_inertia > 0``): the motor angle on the hub side (rad);
        else None.
    """

    t: np.ndarray
    torque: np.ndarray
    hub_angle: np.ndarray
    tip_displacement: np.ndarray
    tip_deflection: np.ndarray
    x: np.ndarray
    field: np.ndarray | None
    fd_step: float
    params: ArmParameters
    n_segments: int
    friction_torque: np.ndarray | None = None
    motor_angle: np.ndarray | None = None


def _curvature_operator(n: int, dx: float) -> np.ndarray:
    """G with rows g_i: kappa_i = g_i . q, the curvature at nodes 0..n-1 (kappa_n = 0).

    The hub ghost node w_-1 = w_1 - 2 dx theta (central-difference slope = hub angle) gives
    kappa_0 = 2 (w_1 - dx theta) / dx^2; the tip ghost w_n+1 = 2 w_n - w_n-1 makes the bending
    moment at the free end exactly zero.
    """
    G = np.zeros((n, n + 1))
    G[0, 0] = -2.0 / dx
    G[0, 1] = 2.0 / dx**2
    for i in range(1, n):
        if i - 1 >= 1:
            G[i, i - 1] = 1.0 / dx**2
        G[i, i] = -2.0 / dx**2
        G[i, i + 1] = 1.0 / dx**2
    return G


def assemble(params: ArmParameters = ArmParameters(), n_segments: int = 20) -> FDSystem:
    """Assemble the finite-difference model of Eq. (2) with ``n_segments`` segments.

    Parameters
    ----------
    params : ArmParameters
        The arm.
    n_segments : int
        Number of segments, at least 4 (the 5-point stencil needs two neighbours a side).

    Returns
    -------
    FDSystem

    Notes
    -----
    The scheme is derived from discrete energies, which makes it central differences
    everywhere and keeps ``K`` symmetric:

    * potential ``V = EI/2 * dx * sum_i c_i kappa_i^2`` (trapezoidal weights, ``c_0 = 1/2``),
      with the curvatures of :func:`_curvature_operator`;
    * kinetic ``T = I_h theta'^2 / 2 + sum_i m_i w_i'^2 / 2`` with ``m_i = rho dx`` inside and
      ``rho dx / 2 + M_p`` at the tip.

    Lagrange's equations then give, exactly, the 5-point stencil at interior nodes,
    ``rho w_i'' = -EI (w_i-2 - 4 w_i-1 + 6 w_i - 4 w_i+1 + w_i+2) / dx^4``; the hub condition
    ``I_h theta'' - EI w''(0) = tau``; and at the tip ``(M_p + rho dx/2) w_n'' = EI w'''(L)``
    with ``w''(L) = 0`` (the half segment's inertia vanishes as dx -> 0). The torque enters
    through the hub condition only: the ``tau(t)`` on the right of the paper's beam equation
    is dimensionally a load per unit length and is not physical there.
    """
    check_instance("params", params, ArmParameters)
    n = check_int("n_segments", n_segments, low=4)
    # the stiffness, its eigenvectors, the curvature operator and eigh's workspace
    check_memory("n_segments", n, 6 * 8.0 * (n + 1) ** 2, "the FD model's matrices")
    return _assemble_cached(params, n)


@lru_cache(maxsize=64)
def _assemble_cached(params: ArmParameters, n: int) -> FDSystem:
    dx = params.length / n
    rho, ei = params.mass_per_length, params.flexural_rigidity
    G = _curvature_operator(n, dx)
    c = np.ones(n)
    c[0] = 0.5
    K = ei * dx * (G.T * c) @ G
    K = 0.5 * (K + K.T)
    m = np.full(n + 1, rho * dx)
    m[0] = params.hub_inertia
    m[-1] = rho * dx / 2 + params.payload
    s = np.sqrt(m)
    lam, V = linalg.eigh(K / np.outer(s, s))
    # The rigid-body rotation theta = 1, w_i = x_i is an exact null vector of K: put it in
    # exactly, so that the drift of the hub angle is not polluted by rounding in eigh.
    rigid = s * np.concatenate([[1.0], dx * np.arange(1, n + 1)])
    rigid /= np.linalg.norm(rigid)
    V[:, 0] = rigid
    V[:, 1:] -= np.outer(rigid, rigid @ V[:, 1:])
    V[:, 1:] /= np.linalg.norm(V[:, 1:], axis=0)
    lam[0] = 0.0
    read_only(m, K, lam, V)
    return FDSystem(params, n, m, K, lam, V)


def clear_caches() -> None:
    """Forget the assembled systems :func:`assemble` keeps (the next call assembles anew)."""
    _assemble_cached.cache_clear()


def max_stable_fd_step(params: ArmParameters = ArmParameters(), n_segments: int = 20) -> float:
    """The largest stable time step ``h`` (``fd_step``) of the explicit central-difference scheme (s).

    Leapfrog on ``M q'' + K q = B tau`` is stable for ``h < 2 / omega_max``, where
    ``omega_max^2`` is the largest eigenvalue of ``M^-1 K``. Inside the beam this is the
    classical ``h < dx^2 / 2 * sqrt(rho / EI)``; a light hub or tip can lower it.
    """
    sys_ = assemble(params, n_segments)
    return 2.0 / np.sqrt(sys_.eigenvalues[-1])


def natural_frequencies(
    params: ArmParameters = ArmParameters(),
    n_segments: int = 20,
    n_modes: int = 3,
    fd_step: float | None = None,
) -> np.ndarray:
    """Resonance frequencies (Hz) of the finite-difference model, rigid mode excluded.

    With ``fd_step`` the time discretisation is included: leapfrog turns ``omega`` into
    ``2/h * arcsin(omega h / 2)``. Compare with :func:`flexarm.modes.natural_frequencies`.
    """
    sys_ = assemble(params, n_segments)
    k = check_int("n_modes", n_modes, low=1, high=n_segments)
    omega = np.sqrt(sys_.eigenvalues[1 : k + 1])
    if fd_step is not None:
        h = check_time_step(fd_step, params, n_segments)
        omega = 2.0 / h * np.arcsin(omega * h / 2.0)
    return omega / (2 * np.pi)


def modal_maps(
    params: ArmParameters, n_segments: int, fd_step: float, m: int
) -> tuple[np.ndarray, np.ndarray]:
    """The exact maps of every mode over ``m`` leapfrog steps of ``h = fd_step`` with the loads held.

    Parameters
    ----------
    params : ArmParameters
        The arm (its modal damping included).
    n_segments : int
        FD segments.
    fd_step : float
        The FD step ``h`` (s), below :func:`max_stable_fd_step`.
    m : int
        Steps the loads are held over (>= 1).

    Raises
    ------
    ValueError
        For ``m < 1`` or an ``fd_step`` the FD scheme does not allow (see :func:`check_time_step`).

    Returns
    -------
    power, gain : numpy.ndarray
        ``power[j]`` (2 x 2) is the step matrix of mode ``j`` to the ``m``-th power on the state
        ``(eta^k, d^k = eta^k - eta^k-1)``; ``gain[j][:, 0]`` and ``gain[j][:, 1]`` the state
        change per unit hub torque (N m) and per unit tip force (N) held over the ``m`` steps.
        Read-only.

    Notes
    -----
    The leapfrog ``(1 + c) eta+ = (2 - h^2 lam) eta - (1 - c) eta- + h^2 (f tau + p F)`` of
    :func:`simulate`, run on ``(eta, d)``, which keeps the slow modes well conditioned (on
    ``(eta, eta-)`` the rigid mode's m-step map is ``[[m+1, -m], [m, 1-m]]`` and cancels
    digits every sample): with ``alpha = h^2 lam g``, ``beta = 2 c g``, ``g = 1 / (1 + c)``,
    ``eta+ = (1 - alpha) eta + (1 - beta) d + b u`` and ``d+ = -alpha eta + (1 - beta) d + b u``;
    the rigid mode (``alpha = beta = 0``) sums exactly.
    """
    sys_ = assemble(params, n_segments)
    m = check_int("m", m, low=1)
    h = check_time_step(fd_step, params, n_segments)
    n = sys_.n_segments
    lam = sys_.eigenvalues
    c = 0.5 * h * sys_.modal_damping  # zeta omega_j h
    g = 1.0 / (1.0 + c)
    f = sys_.torque_participation
    p = sys_.modes[n, :] / np.sqrt(sys_.mass[n])  # the tip node's row, as f is the hub's
    b = h * h * g[:, None] * np.stack([f, p], axis=1)  # (n_modes, 2 inputs)
    alpha, beta = h * h * lam * g, 2.0 * c * g
    step = np.zeros((len(lam), 2, 2))
    step[:, 0, 0], step[:, 0, 1] = 1.0 - alpha, 1.0 - beta
    step[:, 1, 0], step[:, 1, 1] = -alpha, 1.0 - beta
    power = np.broadcast_to(np.eye(2), step.shape).copy()
    gain = np.zeros((len(lam), 2, 2))
    for _ in range(m):  # power = step^m, gain = sum_i step^i [b, b]
        gain = np.einsum("jab,jbi->jai", step, gain)
        gain += b[:, None, :]
        power = np.einsum("jab,jbc->jac", step, power)
    read_only(power, gain)
    return power, gain


def check_time_step(
    fd_step, params: ArmParameters = ArmParameters(), n_segments: int = 20, *, name: str = "fd_step"
) -> float:
    """Return ``fd_step`` (s) if positive and below :func:`max_stable_fd_step`, else ``ValueError``.

    At the limit itself the scheme is only marginally stable (a double root at -1), so it is
    refused too; the message quotes the limit. ``name`` is the argument the message names: a
    caller whose own argument is the solver's step (a record sampled at it) passes its name.
    """
    h = check_finite_positive(name, fd_step)
    limit = max_stable_fd_step(params, n_segments)
    if h >= limit:
        raise ValueError(
            f"{name} must be below the stability limit {limit:.6g} s of the explicit scheme "
            f"with n_segments={n_segments} (2/omega_max), got {h!r}"
        )
    return h


def _check_linear(params, where):
    if isinstance(params, ArmParameters) and not params.is_linear:
        raise ValueError(
            f"params must describe the linear arm for {where} (every drive field 0: friction, "
            "motor_inertia, backlash, gear_stiffness, amplifier_dead_zone); got a nonlinear drive, "
            "which fd.simulate and arm_loop.simulate run"
        )


def _checked(torque, fd_step, params, n_segments):
    sys_ = assemble(params, n_segments)
    tau = as_signal("torque", torque)
    h = check_time_step(fd_step, params, n_segments)
    return sys_, tau, h


def _result(sys_, tau, h, q_hub, q_tip, field) -> FDResult:
    L = sys_.params.length
    return FDResult(
        t=np.arange(len(tau)) * h,
        torque=tau,
        hub_angle=q_hub,
        tip_displacement=q_tip,
        tip_deflection=q_tip - L * q_hub,
        x=sys_.x,
        field=field,
        fd_step=h,
        params=sys_.params,
        n_segments=sys_.n_segments,
    )


def simulate(
    torque,
    fd_step: float,
    params: ArmParameters = ArmParameters(),
    n_segments: int = 20,
    return_field: bool = False,
) -> FDResult:
    """Simulate the arm from rest under a hub torque, by explicit central differences.

    Parameters
    ----------
    torque : array_like
        Hub torque samples ``tau_k`` (N m); ``tau_k`` acts over ``[k h, (k+1) h)``.
    fd_step : float
        The solver's time step ``h`` (s), positive and below :func:`max_stable_fd_step`.
    params : ArmParameters
        The arm.
    n_segments : int
        Number of finite-difference segments (at least 4).
    return_field : bool
        Also return the displacement ``w(x_i, t_k)`` of every node (memory ``8 N (n+1)`` bytes).

    Returns
    -------
    FDResult

    Raises
    ------
    ValueError
        On non-finite torque samples, non-positive ``fd_step``, ``fd_step`` at or above the
        stability limit (quoted in the message), or ``n_segments < 4``.

    Notes
    -----
    The time step is ``q^{k+1} = 2 q^k - q^{k-1} + h^2 M^-1 (B tau_k - K q^k)`` from
    ``q^0 = q^-1 = 0`` (at rest for ``t <= 0``): the recursion of :func:`simulate_stepwise`.
    Because it is linear and time-invariant it decouples exactly in the eigenvectors of
    ``M^-1 K``, into one second-order recursion per mode,
    ``eta^{k+1} = (2 - h^2 omega_j^2) eta^k - eta^{k-1} + h^2 f_j tau_k``, each run by
    :func:`scipy.signal.lfilter`. The two agree to rounding error (see the tests). With the
    default ``params.damping_ratio = 0`` the arm is undamped, as Eq. (2) is.

    With a nonlinear drive (hub friction, gearbox backlash, amplifier dead zone; see
    :mod:`flexarm.drive`) the modes no longer decouple: the arm is stepped one leapfrog step
    at a time by the drive's kernel, ``torque`` is then the command to the
    amplifier, and the result carries the friction torque (and the motor angle). With every
    drive field 0 (the default) the linear arithmetic above runs unchanged.

    With ``zeta = params.damping_ratio > 0`` every flexible mode gets the modal damping
    ``2 zeta omega_j eta_j'``, discretised by the central difference
    ``(eta^{k+1} - eta^{k-1}) / (2 h)`` that keeps the scheme explicit in modal coordinates:
    ``(1 + c_j) eta^{k+1} = (2 - h^2 omega_j^2) eta^k - (1 - c_j) eta^{k-1} + h^2 f_j tau_k``
    with ``c_j = zeta omega_j h``. The stability limit stays :func:`max_stable_fd_step`; mode ``j``
    decays per step by ``sqrt((1 - c_j) / (1 + c_j))``, a rate ``atanh(c_j) / h = zeta omega_j
    (1 + c_j^2 / 3 + ...)``. The rigid-body mode (``omega_0 = 0``) stays undamped.

    Examples
    --------
    A rest-to-rest bang-bang torque of 0.3 N m, switching at 0.3 s. A rigid arm of inertia
    ``J = I_h + rho L^3 / 3`` would end at rest at ``tau / J * (0.3 s)^2``:

    >>> from flexarm import ArmParameters, fd, signals
    >>> round(0.3 / ArmParameters().total_inertia * 0.3**2, 3)
    0.549

    The flexible arm's hub angle swings about that angle once the torque is off, since the
    undamped vibration stays:

    >>> t = signals.time_vector(25_000, 4e-5)
    >>> r = fd.simulate(signals.bang_bang(t, 0.3, 0.0, 0.3, 0.6), 4e-5)
    >>> after = r.hub_angle[t >= 0.6]
    >>> round(float(after.min()), 3), round(float(after.max()), 3), round(float(r.hub_angle[-1]), 3)
    (0.484, 0.614, 0.532)
    """
    return_field = check_bool("return_field", return_field)
    sys_, tau, h = _checked(torque, fd_step, params, n_segments)
    n = sys_.n_segments
    # modal states, the output rows and (with the field) its copy: 8 bytes per sample
    need = 8.0 * len(tau) * ((n + 1) * (3 if return_field else 1) + 8)
    if return_field:
        check_memory("n_segments", n, need, f"the field of {len(tau)} samples (return_field=True)")
    check_memory("len(torque)", len(tau), need, f"the simulation with n_segments={n}")
    if not sys_.params.is_linear:
        return _simulate_drive(sys_, tau, h, return_field)
    force = sys_.torque_participation
    rows = [0, n] if not return_field else list(range(n + 1))
    out_gain = sys_.output_gains(rows)  # q_rows = out_gain @ eta
    eta = np.empty((len(sys_.eigenvalues), len(tau)))
    if sys_.params.damping_ratio > 0:
        c = 0.5 * h * sys_.modal_damping  # zeta omega_j h
        for j, lam in enumerate(sys_.eigenvalues):
            g = 1.0 / (1.0 + c[j])
            eta[j] = signal.lfilter(
                [0.0, h * h * force[j] * g], [1.0, -(2.0 - h * h * lam) * g, (1.0 - c[j]) * g], tau
            )
    else:  # the paper's undamped arm: exactly the arithmetic of notebooks 01-08
        for j, lam in enumerate(sys_.eigenvalues):
            eta[j] = signal.lfilter([0.0, h * h * force[j]], [1.0, -(2.0 - h * h * lam), 1.0], tau)
    q = out_gain @ eta
    if return_field:
        field = np.concatenate([np.zeros((len(tau), 1)), q[1:].T], axis=1)
        return _result(sys_, tau, h, q[0], q[n], field)
    return _result(sys_, tau, h, q[0], q[1], None)


def _simulate_drive(sys_, tau, h, return_field) -> FDResult:
    """:func:`simulate` with the drive's nonlinearities, one drive sub-step a leapfrog step."""
    from . import _drive_kernel as drive

    params, n = sys_.params, sys_.n_segments
    power, gain = modal_maps(params, n, h, 1)
    rows = [0, n] if not return_field else list(range(n + 1))
    out_gain = np.ascontiguousarray(sys_.output_gains(rows))
    hub = np.ascontiguousarray(out_gain[0])
    out = np.empty((len(tau), len(rows)))
    friction = np.empty(len(tau))
    motor = np.empty(len(tau))
    drive.run_open_loop(power, gain, hub, out_gain, tau, drive.law_array(params), h, out, friction, motor)
    field = None
    if return_field:
        field = np.concatenate([np.zeros((len(tau), 1)), out[:, 1:]], axis=1)
    res = _result(sys_, tau, h, np.ascontiguousarray(out[:, 0]), np.ascontiguousarray(out[:, -1]), field)
    motor_angle = motor if params.motor_inertia > 0 else None
    return dataclasses.replace(res, friction_torque=friction, motor_angle=motor_angle)


def simulate_stepwise(
    torque,
    fd_step: float,
    params: ArmParameters = ArmParameters(),
    n_segments: int = 20,
) -> FDResult:
    """The reference implementation of :func:`simulate`: the plain per-step loop.

    Same scheme, same arguments and result, one numpy step per sample; kept as the
    independent check of the modal path and as the reference of ``benchmarks/bench_fd.py``.
    The linear arm only: a nonlinear drive is refused (``ValueError``).
    """
    _check_linear(params, "simulate_stepwise")
    sys_, tau, h = _checked(torque, fd_step, params, n_segments)
    minv_k = sys_.stiffness / sys_.mass[:, None]
    b = np.zeros(len(sys_.mass))
    b[0] = 1.0 / sys_.mass[0]
    q_prev = np.zeros_like(b)
    q = np.zeros_like(b)
    hub = np.empty(len(tau))
    tip = np.empty(len(tau))
    h2 = h * h
    if sys_.params.damping_ratio > 0:
        # (M + h/2 C) q+ = 2 M q - (M - h/2 C) q- + h^2 (B tau - K q), with the modal damping
        # matrix C = M^(1/2) V diag(2 zeta omega) V' M^(1/2), written as q+ = 2 q - q- + delta,
        # (M + h/2 C) delta = h^2 (B tau - K q) - h C (q - q-), so that the rigid rotation
        # (K r = C r = 0) is advanced exactly as in the undamped loop
        s = np.sqrt(sys_.mass)
        damping = (sys_.modes * sys_.modal_damping) @ sys_.modes.T * np.outer(s, s)
        lhs_inv = np.linalg.inv(np.diag(sys_.mass) + 0.5 * h * damping)
        a_k = lhs_inv @ (h2 * sys_.stiffness)
        a_c = lhs_inv @ (h * damping)
        b_tau = h2 * lhs_inv[:, 0]
        for k, tk in enumerate(tau):
            hub[k] = q[0]
            tip[k] = q[-1]
            q_next = 2.0 * q - q_prev + b_tau * tk - a_k @ q - a_c @ (q - q_prev)
            q_prev, q = q, q_next
        return _result(sys_, tau, h, hub, tip, None)
    for k, tk in enumerate(tau):
        hub[k] = q[0]
        tip[k] = q[-1]
        q_next = 2.0 * q - q_prev + h2 * (b * tk - minv_k @ q)
        q_prev, q = q, q_next
    return _result(sys_, tau, h, hub, tip, None)


def arm_plant(
    params: ArmParameters = ArmParameters(),
    fd_step: float = 4e-5,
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
    fd_step : float
        The FD time step ``h`` (s), which is also the plant's (and its controller's) sampling
        period.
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
        :func:`flexarm.fd.simulate` (torque ``u_k`` held over ``[k h, (k+1) h)``).

    Raises
    ------
    ValueError
        For an unknown ``output``, non-positive scales, or a time step the FD scheme does
        not allow (see :func:`check_time_step`).

    Notes
    -----
    The leapfrog recursion ``q_k+1 = 2 q_k - q_k-1 + h^2 M^-1 (e_0 tau_k - K q_k)``
    decouples in the modes of :func:`flexarm.fd.assemble` into ``eta_k+1 = (2 - h^2 w_j^2)
    eta_k - eta_k-1 + h^2 f_j tau_k``; each mode is a 2-state block ``[eta_k, eta_k-1]``.
    With ``params.damping_ratio > 0`` each block carries :func:`simulate`'s modal damping
    (``c_j = zeta omega_j h``: the row divided by ``1 + c_j``, ``eta_k-1`` weighted
    ``1 - c_j``); with 0 the arithmetic is the undamped one above, exactly.
    """
    import control

    if output not in ("tip_displacement", "tip_deflection"):
        raise ValueError(f"output must be 'tip_displacement' or 'tip_deflection', got {output!r}")
    _check_linear(params, "arm_plant")
    u_scale = check_finite_positive("u_scale", u_scale)
    y_scale = check_finite_positive("y_scale", y_scale)
    sys_ = assemble(params, n_segments)
    h = check_time_step(fd_step, params, n_segments)
    force = sys_.torque_participation
    hub, tip = sys_.output_gains([0, sys_.n_segments])
    gain = tip - params.length * hub if output == "tip_deflection" else tip
    m = len(sys_.eigenvalues)
    A = np.zeros((2 * m, 2 * m))
    B = np.zeros((2 * m, 1))
    C = np.zeros((1, 2 * m))
    c = 0.5 * h * sys_.modal_damping  # zeta omega_j h (0 for the paper's undamped arm)
    g = 1.0 / (1.0 + c)
    for j, lam in enumerate(sys_.eigenvalues):
        A[2 * j, 2 * j] = (2.0 - h * h * lam) * g[j]
        A[2 * j, 2 * j + 1] = -(1.0 - c[j]) * g[j]
        A[2 * j + 1, 2 * j] = 1.0
        B[2 * j, 0] = h * h * force[j] * u_scale * g[j]
        C[0, 2 * j] = gain[j] / y_scale
    return control.ss(A, B, C, np.zeros((1, 1)), h)
