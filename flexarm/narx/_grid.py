"""Table 1 of the paper: the NARX grid search, and the cached network of its configuration.

:func:`grid_search` trains every (neurons, delays) network of the grid from several seeds by
:func:`flexarm.narx.train_lm` and keeps the best; it runs on joblib, in worker processes, in
this process, or on a ``dask.distributed`` cluster (``backend="dask"``). :func:`trained_model`
is the paper's 8 x 6 network, trained once and cached on disk, that the other notebooks load.
Both are re-exported by :mod:`flexarm.narx`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
import torch

from .. import cache as disk_cache
from .._checks import as_signal, check_bool, check_finite_positive, check_int, check_int_list, same_length
from .._progress import bar as progress_bar
from ..errors import DivergenceError
from ..narx_kernel import check_delays, regressors
from ._model import TRAINED_SEED, LMHistory, NARXModel, deterministic_torch, torch_threads
from ._training import LMOptions, train_lm

__all__ = ["GridResult", "grid_search", "trained_model"]


@dataclass(frozen=True)
class GridResult:
    """What :func:`grid_search` returns.

    ``mse`` is the one-step-ahead MSE over every regressor row of the training record (the
    training and validation blocks together): the "training MSE" of Table 1.

    Attributes
    ----------
    runs : pandas.DataFrame
        One row per (neurons, delays, seed) run: ``mse``, the best training- and
        validation-block MSE (``perf``, ``vperf``), ``epochs``, ``best_epoch``, ``stop``,
        ``seconds`` (and the free-run columns, when asked for).
    table : pandas.DataFrame
        The best ``mse`` of the restarts, neurons (rows) x delays (columns): Table 1.
    seeds : pandas.DataFrame
        The seed that gave each entry of ``table``.
    best : dict
        The row of ``runs`` with the smallest ``mse``.
    options : LMOptions
        The LM options every run used.
    seconds : float
        Wall time of the whole grid.
    """

    runs: object
    table: object
    seeds: object
    best: dict
    options: LMOptions
    seconds: float


def _grid_task(neurons, delays, seed, u, y, opts, free_run):
    """One run of the grid (in a worker or in this process): train and score one network,
    with ``opts.threads`` torch threads, restored afterwards."""
    model = NARXModel(neurons, delays, seed)
    hist = train_lm(model, u, y, opts)
    X, T = regressors(u, y, delays)
    with torch_threads(opts.threads), torch.no_grad():
        e = T - model(torch.from_numpy(X)).numpy()
    out = {
        "neurons": neurons, "delays": delays, "seed": seed, "mse": float(np.mean(e * e)),
        "perf": hist.best_perf, "vperf": hist.best_vperf, "epochs": hist.epochs,
        "best_epoch": hist.best_epoch, "stop": hist.stop, "seconds": hist.seconds,
    }
    if free_run is not None:
        uf, yf = free_run
        try:
            ys = model.simulate(uf, yf[:delays])
            out["mse_free_run"], out["free_run"] = float(np.mean((yf - ys) ** 2)), "ok"
        except DivergenceError as exc:
            out["mse_free_run"], out["free_run"] = math.inf, f"diverged at sample {exc.sample}"
    return out


def grid_search(
    u,
    y,
    neurons=(2, 4, 6, 8, 10),
    delays=(2, 4, 6, 8, 10),
    *,
    restarts: int = 3,
    seed: int = 0,
    options: LMOptions | None = None,
    free_run=None,
    n_jobs: int = 2,
    backend: str | None = None,
    progress: bool = True,
    **overrides,
) -> GridResult:
    """Table 1: train every (neurons, delays) network from ``restarts`` seeds; keep the best.

    Parameters
    ----------
    u, y : array_like
        The training record (the first half of the paper's record).
    neurons, delays : iterable of int
        The grid (the paper's: 2, 4, 6, 8, 10 for both).
    restarts : int
        Seeds ``seed, seed + 1, .. seed + restarts - 1`` per configuration, >= 1.
    seed : int
        The first seed, >= 0.
    options : LMOptions, optional
        LM options for every run; ``**overrides`` replace single fields (e.g. ``epochs``).
    free_run : (u, y), optional
        A record (e.g. the whole one) on which to score each network's free run too: adds
        the columns ``mse_free_run`` (``inf`` when it diverged) and ``free_run`` (``"ok"``
        or ``"diverged at sample k"``) to ``runs``.
    n_jobs : int
        Concurrent runs (joblib workers), >= 1, or -1 for as many as the backend has cores;
        each run trains with one torch thread, so that it is bit-reproducible whatever the
        number of workers. 1 without a ``backend`` runs in this process.
    backend : str, optional
        The joblib backend (set by ``joblib.parallel_config``); default joblib's (``loky``
        worker processes, unless an enclosing ``joblib.parallel_config`` says otherwise).
        ``"dask"`` runs the grid on the ``dask.distributed`` cluster of the current
        ``Client``, where ``n_jobs`` is ignored: every worker thread of the cluster takes
        runs.
    progress : bool
        Show a tqdm text bar over the runs (each run's training shows none).

    Returns
    -------
    GridResult

    Raises
    ------
    ValueError
        For bad records, grid values, options or counts.
    """
    import pandas as pd
    from joblib import Parallel, delayed, parallel_config

    opts = LMOptions.resolve(options, **overrides)
    opts = dataclasses.replace(opts, threads=1)
    u = as_signal("u", u)
    y = as_signal("y", y)
    same_length(u=u, y=y)
    neurons = check_int_list("neurons", neurons, low=1)
    delays = [check_delays(d, len(y)) for d in check_int_list("delays", delays, low=1)]
    restarts = check_int("restarts", restarts, low=1)
    progress = check_bool("progress", progress)
    if free_run is not None:
        if isinstance(free_run, str | bytes) or not hasattr(free_run, "__len__") or len(free_run) != 2:
            raise ValueError(f"free_run must be a pair (u, y) of records or None, got {free_run!r:.60}")
        uf, yf = (as_signal(name, v) for name, v in zip(("free_run u", "free_run y"), free_run,
                                                          strict=True))
        same_length(**{"free_run u": uf, "free_run y": yf})
        free_run = (uf, yf)
    seed = check_int("seed", seed, low=0)
    n_jobs = check_int("n_jobs", n_jobs)
    if not (n_jobs >= 1 or n_jobs == -1):
        raise ValueError(f"n_jobs must be an integer >= 1 or -1, got {n_jobs}")
    if backend is not None and not isinstance(backend, str):
        raise ValueError(f"backend must be a joblib backend name or None, got {backend!r}")
    tasks = [(n, d, seed + k) for n in neurons for d in delays for k in range(restarts)]
    # the largest networks first, so that the workers finish together
    tasks.sort(key=lambda t: -(2 * t[1] * t[0] + 2 * t[0] + 1) ** 2)
    t0 = time.perf_counter()
    out = []
    with progress_bar(progress, len(tasks), "NARX grid") as bar:
        if n_jobs == 1 and backend is None:
            for task in tasks:
                out.append(_grid_task(*task, u, y, opts, free_run))
                bar.update()
        else:
            # parallel_config, not Parallel(backend=...): it registers "dask" on first use
            config = contextlib.nullcontext() if backend is None else parallel_config(backend)
            with config:
                run = Parallel(n_jobs=n_jobs, return_as="generator_unordered")
                for res in run(delayed(_grid_task)(*task, u, y, opts, free_run) for task in tasks):
                    out.append(res)
                    bar.update()
    runs = pd.DataFrame(out).sort_values(["neurons", "delays", "seed"]).reset_index(drop=True)
    best_rows = runs.loc[runs.groupby(["neurons", "delays"])["mse"].idxmin()]
    table = best_rows.pivot(index="neurons", columns="delays", values="mse")
    seeds = best_rows.pivot(index="neurons", columns="delays", values="seed")
    best = runs.loc[runs["mse"].idxmin()].to_dict()
    return GridResult(runs=runs, table=table, seeds=seeds, best=best, options=opts,
                      seconds=time.perf_counter() - t0)


# --- the cached network of the paper's configuration ---------------------------------------


def _to_arrays(model: NARXModel) -> dict:
    """A trained network as the arrays of a cache file: its state dict and its history."""
    out = {k: v.detach().numpy().copy() for k, v in model.state_dict().items()}
    for f in dataclasses.fields(LMHistory):
        v = getattr(model.history, f.name)
        if v is not None:
            out[f"history_{f.name}"] = np.asarray(v)
    return out


def _from_arrays(data: dict, neurons: int, delays: int, seed: int, dt: float) -> NARXModel:
    model = NARXModel(neurons, delays, seed, dt=dt)
    want = {k: tuple(v.shape) for k, v in model.state_dict().items()}
    if {k: tuple(data[k].shape) for k in want if k in data} != want:
        raise ValueError(f"the cached weights are not those of a {neurons} x {delays} network")
    model.load_state_dict({k: torch.from_numpy(np.array(data[k])) for k in want})
    kw = {}
    for f in dataclasses.fields(LMHistory):
        a = data.get(f"history_{f.name}")
        if a is not None:
            kw[f.name] = a.copy() if a.ndim else a.item()
    kw["epoch"], kw["val_fail"] = kw["epoch"].astype(int), kw["val_fail"].astype(int)
    model.history = LMHistory(**kw)
    return model


def trained_model(
    neurons: int = 8,
    delays: int = 6,
    seed: int = TRAINED_SEED,
    *,
    record=None,
    options: LMOptions | None = None,
    cache: bool = True,
    progress: bool = True,
    **overrides,
) -> NARXModel:
    """The notebook-03 network, trained on the first half of the record; cached on disk.

    Retrains deterministically from ``seed`` (full ``trainlm`` defaults unless ``options``
    say otherwise; one torch thread, as :func:`grid_search`, so that the network is
    bit-identical to the grid's run of the same seed, and torch's deterministic algorithms:
    :func:`deterministic_torch`, which restores the caller's settings afterwards, so that the
    network does not depend on them) the first time, then loads it from
    the disk cache (:func:`flexarm.cache.load_or_compute`), keyed by the record, ``neurons``,
    ``delays``, ``seed``, the LM options, the torch version and the source of every flexarm
    module the training runs through; so any notebook can call it in a fresh clone.

    Parameters
    ----------
    neurons, delays, seed : int
        The network (default: the paper's 8 neurons and delay 6, the seed of notebook 03).
    record : PaperRecord, optional
        Default :func:`flexarm.datasets.paper_record`; its first ``n // 2`` samples train.
    options : LMOptions, optional
        LM options; ``**overrides`` replace single fields.
    cache : bool
        Read and write the disk cache (False: always retrain, write nothing).
    progress : bool
        Show a tqdm text bar over the epochs while it trains (:func:`train_lm`); a network
        loaded from the cache shows none.

    Returns
    -------
    NARXModel
        Trained; ``model.history`` holds its :class:`LMHistory`.
    """
    from ..datasets import paper_record

    opts = dataclasses.replace(LMOptions.resolve(options, **overrides), threads=1)  # as grid_search
    rec = record if record is not None else paper_record()
    if not all(hasattr(rec, a) for a in ("u", "y", "dt")):
        raise ValueError(
            "record must be a PaperRecord or IdentificationRecord (with u, y and dt), "
            f"got {type(rec).__name__}"
        )
    u_all, y_all = as_signal("record.u", rec.u, min_length=4), as_signal("record.y", rec.y, min_length=4)
    same_length(**{"record.u": u_all, "record.y": y_all})
    dt = check_finite_positive("record.dt", rec.dt)
    half = len(u_all) // 2
    u, y = np.asarray(rec.u[:half]), np.asarray(rec.y[:half])
    neurons = check_int("neurons", neurons, low=1)
    delays = check_delays(delays, half)
    seed = check_int("seed", seed, low=0)
    cache = check_bool("cache", cache)
    progress = check_bool("progress", progress)
    key = {"neurons": neurons, "delays": delays, "seed": seed, "options": dataclasses.asdict(opts),
           "u": u, "y": y}

    def train():
        with deterministic_torch(opts.threads):
            model = NARXModel(neurons, delays, seed, dt=dt)
            train_lm(model, u, y, opts, progress=progress)
        return _to_arrays(model)

    history = [f"history_{f.name}" for f in dataclasses.fields(LMHistory)]  # vperf: NaN without validation
    data, _ = disk_cache.load_or_compute(f"narx_{neurons}x{delays}_seed{seed}", key, train,
                                         depends_on=(__name__,), libraries=("numpy", "torch"),
                                         nonfinite=history, enabled=cache)
    return _from_arrays(data, neurons, delays, seed, dt)
