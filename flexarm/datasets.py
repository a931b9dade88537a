"""The identification record of Section 3.1.2: bang-bang torque in, tip displacement out.

The laboratory records beyond the paper (damped arm, weak stabilising PD, anti-alias filter,
sampling, noise) are :func:`flexarm.ident.identification_record`'s."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import fd, signals
from ._checks import check_choice, check_finite_positive, check_instance, check_int, check_memory, read_only
from .params import ArmParameters

__all__ = [
    "OUTPUTS",
    "PAPER_TORQUE",
    "PaperRecord",
    "clear_caches",
    "paper_record",
]

#: The record's bang-bang torque: +0.3 N m on [0.1, 0.4) s, -0.3 N m on [0.4, 0.7) s. The
#: amplitude and the 0.3 s pulses are those of the Sheffield-arm simulations this paper builds
#: on (its Fig. 4 image is missing); 0.1 s of rest first shows the arm start from rest.
PAPER_TORQUE = {"amplitude": 0.3, "t_start": 0.1, "t_switch": 0.4, "t_stop": 0.7}

#: Outputs the record can carry: the end-point displacement w(L,t) of Eq. (1) (the paper's
#: "tip displacement"), or the elastic tip deflection w(L,t) - L*theta(t).
OUTPUTS = ("tip_displacement", "tip_deflection")


@dataclass(frozen=True)
class PaperRecord:
    """An input/output record for identification (what :func:`paper_record` returns).

    Arrays are read-only and sampled at ``t``.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times (s).
    dt : float
        Sampling period (s).
    u : numpy.ndarray
        Normalised input ``torque / u_scale``, in [-1, 1].
    y : numpy.ndarray
        Normalised output ``output / y_scale``, in [-1, 1].
    u_scale : float
        Torque scale ``max|torque|`` (N m): ``torque = u * u_scale``.
    y_scale : float
        Output scale ``max|output|`` (m): ``output = y * y_scale``.
    torque : numpy.ndarray
        The hub torque (N m).
    output : numpy.ndarray
        The physical output (m).
    output_kind : str
        Which output ``output`` is: one of :data:`OUTPUTS`.
    params : ArmParameters
        The arm simulated.
    n_segments : int
        Finite-difference segments of the simulation.
    """

    t: np.ndarray
    dt: float
    u: np.ndarray
    y: np.ndarray
    u_scale: float
    y_scale: float
    torque: np.ndarray
    output: np.ndarray
    output_kind: str
    params: ArmParameters
    n_segments: int

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.t)


def paper_record(
    output: str = "tip_displacement",
    params: ArmParameters = ArmParameters(),
    n_segments: int = 20,
    n_samples: int = 68_842,
    dt: float = 4e-5,
) -> PaperRecord:
    """The paper's record: 68,842 samples at 0.04 ms of the FD arm under the bang-bang torque.

    Parameters
    ----------
    output : {"tip_displacement", "tip_deflection"}
        The output signal (see :data:`OUTPUTS`).
    params : ArmParameters
        The arm (default: the laboratory arm, no payload).
    n_segments : int
        FD segments (the paper's reference [14] uses 20).
    n_samples, dt : int, float
        Record length and sampling period (s); the defaults are the paper's.

    Returns
    -------
    PaperRecord
        Deterministic (no noise); cached per argument set (see :func:`clear_caches`).

    Raises
    ------
    ValueError
        For an unknown ``output`` or the bad arguments of :func:`flexarm.fd.simulate`.
    """
    check_choice("output", output, OUTPUTS)
    check_instance("params", params, ArmParameters)
    n_samples = check_int("n_samples", n_samples, low=2)
    dt = check_finite_positive("dt", dt)
    n_segments = check_int("n_segments", n_segments, low=4)
    fd.check_time_step(dt, params, n_segments, name="dt")  # the record is sampled at the FD step
    # the record's ten arrays (time, torque, outputs, normalised copies) and the solver's modal
    # states, one row per node
    check_memory("n_samples", n_samples, 8.0 * n_samples * (n_segments + 20), "the record")
    return _record(output, params, n_segments, n_samples, dt)


def clear_caches() -> None:
    """Forget the records :func:`paper_record` keeps (the next call simulates anew)."""
    _record.cache_clear()


@lru_cache(maxsize=16)
def _record(output, params, n_segments, n_samples, dt) -> PaperRecord:
    t = signals.time_vector(n_samples, dt)
    torque = signals.bang_bang(t, **PAPER_TORQUE)
    sim = fd.simulate(torque, dt, params, n_segments)
    out = getattr(sim, output)
    u, u_scale = signals.normalize(torque)
    y, y_scale = signals.normalize(out)
    arrays = dict(t=t, u=u, y=y, torque=torque, output=out)
    read_only(*arrays.values())
    return PaperRecord(
        dt=dt,
        u_scale=u_scale,
        y_scale=y_scale,
        output_kind=output,
        params=params,
        n_segments=n_segments,
        **arrays,
    )
