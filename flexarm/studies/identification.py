"""Notebook 09's identification study: records, ARX/N4SID/OE/NARX models, fits and resonances.

Beyond the paper. For each payload, :func:`payload_study` makes the lab records of
:func:`flexarm.ident.identification_record` (a PRBS to estimate on; a chirp and the
bang-bang, other seeds, to validate on), chooses the orders of ARX and N4SID by the
free-run fit on the first validation record (AIC and, for ARX, the one-step verdict beside
it: :func:`flexarm.ident.select_order`), refines the best N4SID model into the output-error
model (:func:`flexarm.ident.oe`), trains a series-parallel NARX network on the same
estimation record (:func:`flexarm.narx.train_lm` on the record normalised to [-1, 1], as the
paper's, then ``mapminmax`` of :class:`flexarm.narx.NARXModel` scaled back to SI units),
trains the same network on in parallel mode from those weights (``mode="parallel"``: LM on
its free-run error, the NARX counterpart of OE), and scores every model by its free run on
each validation record
(:func:`flexarm.validation.fit_percent`). The resonances of the linear models sit beside the
FD arm's (:func:`flexarm.fd.natural_frequencies`, at the solver's step) and the exact
Euler-Bernoulli ones (:func:`flexarm.modes.natural_frequencies`).

The estimated models are cached on disk by :func:`flexarm.cache.load_or_compute`, keyed by
every setting, the payload and the source of this module and of every flexarm module it
imports (the FD arm, the records, the estimators, the network); the records, fits and
resonances are recomputed from them (a fraction of a second), so a cached study is the same
study.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import cache as disk_cache
from .. import fd, ident, modes
from .._checks import check_bool, check_choice, check_finite_positive, check_instance, check_int
from .._progress import bar as progress_bar
from ..arx import ARXModel
from ..errors import DivergenceError
from ..validation import fit_percent

__all__ = ["MODELS", "PayloadStudy", "StudySettings", "payload_study"]

#: The models of a study, in the order they are shown.
MODELS = ("arx", "n4sid", "oe", "narx", "narx_parallel")


@dataclass(frozen=True)
class StudySettings:
    """What a study does; every field enters the cache key.

    Notebook 09's defaults are chosen for its 90 s budget on a two-core machine (see its
    "Choices" section): 10 s to estimate on, 5 s per validation record.
    """

    estimation: tuple = ("prbs", 10.0, 0)  # (excitation, duration s, seed) to estimate on
    validation: tuple = (("chirp", 5.0, 1), ("bang_bang", 5.0, 2))  # the first one picks orders
    dt: float = 1e-3  # sensor and stabiliser sampling period (s)
    snr_db: float = 40.0  # output signal-to-noise ratio (dB)
    damping_ratio: float = 0.01  # modal damping ratio of every flexible mode
    output: str = "tip_deflection"  # one of flexarm.ident.RECORD_OUTPUTS
    orders: tuple = (6, 8, 10, 12, 16, 20, 24)  # N4SID state dimensions tried
    arx_orders: tuple = (2, 4, 6, 8, 10, 12)  # ARX na = nb tried
    fit_tolerance: float = 0.05  # points of fit within which orders tie (the lowest wins)
    oe_max_nfev: int = 20  # residual evaluations of the OE optimiser
    narx_neurons: int = 6  # hidden tanh neurons of the NARX network
    narx_delays: int = 4  # delays on y and u
    narx_epochs: int = 30  # LM epochs (series-parallel)
    narx_seed: int = 0  # Nguyen-Widrow seed
    narx_parallel_epochs: int = 30  # LM epochs in parallel mode, from the series-parallel weights
    narx_parallel_chunk: int | None = None  # free runs of this many samples (None: one per block)

    def validated(self) -> StudySettings:
        """Return self after checking the fields (ValueError naming the field)."""
        for name, (kind, duration, seed) in [("estimation", self.estimation), *(
                (f"validation[{k}]", v) for k, v in enumerate(self.validation))]:
            check_choice(f"{name} excitation", kind, ident.EXCITATIONS)
            check_finite_positive(f"{name} duration", duration)
            check_int(f"{name} seed", seed, low=0)
        if not self.validation:
            raise ValueError("validation must hold at least one record, got none")
        if not self.orders or not self.arx_orders:
            raise ValueError("orders and arx_orders must each hold at least one order")
        for name in ("oe_max_nfev", "narx_neurons", "narx_delays", "narx_epochs", "narx_parallel_epochs"):
            check_int(name, getattr(self, name), low=1)
        if self.narx_parallel_chunk is not None:
            check_int("narx_parallel_chunk", self.narx_parallel_chunk, low=1)
        check_int("narx_seed", self.narx_seed, low=0)
        check_finite_positive("fit_tolerance", self.fit_tolerance, allow_zero=True)
        return self

    def key(self, payload: float) -> dict:
        """The inputs of a study: every field and the payload (kg); the cache's key."""
        return {"payload": float(payload), **{k: getattr(self, k) for k in self.__dataclass_fields__}}


