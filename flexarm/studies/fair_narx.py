"""The paper's NARX given a fair chance, and its Table 1 scored by the free run (notebook 11).

Beyond the paper. The paper's network (:class:`flexarm.narx.NARXModel`, one tanh hidden layer)
is trained there series-parallel on the one-step error and judged on it; judged by its free
run it loses to linear models of its own size (notebook 09). :func:`fair_narx` gives it what a
free-run comparison calls for, with the package's own Levenberg-Marquardt
(:func:`flexarm.narx.train_lm`):

* **enough lags**: ``delays`` on each of ``y`` and ``u``, so that its linear part can hold the
  arm's three modes (six states: ``delays >= 6``);
* **a scaled record**: ``u`` and ``y`` divided by their largest magnitude before training, so
  that the LM's absolute stopping rules (``min_grad``, MATLAB's) do not stop a record in
  metres after a few epochs; the trained network is then rescaled to the record's units
  (:meth:`flexarm.narx.NARXModel.rescaled`);
* **series-parallel, then parallel**: the one-step training first, from the seeded
  Nguyen-Widrow weights, then the free-run (simulation-error) training from its result, both
  with early stopping on the same held-out tail of the estimation record (``val_fraction``);
  the network kept is the one of the best free-run MSE on that tail.

:func:`table1_fair` is the paper's Table 1 done that way: every (neurons, delays) network of a
small grid trained by :func:`fair_narx` on one record, cached on disk
(:func:`flexarm.cache.load_or_compute`), and scored by its free run from rest on the records
it is given, against the measured and the noise-free output
(:func:`flexarm.ident.free_run_fits`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .. import ident, narx
from .._checks import as_signal, check_finite_positive, check_int, check_int_list, check_real, same_length

__all__ = ["FairNARX", "FairSettings", "Table1Fair", "fair_narx", "table1_fair"]


@dataclass(frozen=True)
class FairSettings:
    """How :func:`fair_narx` trains; every field enters :func:`table1_fair`'s cache key."""

    series_parallel_epochs: int = 200  # LM epochs of the one-step training, at most
    parallel_epochs: int = 20  # LM epochs of the free-run training, at most
    val_fraction: float = 0.15  # the held-out tail of the estimation record (early stopping)
    max_fail: int = 6  # epochs without a better tail MSE before a stage stops (MATLAB's 6)
    chunk: int | None = None  # parallel mode: free runs of this many samples (None: one run)
    seed: int = 0  # the Nguyen-Widrow initial weights

    def __post_init__(self) -> None:
        check_int("series_parallel_epochs", self.series_parallel_epochs, low=1)
        check_int("parallel_epochs", self.parallel_epochs, low=0)
        check_real("val_fraction", self.val_fraction, low=0.0, high=1.0, low_open=True, high_open=True)
        check_int("max_fail", self.max_fail, low=1)
        if self.chunk is not None:
            check_int("chunk", self.chunk, low=1)
        check_int("seed", self.seed, low=0)


@dataclass(frozen=True)
class FairNARX:
    """What :func:`fair_narx` returns.

    Attributes
    ----------
    model : flexarm.narx.NARXModel
        The network after both stages, in the record's units.
    series_parallel : flexarm.narx.NARXModel
        The same network after the series-parallel stage alone, in the record's units.
    scales : tuple of float
        ``(s_u, s_y)``: the record was trained as ``u / s_u``, ``y / s_y``.
    series_parallel_history, parallel_history : flexarm.narx.LMHistory
        The two trainings (MSEs in the scaled units); ``parallel_history`` is None when
        ``parallel_epochs = 0``.
    seconds : float
        Wall time of both stages (s).
    """

    model: object
    series_parallel: object
    scales: tuple
    series_parallel_history: object
    parallel_history: object
    seconds: float


def _checked(u, y, settings):
    """The estimation record as two float arrays of one length, and the settings (default)."""
    u = as_signal("u", u)
    y = as_signal("y", y)
    same_length(u=u, y=y)
    s = FairSettings() if settings is None else settings
    if not isinstance(s, FairSettings):
        raise ValueError(f"settings must be a FairSettings or None, got {type(s).__name__}")
    return u, y, s


