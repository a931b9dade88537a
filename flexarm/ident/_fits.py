"""The free-run fit both ways: against the measured output and against the noise-free one.

At 40 dB every good model scores about 99 % against the measured output, the noise ceiling
``100 (1 - 1 / sqrt(1 + 10^4))``, and the fit no longer tells them apart. A simulated record
also holds the output before the noise was added (``y_clean`` of
:func:`flexarm.ident.identification_record`); the fit against it has no ceiling but 100 %.
"""

from __future__ import annotations

from .._checks import as_signal, same_length
from ..arx import ARXModel
from ..validation import fit_percent
from ._compare import compare
from ._hybrid import HybridModel, compare_hybrid

__all__ = ["fit_noise_free", "free_run_fits"]


def _y_sim(model, u, y, initial_state):
    if isinstance(model, HybridModel):
        return compare_hybrid(model, u, y, initial_state=initial_state).y_sim
    if isinstance(model, ARXModel) or hasattr(model, "A"):
        return compare(model, u, y, initial_state=initial_state).y_sim
    if hasattr(model, "simulate"):  # a NARX network: from rest only
        if initial_state != "zero":
            raise ValueError(
                f"initial_state must be 'zero' for a {type(model).__name__} (its start is not "
                f"estimated), got {initial_state!r}"
            )
        return model.simulate(u)
    raise ValueError(
        "model must be a control.StateSpace, an ARXModel, a HybridModel or a network with a "
        f"simulate method, got {type(model).__name__}"
    )


def free_run_fits(model, u, y, y_clean, *, initial_state="zero") -> dict:
    """The free-run fit (%) of ``model`` under ``u`` against ``y`` and against ``y_clean``.

    Parameters
    ----------
    model : control.StateSpace, ARXModel, HybridModel or NARXModel
    u : array_like
        The record's input.
    y, y_clean : array_like
        Its measured output and the same output without the noise (same length).
    initial_state : {"zero", "estimate"}
        Where the free run starts (:func:`flexarm.ident.compare`); ``"estimate"`` fits the
        start to the *measured* ``y`` (as a user with a lab record would), and both fits use
        that one run. A network starts at rest only.

    Returns
    -------
    dict
        ``{"measured": fit, "noise_free": fit}``.

    Raises
    ------
    ValueError
        For a bad model or records of different lengths.
    DivergenceError
        If the free run diverges.
    """
    u = as_signal("u", u)
    y = as_signal("y", y)
    y_clean = as_signal("y_clean", y_clean)
    same_length(u=u, y=y, y_clean=y_clean)
    y_sim = _y_sim(model, u, y, initial_state)
    return {"measured": fit_percent(y, y_sim), "noise_free": fit_percent(y_clean, y_sim)}


def fit_noise_free(model, u, y_clean, *, initial_state="zero") -> float:
    """The free-run fit (%) of ``model`` against the noise-free output ``y_clean``.

    As :func:`free_run_fits`, with the start (``"estimate"``) fitted to ``y_clean`` itself.
    """
    y_clean = as_signal("y_clean", y_clean)
    return free_run_fits(model, u, y_clean, y_clean, initial_state=initial_state)["noise_free"]