@dataclass(frozen=True)
class PayloadStudy:
    """What :func:`payload_study` returns for one payload.

    Attributes
    ----------
    payload : float
        Tip mass (kg).
    settings : StudySettings
    estimation : flexarm.ident.IdentificationRecord
        The record the models are estimated on.
    validation : dict
        Excitation name -> validation record.
    models : dict
        ``"arx"`` (:class:`flexarm.arx.ARXModel`), ``"n4sid"``, ``"oe"``
        (:class:`control.StateSpace`), ``"narx"`` (:class:`flexarm.narx.NARXModel`, trained
        series-parallel) and ``"narx_parallel"`` (the same network trained on from those
        weights in parallel mode, on its free-run error), all in SI units (torque in N m to
        the output).
    orders : dict
        Model name -> order (ARX ``na = nb``, state dimension, NARX delays).
    arx_selection, n4sid_selection : pandas.DataFrame
        :attr:`flexarm.ident.OrderSelection.table` of each (fits on the first validation
        record from the estimated and the zero start, AIC on the estimation record); the
        order chosen is the lowest within ``settings.fit_tolerance`` points of the best fit
        among the stable models.
    arx_aic_order, n4sid_aic_order, arx_one_step_order : int
        The orders AIC and (ARX) the one-step fit would choose.
    fit : dict
        Model name -> validation name -> free-run fit (%) as :func:`flexarm.ident.compare`
        computes it by default, from the least-squares initial state (the linear models; the
        NARX networks have no state to estimate and run from rest); ``-inf`` for a free run
        that diverged.
    fit_zero_start : dict
        The same from rest, for every model (each validation record is its own experiment
        from rest, so this is its true start).
    fit_noise_free : dict
        The same runs as ``fit`` (the same starts) scored against the validation record's
        noise-free output ``y_clean``: at 40 dB every good model's measured fit sits at the
        noise ceiling, about 99 %, while this one still tells them apart.
    estimation_fit : dict
        Model name -> free-run fit (%) on the estimation record (``-inf``: diverged): what
        parallel-mode training minimises, beside the held-out ``fit``.
    one_step_fit : dict
        ``"arx"``, ``"narx"`` and ``"narx_parallel"`` -> validation name -> one-step fit (%).
    resonances : dict
        Linear model name -> its first three resonances (Hz; NaN where it has fewer).
    fd_resonances, exact_resonances : numpy.ndarray
        The FD arm's first three natural frequencies (at its time step) and the exact
        Euler-Bernoulli ones (Hz).
    seconds : dict
        Model name -> wall time of its estimate (s), as measured when it was computed
        (cached with the models); not a stable number.
    cached : bool
        Whether the models came from the disk cache.
    """

    payload: float
    settings: StudySettings
    estimation: object
    validation: dict
    models: dict
    orders: dict
    arx_selection: object
    n4sid_selection: object
    arx_aic_order: int
    n4sid_aic_order: int
    arx_one_step_order: int
    fit: dict
    fit_zero_start: dict
    fit_noise_free: dict
    estimation_fit: dict
    one_step_fit: dict
    resonances: dict
    fd_resonances: np.ndarray
    exact_resonances: np.ndarray
    seconds: dict
    cached: bool

    def resonance_error_percent(self, name: str, reference: str = "fd") -> np.ndarray:
        """Relative error (%) of model ``name``'s first three resonances against the FD arm
        (``reference="fd"``) or the exact Euler-Bernoulli modes (``"exact"``)."""
        if reference not in ("fd", "exact"):
            raise ValueError(f"reference must be 'fd' or 'exact', got {reference!r}")
        ref = self.fd_resonances if reference == "fd" else self.exact_resonances
        return (self.resonances[name] / ref - 1.0) * 100.0


