"""The task: the slew command, its rigid-body trajectory, ZV and ZVD input shapers."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import arm_loop
from .._checks import as_signal, check_finite, check_finite_positive, check_instance, check_memory, check_real

__all__ = [
    "Shaper",
    "SlewTask",
    "bang_bang_command",
    "residual_vibration",
    "rigid_trajectory",
    "shape",
    "zv_shaper",
    "zvd_shaper",
]


# --- the task: slew command, shapers ------------------------------------------------------


@dataclass(frozen=True)
class SlewTask:
    """The test manoeuvre: a rest-to-rest slew, then hub torque disturbances.

    Raises
    ------
    ValueError
        Naming the field, the value and the valid range.
    """

    angle: float = 0.5  # slew angle (rad)
    start: float = 0.1  # the slew command starts (s)
    duration: float = 0.6  # bang-bang length: accelerate half, brake half (s), as the paper's 0.3 + 0.3
    step: float = 0.1  # hub load-torque step (N m)
    step_time: float = 3.5  # (s)
    impulse: float = 0.001  # hub load-torque impulse (N m s): a light tap (1 N m for 1 ms)
    impulse_time: float = 5.0  # (s)
    horizon: float = 6.5  # simulated time (s)
    window: float = 2.0  # residual-vibration window after the slew (s)
    settle_band: float = 0.02  # settling band, a fraction of the slew

    def __post_init__(self) -> None:
        for name in ("angle", "duration", "horizon", "window", "settle_band"):
            check_finite_positive(name, getattr(self, name))
        for name in ("start", "step_time", "impulse_time"):
            check_finite_positive(name, getattr(self, name), allow_zero=True)
        for name in ("step", "impulse"):
            check_finite(name, getattr(self, name))
        if not self.start + self.duration + self.window <= self.step_time <= self.horizon:
            raise ValueError(
                f"step_time must lie in [start + duration + window, horizon] = "
                f"[{self.start + self.duration + self.window!r}, {self.horizon!r}] s, got {self.step_time!r}"
            )

    def disturbance(self) -> arm_loop.Disturbance:
        """The hub load torques of the task."""
        return arm_loop.Disturbance(
            hub_torque_step=self.step,
            hub_torque_step_time=self.step_time,
            hub_torque_impulse=self.impulse,
            hub_torque_impulse_time=self.impulse_time,
        )


def bang_bang_command(task: SlewTask, amplitude: float, dt: float) -> np.ndarray:
    """The paper's bang-bang torque (N m) per sample: ``+amplitude`` then ``-amplitude``.

    Each half lasts ``task.duration / 2`` from ``task.start``; ``round(task.horizon /
    dt)`` samples.
    """
    check_instance("task", task, SlewTask)
    ts = check_finite_positive("dt", dt)
    a = check_finite("amplitude", amplitude)
    if ts > task.horizon:
        raise ValueError(f"dt must be at most task.horizon = {task.horizon!r} s, got {ts!r}")
    n = round(task.horizon / ts)
    check_memory("dt", ts, 32.0 * n, f"{n} samples over task.horizon")
    t = np.arange(n) * ts + 1e-9 * ts
    half = task.duration / 2
    u = np.where((t >= task.start) & (t < task.start + half), a, 0.0)
    return u - np.where((t >= task.start + half) & (t < task.start + task.duration), a, 0.0)


def rigid_trajectory(torque, dt: float, inertia: float) -> np.ndarray:
    """The rigid-body hub angle (rad) a held torque (N m) gives an inertia (kg m^2) from rest.

    Exact for the zero-order hold: ``theta_k+1 = theta_k + Ts omega_k + Ts^2 u_k / (2 J)``,
    ``omega_k+1 = omega_k + Ts u_k / J``.
    """
    u = as_signal("torque", torque)
    ts = check_finite_positive("dt", dt)
    j = check_finite_positive("inertia", inertia)
    omega = np.concatenate([[0.0], np.cumsum(u[:-1]) * ts / j])
    theta = np.concatenate([[0.0], np.cumsum(ts * omega[:-1] + 0.5 * ts * ts * u[:-1] / j)])
    return theta


#: How far from 1 a :class:`Shaper`'s amplitudes may sum: rounding only (a ZVD shaper
#: convolved with two more sums to 1 within 1e-15).
_AMPLITUDE_SUM_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Shaper:
    """An input shaper: impulses of ``amplitudes`` at ``times``.

    Attributes
    ----------
    times : numpy.ndarray
        Impulse times (s), ascending, the first 0.
    amplitudes : numpy.ndarray
        Impulse amplitudes; they sum to 1, so that the shaped command ends where the
        command does.
    """

    times: np.ndarray
    amplitudes: np.ndarray

    def __post_init__(self) -> None:
        times = as_signal("times", self.times)
        amplitudes = as_signal("amplitudes", self.amplitudes)
        if len(times) != len(amplitudes):
            raise ValueError(
                f"times and amplitudes must have the same length, got {len(times)} and {len(amplitudes)}"
            )
        if times[0] < 0 or np.any(np.diff(times) < 0):
            raise ValueError(f"times must be ascending from 0 or later (s), got {times.tolist()!r:.60}")
        total = math.fsum(amplitudes)
        if not abs(total - 1.0) <= _AMPLITUDE_SUM_TOLERANCE:
            raise ValueError(
                f"amplitudes must sum to 1 (so that the shaped command ends where the command does), "
                f"got a sum of {total!r} from {amplitudes.tolist()!r:.60}"
            )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "amplitudes", amplitudes)

    def convolve(self, other: Shaper) -> Shaper:
        """The shaper of both in series (cancels the modes of each)."""
        _check_shaper("other", other)
        t = (self.times[:, None] + other.times[None, :]).ravel()
        a = (self.amplitudes[:, None] * other.amplitudes[None, :]).ravel()
        order = np.argsort(t, kind="stable")
        return Shaper(t[order], a[order])


def _check_shaper(name, shaper):
    check_instance(name, shaper, Shaper, "a Shaper (e.g. zv_shaper(f, zeta))")


def _shaper_k(frequency_hz, damping_ratio):
    f = check_finite_positive("frequency_hz", frequency_hz)
    z = check_real("damping_ratio", damping_ratio, low=0.0, high=1.0, high_open=True)
    wd = 2 * math.pi * f * math.sqrt(1 - z * z)
    return math.exp(-z * math.pi / math.sqrt(1 - z * z)), math.pi / wd  # K, half damped period


def zv_shaper(frequency_hz: float, damping_ratio: float) -> Shaper:
    """The zero-vibration shaper of a mode: two impulses half a damped period apart.

    Parameters
    ----------
    frequency_hz : float
        The mode's natural frequency (Hz), > 0.
    damping_ratio : float
        Its damping ratio, in [0, 1).

    Returns
    -------
    Shaper
        ``A = (1, K) / (1 + K)`` at ``t = (0, T_d / 2)``, ``K = exp(-zeta pi / sqrt(1 -
        zeta^2))``, ``T_d`` the damped period (Singer and Seering, 1990).
    """
    k, half = _shaper_k(frequency_hz, damping_ratio)
    return Shaper(np.array([0.0, half]), np.array([1.0, k]) / (1 + k))


def zvd_shaper(frequency_hz: float, damping_ratio: float) -> Shaper:
    """The zero-vibration-and-derivative shaper of a mode: robust to a mistuned frequency.

    Parameters and returns as :func:`zv_shaper`: ``A = (1, 2K, K^2) / (1 + K)^2`` at ``t =
    (0, T_d / 2, T_d)``.
    """
    k, half = _shaper_k(frequency_hz, damping_ratio)
    return Shaper(np.array([0.0, half, 2 * half]), np.array([1.0, 2 * k, k * k]) / (1 + k) ** 2)


def shape(command, dt: float, shaper: Shaper) -> np.ndarray:
    """Convolve a sampled command with a shaper (impulses between samples split linearly).

    An impulse at ``t = (i + f) Ts`` (``0 <= f < 1``) is applied as ``1 - f`` of its
    amplitude delayed by ``i`` samples and ``f`` by ``i + 1``: exact for impulse times on the
    sample grid, a first-order approximation between. The output has the command's length.
    """
    u = as_signal("command", command)
    ts = check_finite_positive("dt", dt)
    _check_shaper("shaper", shaper)
    out = np.zeros(len(u))
    for t_i, a_i in zip(shaper.times.tolist(), shaper.amplitudes.tolist(), strict=True):
        pos = t_i / ts
        i = int(math.floor(pos + 1e-9))
        frac = max(pos - i, 0.0)
        for delay, w in ((i, 1.0 - frac), (i + 1, frac)):
            if w > 0 and delay < len(u):
                out[delay:] += a_i * w * u[: len(u) - delay]
    return out


def residual_vibration(shaper: Shaper, frequency_hz: float, damping_ratio: float) -> float:
    """The residual vibration a shaper leaves in a mode, relative to a single unit impulse.

    ``V = exp(-zeta omega t_N) |sum_i A_i exp(zeta omega t_i) exp(i omega_d t_i)|`` for a
    mode of natural frequency ``omega = 2 pi frequency_hz`` and damping ratio ``zeta``: the
    amplitude of the free vibration after the last impulse over that of one unit impulse at
    ``t_N``. 0 for a ZV or ZVD shaper of the same mode.
    """
    _check_shaper("shaper", shaper)
    f = check_finite_positive("frequency_hz", frequency_hz)
    z = check_real("damping_ratio", damping_ratio, low=0.0, high=1.0, high_open=True)
    w = 2 * math.pi * f
    wd = w * math.sqrt(1 - z * z)
    t = shaper.times
    s = np.sum(shaper.amplitudes * np.exp(z * w * (t - t[-1])) * np.exp(1j * wd * t))
    return float(abs(s))