def fair_narx(u, y, *, neurons: int = 8, delays: int = 12, settings: FairSettings | None = None,
              dt: float | None = None) -> FairNARX:
    """Train the paper's NARX network series-parallel, then in parallel mode, on a scaled record.

    Parameters
    ----------
    u, y : array_like
        The estimation record (input, measured output), 1-D, finite, the same length; ``y``
        not identically zero. Its last ``val_fraction`` of regressor rows is the held-out
        tail of both stages' early stopping.
    neurons : int
        Hidden tanh neurons, >= 1.
    delays : int
        Lags on each of ``y`` and ``u``, >= 1 (three modes need >= 6).
    settings : FairSettings, optional
        The two stages' budgets and the seed (default :class:`FairSettings`).
    dt : float, optional
        Sampling period (s), stored with the network.

    Returns
    -------
    FairNARX

    Raises
    ------
    ValueError
        Naming the argument, the value and the valid range (bad records as
        :func:`flexarm.narx.train_lm` raises them).

    Notes
    -----
    Torch runs deterministically on one thread (:func:`flexarm.narx.deterministic_torch`), in
    float64: the same record and settings give the same weights, bit for bit.
    """
    u, y, s = _checked(u, y, settings)
    neurons = check_int("neurons", neurons, low=1)
    delays = check_int("delays", delays, low=1)
    if dt is not None:
        dt = check_finite_positive("dt", dt)
    su, sy = float(np.max(np.abs(u))), float(np.max(np.abs(y)))
    for name, v in (("u", su), ("y", sy)):
        if v == 0.0:
            raise ValueError(f"{name} must not be identically zero (its largest |{name}| scales it), "
                             "got all zeros")
    un, yn = u / su, y / sy
    common = dict(val_fraction=s.val_fraction, max_fail=s.max_fail, threads=1)
    start = time.perf_counter()
    with narx.deterministic_torch(1):
        net = narx.NARXModel(neurons, delays, s.seed, dt=dt)
        h_sp = narx.train_lm(net, un, yn, epochs=s.series_parallel_epochs, **common)
        sp = net.rescaled(su, sy)
        h_par = None
        if s.parallel_epochs > 0:
            h_par = narx.train_lm(net, un, yn, epochs=s.parallel_epochs, mode="parallel", chunk=s.chunk,
                                  **common)
        model = net.rescaled(su, sy)
    return FairNARX(model=model, series_parallel=sp, scales=(su, sy), series_parallel_history=h_sp,
                    parallel_history=h_par, seconds=time.perf_counter() - start)


# --- Table 1, scored by the free run --------------------------------------------------------


@dataclass(frozen=True)
class Table1Fair:
    """What :func:`table1_fair` returns.

    Attributes
    ----------
    models : dict
        ``(neurons, delays)`` -> the trained :class:`flexarm.narx.NARXModel` (record units).
    fit_percent : dict
        ``(neurons, delays)`` -> record name -> ``{"measured", "noise_free"}`` free-run fits
        (%) from rest; ``-inf`` for a free run that diverged.
    series_parallel_fit_percent : dict
        The same for the networks after the series-parallel stage alone.
    seconds : dict
        ``(neurons, delays)`` -> training wall time (s), as measured when computed (cached).
    epochs : dict
        ``(neurons, delays)`` -> ``(series-parallel, parallel)`` epochs run.
    cached : bool
        Whether the networks came from the disk cache.
    """

    models: dict
    fit_percent: dict
    series_parallel_fit_percent: dict
    seconds: dict
    epochs: dict
    cached: bool


def _network(neurons, delays, seed, dt, theta, u_range, y_range):
    m = narx.NARXModel(neurons, delays, seed, dt=dt)
    m.set_flat(theta)
    m.set_ranges(u_range, y_range)
    return m