def _records(payload, s: StudySettings):
    kw = dict(dt=s.dt, snr_db=s.snr_db, payload=payload,
              damping_ratio=s.damping_ratio, output=s.output)
    kind, duration, seed = s.estimation
    est = ident.identification_record(kind, duration, seed=seed, **kw)
    val = {k: ident.identification_record(k, d, seed=sd, **kw) for k, d, sd in s.validation}
    return est, val


def _free_run(model, u):
    try:
        return model.simulate(u) if not hasattr(model, "A") else ident.free_run(model, u)
    except (DivergenceError, OverflowError):
        return None


def _estimated_fit(model, rec):
    try:
        return ident.compare(model, rec.u, rec.y).fit
    except (DivergenceError, OverflowError):
        return -math.inf


def _noise_free_fit(model, rec, linear: bool) -> float:
    """The fit of ``fit``'s run (estimated start for a linear model, from rest for a network)
    against ``rec.y_clean``; ``-inf`` for a run that diverged."""
    if linear:
        try:
            y_sim = ident.compare(model, rec.u, rec.y).y_sim
        except (DivergenceError, OverflowError):
            return -math.inf
    else:
        y_sim = _free_run(model, rec.u)
        if y_sim is None:
            return -math.inf
    return fit_percent(rec.y_clean, y_sim)


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


_TABLE_COLUMNS = ("n_params", "fit_free_run", "fit_zero_start", "fit_one_step", "aic", "max_pole_modulus")
#: The models whose free run :func:`flexarm.ident.compare` starts from an estimated state.
_LINEAR = ("arx", "n4sid", "oe")


#: The estimation's steps, in order: one step of :func:`payload_study`'s progress bar each.
_STEPS = ("ARX orders", "N4SID orders", "OE", "NARX", "NARX parallel")


