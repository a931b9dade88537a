"""Model validation: MSE (Eq. 15), frequency response functions, correlation tests (Eq. 17)."""

from __future__ import annotations

import numpy as np

from ._checks import as_signal, same_length

__all__ = ["mse"]


def mse(y, y_hat) -> float:
    """Mean-square error of Eq. (15): ``mean(|y - y_hat|^2)``.

    Raises
    ------
    ValueError
        If the arrays are not 1-D, not finite, empty, or of different lengths.
    """
    y = as_signal("y", y)
    y_hat = as_signal("y_hat", y_hat)
    same_length(y=y, y_hat=y_hat)
    return float(np.mean((y - y_hat) ** 2))


# --- frequency response functions (ARX issue) -------------------------------------------


# --- Billings-Voon correlation tests (NARX issue) ---------------------------------------