def _fits(model, records) -> dict:
    out = {}
    for name, (u, y, y_clean) in records.items():
        try:
            out[name] = ident.free_run_fits(model, u, y, y_clean)
        except (narx.DivergenceError, OverflowError):
            out[name] = {"measured": -math.inf, "noise_free": -math.inf}
    return out


def table1_fair(u, y, records: dict, *, neurons=(4, 8, 16), delays=(4, 8, 12),
                settings: FairSettings | None = None, dt: float | None = None, cache: bool = True,
                cache_folder=None) -> Table1Fair:
    """Table 1 of the paper done right: every (neurons, delays) network by :func:`fair_narx`,
    scored by its free run on ``records``.

    Parameters
    ----------
    u, y : array_like
        The estimation record, as :func:`fair_narx`.
    records : dict
        Record name -> ``(u, y, y_clean)`` (input, measured and noise-free output) to score
        every network on, at least one.
    neurons, delays : iterable of int
        The grid's rows and columns, each >= 1.
    settings : FairSettings, optional
    dt : float, optional
        Sampling period (s), stored with each network.
    cache, cache_folder
        The networks are cached on disk (:func:`flexarm.cache.load_or_compute`), keyed by the
        record, the grid, the settings and the code; the fits are recomputed.

    Returns
    -------
    Table1Fair

    Raises
    ------
    ValueError
        Naming the argument, the value and the valid range.
    """
    from .. import cache as disk_cache

    u, y, s = _checked(u, y, settings)
    neurons = check_int_list("neurons", neurons, low=1)
    delays = check_int_list("delays", delays, low=1)
    if not isinstance(records, dict) or not records:
        raise ValueError(f"records must be a non-empty dict name -> (u, y, y_clean), got {records!r:.80}")
    scored = {}
    for name, rec in records.items():
        if not (isinstance(rec, tuple | list) and len(rec) == 3):
            raise ValueError(f"records[{name!r}] must be (u, y, y_clean), got {type(rec).__name__}")
        scored[name] = tuple(as_signal(f"records[{name!r}][{i}]", x) for i, x in enumerate(rec))
    grid = [(n, d) for n in neurons for d in delays]

    def compute():
        out = {}
        for n, d in grid:
            r = fair_narx(u, y, neurons=n, delays=d, settings=s, dt=dt)
            for tag, m in (("", r.model), ("sp_", r.series_parallel)):
                out[f"{tag}theta_{n}_{d}"] = m.get_flat().numpy().copy()
                out[f"{tag}ranges_{n}_{d}"] = np.r_[m.u_range.numpy(), m.y_range.numpy()]
            out[f"seconds_{n}_{d}"] = np.array(r.seconds)
            par = r.parallel_history.epochs if r.parallel_history is not None else 0
            out[f"epochs_{n}_{d}"] = np.array([r.series_parallel_history.epochs, par])
        return out

    key = {"u": u, "y": y, "grid": grid, "dt": dt,
           "settings": {k: getattr(s, k) for k in s.__dataclass_fields__}}
    data, cached = disk_cache.load_or_compute("table1_fair", key, compute, depends_on=(__name__,),
                                              libraries=("numpy", "torch", "numba"), folder=cache_folder,
                                              enabled=cache)
    models, fits, sp_fits, seconds, epochs = {}, {}, {}, {}, {}
    for n, d in grid:
        r = data[f"ranges_{n}_{d}"]
        models[n, d] = _network(n, d, s.seed, dt, data[f"theta_{n}_{d}"], r[:2], r[2:])
        r = data[f"sp_ranges_{n}_{d}"]
        sp = _network(n, d, s.seed, dt, data[f"sp_theta_{n}_{d}"], r[:2], r[2:])
        fits[n, d] = _fits(models[n, d], scored)
        sp_fits[n, d] = _fits(sp, scored)
        seconds[n, d] = float(data[f"seconds_{n}_{d}"])
        epochs[n, d] = tuple(int(e) for e in data[f"epochs_{n}_{d}"])
    return Table1Fair(models=models, fit_percent=fits, series_parallel_fit_percent=sp_fits, seconds=seconds,
                      epochs=epochs, cached=bool(cached))
