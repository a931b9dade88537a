"""The Levenberg-Marquardt step shared by both training modes of :func:`flexarm.narx.train_lm`."""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

__all__ = ["lm_step"]

_EPS = np.finfo(np.float64).eps


def lm_step(JJ: np.ndarray, JE: np.ndarray, mu: float):
    """Solve (JJ + mu I) dx = JE by Cholesky; None where MATLAB's backslash would warn.

    MATLAB rejects a step whose matrix is singular to working precision (its ``\\`` warns,
    trainlm treats the warning as a failed step); here: Cholesky fails or the LAPACK
    reciprocal condition estimate is below machine epsilon.
    """
    A = JJ + mu * np.eye(len(JJ))
    c, info = lapack.dpotrf(A, lower=False)
    if info != 0:
        return None
    rcond, info = lapack.dpocon(c, np.abs(A).sum(axis=0).max())
    if info != 0 or not rcond >= _EPS:
        return None
    dx, info = lapack.dpotrs(c, JE[:, None], lower=False)
    if info != 0 or not np.all(np.isfinite(dx)):
        return None
    return dx[:, 0]