def _estimate(est, val, s: StudySettings, bar) -> dict:
    """Every model, as the arrays the cache stores; ``bar`` (a tqdm bar of :data:`_STEPS`)
    advances after each step."""

    from ..narx import NARXModel, deterministic_torch, train_lm

    def step(fn):
        out = _timed(fn)
        bar.update()
        return out

    first = next(iter(val.values()))
    common = (est.u, est.y, first.u, first.y)
    # select_order's default start: the initial state estimated, as MATLAB's compare (each
    # validation record here is its own experiment from rest, and the zero start is beside it)
    arx_sel, t_arx_sel = step(lambda: ident.select_order(*common, dt=est.dt, orders=s.arx_orders,
                                                         method="arx", tolerance=s.fit_tolerance))
    n4_sel, t_n4 = step(lambda: ident.select_order(*common, dt=est.dt, orders=s.orders,
                                                   method="n4sid", tolerance=s.fit_tolerance))
    n4 = n4_sel.best
    oe, t_oe = step(lambda: ident.oe(est.u, est.y, est.dt, init=n4, max_nfev=s.oe_max_nfev))
    arx = arx_sel.best
    # trained on the record normalised to [-1, 1] as the paper's (flexarm.datasets.PaperRecord):
    # trainlm's stopping rules (min_grad) are in the output's units, and millimetres in metres
    # would stop it at once; then mapminmax's ranges are scaled back, so that the network
    # takes the torque in N m and returns metres with the same weights
    su, sy = float(np.max(np.abs(est.u))), float(np.max(np.abs(est.y)))
    # one thread and torch's deterministic algorithms, as narx.trained_model: the weights do not
    # depend on the caller's torch settings (restored afterwards)
    with deterministic_torch(1):
        narx = NARXModel(s.narx_neurons, s.narx_delays, seed=s.narx_seed)
        _, t_narx = step(lambda: train_lm(narx, est.u / su, est.y / sy, epochs=s.narx_epochs, threads=1))
        theta_sp = narx.get_flat().numpy().copy()
        # parallel mode from the series-parallel weights: LM on the free-run error (same record,
        # same normalisation, same validation block and stopping rules)
        _, t_par = step(lambda: train_lm(narx, est.u / su, est.y / sy, epochs=s.narx_parallel_epochs,
                                         threads=1, mode="parallel", chunk=s.narx_parallel_chunk))
        theta_par = narx.get_flat().numpy().copy()
    narx = narx.rescaled(su, sy)
    out = {
        "arx_a": arx.a, "arx_b": arx.b,
        "narx_theta": theta_sp, "narx_parallel_theta": theta_par,
        "narx_u_range": narx.u_range.numpy(), "narx_y_range": narx.y_range.numpy(),
        "orders": np.array([arx_sel.best_order, n4_sel.best_order]),
        "aic_orders": np.array([arx_sel.best_by["aic"], n4_sel.best_by["aic"]]),
        "one_step_order": np.array(arx_sel.best_by["fit_one_step"]),
        "seconds": np.array([t_arx_sel, t_n4, t_oe, t_narx, t_par]),
    }
    for name, sys in (("n4sid", n4), ("oe", oe)):
        for m in "ABCD":
            out[f"{name}_{m}"] = np.asarray(getattr(sys, m), dtype=float)
    for tag, sel in (("arx", arx_sel), ("n4sid", n4_sel)):
        out[f"{tag}_table_order"] = np.asarray(sel.table.index, dtype=np.int64)
        for col in _TABLE_COLUMNS:
            out[f"{tag}_table_{col}"] = sel.table[col].to_numpy(dtype=float)
        out[f"{tag}_table_free_run"] = sel.table["free_run"].to_numpy(dtype=str)
    return out


