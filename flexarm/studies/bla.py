"""The arm's best linear approximation at several excitation levels (:func:`flexarm.ident.robust_bla`).

Beyond the paper. The experiment of :mod:`flexarm.ident` (the weak hub-angle PD that
keeps the rigid body from wandering off, an exact encoder, a noisy tip sensor) driven by
random-phase odd multisines: ``M`` realisations of ``n_transient + P`` periods each, the
transient periods dropped. The BLA is the plant's, from the applied torque ``u`` (the
motor's: the multisine ``r`` plus the PD, through the amplifier) to the measured tip
deflection ``y``. Inside the loop ``G^[m] = Ybar / Ubar`` at the lines of ``r`` is the ratio
of the two BLAs from ``r``, the indirect estimate that stays consistent in feedback
(Pintelon and Schoukens 2012, Sec. 7.3); ``u`` is noise-free (the PD reads an exact encoder),
so the noise variance of :func:`flexarm.ident.robust_bla` (noise on the output only) applies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import arm_loop, ident
from .._checks import check_bool, check_finite_positive, check_int
from .._progress import bar as progress_bar
from ..params import ArmParameters

__all__ = ["MultisineSettings", "arm_bla"]


@dataclass(frozen=True)
class MultisineSettings:
    """The multisine experiment: period, band, realisations, periods, sensor noise."""

    period_samples: int = 4096  # N, samples a period (4.1 s at 1 ms: lines 0.244 Hz apart)
    dt: float = 1e-3  # sample period (s)
    band_hz: tuple[float, float] = (0.5, 60.0)  # excited band (Hz): past the third mode (51-58 Hz)
    n_realisations: int = 8  # M, random-phase realisations
    n_periods: int = 2  # P, steady-state periods a realisation
    n_transient: int = 2  # periods dropped first (the first mode decays by exp(-5) over two)
    noise_std: float = 1e-4  # m, white noise of the tip-deflection sensor (SensorNoise's level)
    seed: int = 0  # phases and noise

    def __post_init__(self) -> None:
        check_int("period_samples", self.period_samples, low=64)
        check_finite_positive("dt", self.dt)
        check_int("n_realisations", self.n_realisations, low=2)
        check_int("n_periods", self.n_periods, low=2)
        check_int("n_transient", self.n_transient, low=0)
        check_finite_positive("noise_std", self.noise_std, allow_zero=True)
        check_int("seed", self.seed, low=0)
        lo, hi = self.band_hz
        check_finite_positive("band_hz[0]", lo, allow_zero=True)
        check_finite_positive("band_hz[1]", hi)
        if hi <= lo:
            raise ValueError(f"band_hz must be (low, high) with high > low, got {self.band_hz!r}")


def arm_bla(params: ArmParameters, rms: float, settings: MultisineSettings | None = None, *,
            progress: bool = True) -> ident.BLAResult:
    """The BLA from the applied torque (N m) to the measured tip deflection (m) of the arm.

    Parameters
    ----------
    params : ArmParameters
        The arm, linear or with a nonlinear drive (:mod:`flexarm.drive`).
    rms : float
        RMS of the injected multisine torque (N m), > 0.
    settings : MultisineSettings, optional
        The experiment (default ``MultisineSettings()``).
    progress : bool
        Show a tqdm text bar over the realisations.

    Returns
    -------
    flexarm.ident.BLAResult

    Raises
    ------
    ValueError
        Naming the argument, the value and the valid range.
    """
    if not isinstance(params, ArmParameters):
        raise ValueError(f"params must be an ArmParameters, got {type(params).__name__}")
    rms = check_finite_positive("rms", rms)
    s = MultisineSettings() if settings is None else settings
    if not isinstance(s, MultisineSettings):
        raise ValueError(f"settings must be a MultisineSettings or None, got {type(s).__name__}")
    progress = check_bool("progress", progress)
    n, ts = s.period_samples, s.dt
    pd = ident.weak_pd(params, ts)
    noise = arm_loop.SensorNoise(**{**dict.fromkeys(arm_loop.SENSORS, 0.0), "tip_deflection": s.noise_std})
    rng = np.random.default_rng(s.seed)
    total = s.n_transient + s.n_periods
    u = np.empty((s.n_realisations, s.n_periods, n))
    y = np.empty_like(u)
    lines = None
    with progress_bar(progress, s.n_realisations, f"BLA realisations at {rms:g} N m") as bar:
        for m in range(s.n_realisations):
            period, lines = ident.odd_multisine(n, ts, s.band_hz[1], rms, f_min_hz=s.band_hz[0],
                                              seed=int(rng.integers(2**31)))  # fmt: skip
            settings = arm_loop.LoopSettings(dt=ts, torque_limit=math.inf, noise=noise,
                                             seed=int(rng.integers(2**31)), anti_windup=False)  # fmt: skip
            r = np.tile(period, total)
            res = arm_loop.simulate(pd, total * n * ts, inputs=("reference", "hub_angle"), reference=r,
                                    params=params, settings=settings)  # fmt: skip
            keep = slice(s.n_transient * n, None)
            u[m] = np.asarray(res.torque_applied[keep]).reshape(s.n_periods, n)
            y[m] = np.asarray(res.measured.tip_deflection[keep]).reshape(s.n_periods, n)
            bar.update()
    return ident.robust_bla(u, y, lines, ts)
