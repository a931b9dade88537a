"""The FD arm as the loop advances it: per-mode maps over one controller sample."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import fd
from .._checks import check_instance, read_only
from ..params import ArmParameters
from ._settings import FINE_STEP_TARGET, MAX_STEPS_PER_SAMPLE, SENSORS, LoopSettings

__all__ = ["ArmMaps", "arm_maps", "arm_state_space", "clear_caches", "fine_step"]


@dataclass(frozen=True)
class ArmMaps:
    """The per-mode m-step maps and the sensor read-outs of the arm (see arm_maps)."""

    power: np.ndarray  # (n_modes, 2, 2): step^m, on (eta^k, d^k = eta^k - eta^k-1)
    gain: np.ndarray  # (n_modes, 2, 2): [.., :, 0] per unit torque, [.., :, 1] per unit tip force
    read: np.ndarray  # (5, 2, n_modes): sensors = read[:, 0] @ eta^k + read[:, 1] @ d^k


@lru_cache(maxsize=32)
def arm_maps(params: ArmParameters, n_segments: int, h: float, m: int) -> ArmMaps:
    """The arm's maps over ``m`` fine steps of ``h`` (cached)."""
    sys_ = fd.assemble(params, n_segments)
    n = sys_.n_segments
    lam = sys_.eigenvalues
    c = 0.5 * h * sys_.modal_damping  # zeta omega_j h
    g = 1.0 / (1.0 + c)
    power, gain = fd.modal_maps(params, n_segments, h, m)  # on (eta^k, d^k = eta^k - eta^k-1)
    hub, tip = sys_.output_gains([0, n])
    L = params.length
    read = np.zeros((len(SENSORS), 2, len(lam)))
    read[0, 0] = hub
    read[1, 1] = hub / h
    read[2, 0] = tip - L * hub
    read[3, 0] = tip
    # (w+ - 2 w + w-) / h^2 without the load: (-lam eta - 2c/h^2 d) / (1 + c)
    read[4, 0] = -tip * lam * g
    read[4, 1] = -tip * (2.0 * c / (h * h)) * g
    read_only(read)
    return ArmMaps(power, gain, read)


def clear_caches() -> None:
    """Forget the maps :func:`arm_maps` keeps (the next call builds them anew)."""
    arm_maps.cache_clear()


def fine_step(settings: LoopSettings, params: ArmParameters) -> tuple[float, int]:
    """``(h, m)``: the fine step, checked against fd's stability limit, and ``Ts / h``
    (at most :data:`MAX_STEPS_PER_SAMPLE`)."""
    check_instance("settings", settings, LoopSettings)
    ts, n_seg = settings.dt, settings.n_segments
    if settings.fd_step is None:
        target = min(FINE_STEP_TARGET, 0.5 * fd.max_stable_fd_step(params, n_seg))
        m = max(1, math.ceil(ts / target * (1 - 1e-12)))
        _check_steps(m, ts, target)
        return ts / m, m
    h = settings.fd_step
    m = round(ts / h)
    _check_steps(m, ts, h)
    if m < 1 or abs(m * h - ts) > 1e-9 * ts:
        raise ValueError(
            f"settings.fd_step must divide settings.dt = {ts!r} s into a whole number "
            f"of fine steps (dt / fd_step an integer >= 1), got {h!r} s "
            f"(ratio {ts / h:.6g})"
        )
    try:
        fd.check_time_step(ts / m, params, n_seg)
    except ValueError as exc:
        raise ValueError(f"settings.fd_step: {exc}") from None
    return ts / m, m


def _check_steps(m, ts, h):
    if m > MAX_STEPS_PER_SAMPLE:
        raise ValueError(
            f"settings.dt = {ts!r} s spans {m:.6g} fine steps of {h:.6g} s, above the "
            f"{MAX_STEPS_PER_SAMPLE} a sample may hold (MAX_STEPS_PER_SAMPLE); use a shorter "
            "dt or a longer fd_step"
        )


def arm_state_space(params: ArmParameters = ArmParameters(), settings: LoopSettings | None = None):
    """The arm as the loop sees it: a discrete state space at ``settings.dt``.

    Parameters
    ----------
    params : ArmParameters
        The arm (payload and damping ratio included).
    settings : LoopSettings, optional
        Default ``LoopSettings()``; its ``dt``, ``fd_step`` and ``n_segments``
        are used.

    Returns
    -------
    control.StateSpace
        Inputs ``("torque", "tip_force")`` (N m, N), held over each sample; outputs
        :data:`SENSORS` (noise-free). Strictly proper. States ``(eta_j^k, eta_j^k -
        eta_j^k-1)`` mode by mode (the modal coordinates of :func:`flexarm.fd.simulate`). Its
        response from rest is :func:`simulate`'s with the controller off and no noise or
        saturation. For frequency responses and checks: the controllers of this
        workbook are designed on identified models, not on this one.
    """
    import control

    settings = LoopSettings() if settings is None else settings
    check_instance("params", params, ArmParameters)
    h, m = fine_step(settings, params)
    maps = arm_maps(params, settings.n_segments, h, m)
    nm = maps.power.shape[0]
    A = np.zeros((2 * nm, 2 * nm))
    B = np.zeros((2 * nm, 2))
    C = np.zeros((len(SENSORS), 2 * nm))
    for j in range(nm):
        A[2 * j : 2 * j + 2, 2 * j : 2 * j + 2] = maps.power[j]
        B[2 * j : 2 * j + 2] = maps.gain[j]
        C[:, 2 * j] = maps.read[:, 0, j]
        C[:, 2 * j + 1] = maps.read[:, 1, j]
    return control.ss(
        A,
        B,
        C,
        np.zeros((len(SENSORS), 2)),
        settings.dt,
        inputs=["torque", "tip_force"],
        outputs=list(SENSORS),
    )