def payload_study(payload: float, settings: StudySettings | None = None, *, cache: bool = True,
                  cache_folder: str | Path | None = None, progress: bool = True) -> PayloadStudy:
    """The identification study for one payload (see the module docstring).

    Parameters
    ----------
    payload : float
        Tip mass (kg), >= 0.
    settings : StudySettings, optional
        Default :class:`StudySettings` (notebook 09's).
    cache : bool
        Read the models from, and write them to, the disk cache
        (:func:`flexarm.cache.load_or_compute`; a refused file is named in a warning and
        recomputed).
    cache_folder : str or Path, optional
        Default :data:`flexarm.paths.CACHE`.
    progress : bool
        Show a tqdm text bar over the estimation's five steps (ARX and N4SID orders, OE, the
        two NARX trainings) while it computes; a study loaded from the cache shows none.

    Returns
    -------
    PayloadStudy

    Raises
    ------
    ValueError
        For a bad payload or settings (naming the field).
    """
    import control
    import pandas as pd

    from ..narx import NARXModel

    payload = check_finite_positive("payload", payload, allow_zero=True)
    s = check_instance("settings", settings if settings is not None else StudySettings(), StudySettings)
    s = s.validated()
    cache = check_bool("cache", cache)
    progress = check_bool("progress", progress)
    est, val = _records(payload, s)

    def estimate():
        with progress_bar(progress, len(_STEPS), f"identification at {payload * 1000:g} g") as bar:
            return _estimate(est, val, s, bar)

    nonfinite = [f"{tag}_table_{col}" for tag in ("arx", "n4sid") for col in _TABLE_COLUMNS]
    data, cached = disk_cache.load_or_compute(
        "ident_study", s.key(payload), estimate, depends_on=(__name__,),
        libraries=("numpy", "scipy", "control", "torch"), nonfinite=nonfinite,
        folder=cache_folder, enabled=cache)
    dt = est.dt

    networks = {}
    for name in ("narx", "narx_parallel"):
        net = NARXModel(s.narx_neurons, s.narx_delays, seed=s.narx_seed)
        net.set_flat(data[f"{name}_theta"])
        net.set_ranges(data["narx_u_range"], data["narx_y_range"])
        networks[name] = net
    models = {
        "arx": ARXModel(data["arx_a"], data["arx_b"], dt),
        **{name: control.ss(*(data[f"{name}_{m}"] for m in "ABCD"), dt) for name in ("n4sid", "oe")},
        **networks,
    }
    tables = {}
    for tag in ("arx", "n4sid"):
        frame = pd.DataFrame({col: data[f"{tag}_table_{col}"] for col in _TABLE_COLUMNS},
                             index=pd.Index(data[f"{tag}_table_order"], name="order"))
        frame["n_params"] = frame["n_params"].astype(int)
        frame["free_run"] = data[f"{tag}_table_free_run"].astype(object)
        tables[tag] = frame
    fit, fit_zero, fit_clean, one_step = {}, {}, {}, {"arx": {}, "narx": {}, "narx_parallel": {}}
    estimation_fit = {}
    for name, model in models.items():
        y_est = _free_run(model, est.u)
        estimation_fit[name] = -math.inf if y_est is None else fit_percent(est.y, y_est)
        fit[name], fit_zero[name], fit_clean[name] = {}, {}, {}
        for vname, rec in val.items():
            y_sim = _free_run(model, rec.u)
            fit_zero[name][vname] = -math.inf if y_sim is None else fit_percent(rec.y, y_sim)
            fit[name][vname] = _estimated_fit(model, rec) if name in _LINEAR else fit_zero[name][vname]
            fit_clean[name][vname] = _noise_free_fit(model, rec, name in _LINEAR)
            if name in one_step:
                one_step[name][vname] = fit_percent(rec.y, model.predict(rec.u, rec.y))
    f_fd = fd.natural_frequencies(est.params, est.n_segments, 3, fd_step=est.fd_step)
    f_exact = modes.natural_frequencies(est.params, 3)
    res = {}
    for name in ("arx", "n4sid", "oe"):
        fn = ident.resonances(models[name], max_hz=0.5 / dt)[0][:3]
        res[name] = np.r_[fn, np.full(3 - len(fn), np.nan)]
    orders, aic_orders = data["orders"], data["aic_orders"]
    return PayloadStudy(
        payload=payload, settings=s, estimation=est, validation=val, models=models,
        orders={"arx": int(orders[0]), "n4sid": int(orders[1]), "oe": int(orders[1]),
                "narx": s.narx_delays, "narx_parallel": s.narx_delays},
        arx_selection=tables["arx"], n4sid_selection=tables["n4sid"],
        arx_aic_order=int(aic_orders[0]), n4sid_aic_order=int(aic_orders[1]),
        arx_one_step_order=int(data["one_step_order"]), fit=fit, fit_zero_start=fit_zero,
        fit_noise_free=fit_clean,
        estimation_fit=estimation_fit,
        one_step_fit=one_step,
        resonances=res, fd_resonances=np.asarray(f_fd, dtype=float),
        exact_resonances=np.asarray(f_exact, dtype=float),
        seconds=dict(zip(MODELS, data["seconds"].tolist(), strict=True)),
        cached=bool(cached),
    )
