"""Whether a record's input is a periodic multisine, and its layout for :func:`robust_bla`.

Beyond the paper. The robust method of :func:`robust_bla` needs ``M`` realisations of ``P``
periods of a periodic excitation. A record from a rig carries no label saying so; its input's
spectrum does: a signal of period ``L`` repeated ``R`` times has its energy only on every
``R``-th line of the DFT of the ``R L`` samples (the lines of the period), and nowhere between.
:func:`multisine_layout` looks for the shortest period that divides the record, with the
record split into equal blocks (the realisations, new phases each) of whole periods.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import as_signal, check_finite_positive, check_int

__all__ = ["MultisineLayout", "multisine_layout"]


@dataclass(frozen=True)
class MultisineLayout:
    """What :func:`multisine_layout` finds in a periodic input.

    Attributes
    ----------
    period : int
        Samples a period, ``L``.
    n_realisations : int
        Blocks of the record with their own phases, ``M``.
    periods_per_realisation : int
        Periods in each block, ``R`` (the record is ``M R L`` samples).
    lines : numpy.ndarray
        DFT lines of a period (frequency ``k / (L dt)``) that every realisation excites.
    off_band_energy : float
        The largest share, over the realisations, of the input's energy off the lines of the
        period (0 for an exactly periodic input).
    """

    period: int
    n_realisations: int
    periods_per_realisation: int
    lines: np.ndarray
    off_band_energy: float

    def arrange(self, x, n_transient: int = 1) -> np.ndarray:
        """``x`` (a signal of the record) as ``(M, R - n_transient, L)``, the first
        ``n_transient`` periods of each realisation dropped (its transient).

        Raises
        ------
        ValueError
            If ``x`` is not the record's length, or ``n_transient`` is not in
            ``[0, R - 1]``.
        """
        x = as_signal("x", x)
        m, r, n = self.n_realisations, self.periods_per_realisation, self.period
        if len(x) != m * r * n:
            raise ValueError(f"x must hold the record's {m * r * n} samples, got {len(x)}")
        k = check_int("n_transient", n_transient, low=0, high=r - 1)
        return x.reshape(m, r, n)[:, k:, :]


def _energy_off_lines(block: np.ndarray, r: int) -> float:
    """Share of ``block``'s energy (its mean removed) off every ``r``-th DFT line."""
    spec = np.abs(np.fft.rfft(block - block.mean())) ** 2
    total = float(spec.sum())
    if total == 0.0:
        return 1.0
    on = np.zeros(len(spec), dtype=bool)
    on[::r] = True
    return float(spec[~on].sum() / total)


def multisine_layout(u, *, tolerance: float = 1e-9, min_period: int = 16,
                     min_periods: int = 2) -> MultisineLayout | None:
    """The layout of a periodic input, or None when the input is not periodic.

    For each period ``L`` dividing the record (shortest first, at least ``min_period``
    samples, at least ``min_periods`` periods), the record is cut into periods; a period that
    differs from the one before starts a new realisation. The layout holds when every
    realisation has the same number ``R >= min_periods`` of periods and its energy lies on the
    lines of the period (every ``R``-th line of its DFT) but for a share of at most
    ``tolerance``.

    Parameters
    ----------
    u : array_like
        The record's input, as logged (before detrending: a trend breaks the periodicity).
    tolerance : float
        Largest share of a realisation's energy allowed off the lines of the period, in
        [0, 1): ``1e-9`` accepts a digitally generated input written with 5 significant
        digits; a measured input with noise needs more.
    min_period, min_periods : int
        The shortest period (samples, >= 4) and the fewest periods a realisation (>= 2).

    Returns
    -------
    MultisineLayout or None
    """
    u = as_signal("u", u, min_length=4)
    tol = check_finite_positive("tolerance", tolerance, allow_zero=True)
    if tol >= 1.0:
        raise ValueError(f"tolerance must be in [0, 1), got {tolerance!r}")
    min_period = check_int("min_period", min_period, low=4)
    min_periods = check_int("min_periods", min_periods, low=2)
    n = len(u)
    scale = float(np.max(np.abs(u - u.mean())))
    if scale == 0.0:
        return None  # a constant input excites no line
    for length in range(min_period, n // min_periods + 1):
        if n % length:
            continue
        k = n // length
        periods = u.reshape(k, length)
        # a period repeats its predecessor to within the input's resolution (a logged signal is
        # rounded): compare the spectra below, exactly
        same = np.max(np.abs(np.diff(periods, axis=0)), axis=1) <= 1e-6 * scale
        if not same.any():
            continue
        starts = np.r_[0, np.flatnonzero(~same) + 1, k]
        runs = np.diff(starts)
        r = int(runs[0])
        if r < min_periods or np.any(runs != r):
            continue
        m = k // r
        blocks = u.reshape(m, r * length)
        off = max(_energy_off_lines(b, r) for b in blocks)
        if off > tol:
            continue
        spec = np.abs(np.fft.rfft(periods[::r] - periods[::r].mean(axis=1, keepdims=True), axis=1)) ** 2
        excited = np.all(spec > 1e-8 * spec.max(axis=1, keepdims=True), axis=0)
        excited[0] = False
        excited[length // 2:] = False
        lines = np.flatnonzero(excited)
        if len(lines) == 0:
            continue
        lines.setflags(write=False)
        return MultisineLayout(length, m, r, lines, off)
    return None
