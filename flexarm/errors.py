"""The workbook's own exception: a simulation that leaves all bounds says where, never NaNs."""

from __future__ import annotations

import math

__all__ = ["DivergenceError"]


class DivergenceError(OverflowError):
    """A simulation (free run or closed loop) left its bound.

    Attributes
    ----------
    sample : int
        The first sample where it did.
    value : float
        The value there (may be inf or nan).
    bound : float
        The bound it left.
    partial : numpy.ndarray or None
        The output before that sample.
    """

    def __init__(
        self, message: str, *, sample: int, value: float = math.nan, bound: float = math.inf, partial=None
    ):
        super().__init__(message)
        self.sample = sample
        self.value = value
        self.bound = bound
        self.partial = partial

    def __reduce__(self):  # picklable, so that it can cross a worker-process boundary (joblib)
        return (_rebuild, (self.args[0], self.sample, self.value, self.bound, self.partial))


def _rebuild(message, sample, value, bound, partial):
    return DivergenceError(message, sample=sample, value=value, bound=bound, partial=partial)
