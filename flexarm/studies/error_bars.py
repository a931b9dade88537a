"""Do the OE model's error bars hold? Coverage of its 95 % intervals over noise seeds on the FD arm.

Beyond the paper. :func:`flexarm.ident.oe_uncertainty` gives intervals on the natural
frequencies and damping ratios of an OE model from ``sigma^2 (J^T J)^-1``. They mean what
they say when, over many records that differ only in their noise, about 95 % of them hold the
true value. :func:`coverage` makes that experiment on the FD arm: one noise-free lab record
(:func:`flexarm.ident.identification_record`), white noise at ``snr_db`` added with
``n_seeds`` seeds, an OE model per seed, and the share of seeds whose interval holds the
FD arm's own value. The true values are the poles of the FD arm's modal recursion at the
solver's step (:func:`true_modes`), which is what the records are made by.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import fd, ident
from .._checks import check_bool, check_finite_positive, check_int, check_real
from .._progress import bar as progress_bar

__all__ = ["CoverageStudy", "coverage", "true_modes"]


def true_modes(record, n_modes: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies (Hz) and damping ratios of the first ``n_modes`` flexible modes of
    the FD arm that made ``record``, from the poles of its damped leapfrog recursion.

    :func:`flexarm.fd.simulate` advances mode ``j`` by ``(1 + c) eta' = (2 - h^2 lambda) eta -
    (1 - c) eta''`` with ``c = zeta omega_j h`` at the fine step ``h``; its poles ``z`` give
    ``s = ln(z) / h``, the continuous-time mode the sampled record carries (the sampling at
    ``dt = m h`` maps them to ``z^m``, the same ``s``).
    """
    system = fd.assemble(record.params, record.n_segments)
    h = record.fd_step
    n_modes = check_int("n_modes", n_modes, low=1, high=record.n_segments)
    lam = system.eigenvalues[1 : n_modes + 1]
    c = 0.5 * h * system.modal_damping[1 : n_modes + 1]  # zeta omega_j h
    fn, zeta = [], []
    for lj, cj in zip(lam, c, strict=True):
        z = np.roots([1.0 + cj, -(2.0 - h * h * lj), 1.0 - cj])
        s = np.log(z[np.argmax(z.imag)].astype(complex)) / h
        fn.append(abs(s) / (2 * np.pi))
        zeta.append(-s.real / abs(s))
    return np.array(fn), np.array(zeta)


@dataclass(frozen=True)
class CoverageStudy:
    """What :func:`coverage` returns.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per (mode, quantity): the true value, the mean estimate, the mean delta-method
        standard deviation, the scatter (std over the seeds) and ``coverage``, the share of
        seeds whose interval holds the true value.
    estimates : pandas.DataFrame
        Per seed and mode: ``f_n``, ``f_n_low``, ``f_n_high``, ``zeta``, ``zeta_low``,
        ``zeta_high``.
    level : float
        Confidence level of the intervals.
    n_seeds : int
    order : int
        State dimension of the OE models.
    sigma_ratio : float
        Mean ratio of the residual's standard deviation to the added noise's: near 1 when the
        model order leaves nothing but noise (the covariance formula assumes it).
    """

    table: object
    estimates: object
    level: float
    n_seeds: int
    order: int
    sigma_ratio: float


def _one(u, y_clean, noise_std, seed, dt, init, max_nfev, level, fn_true):
    y = y_clean + noise_std * np.random.default_rng(seed).standard_normal(len(y_clean))
    model = ident.oe(u, y, dt, init=init, max_nfev=max_nfev)
    unc = ident.oe_uncertainty(model, u, y)
    modes = unc.modes(level)
    rows = []
    for k, f in enumerate(fn_true):
        row = modes.iloc[int(np.argmin(np.abs(modes["f_n"].to_numpy() - f)))]
        rows.append(
            {
                "seed": seed,
                "mode": k + 1,
                **{
                    c: float(row[c])
                    for c in (
                        "f_n",
                        "f_n_low",
                        "f_n_high",
                        "zeta",
                        "zeta_low",
                        "zeta_high",
                        "f_n_std",
                        "zeta_std",
                    )
                },
            }
        )
    return rows, unc.sigma / noise_std


def coverage(
    *,
    n_seeds: int = 40,
    duration: float = 5.0,
    order: int = 14,
    snr_db: float = 40.0,
    level: float = 0.95,
    max_nfev: int = 30,
    n_modes: int = 3,
    n_jobs: int = 2,
    progress: bool = True,
) -> CoverageStudy:
    """The coverage of the OE model's intervals on the modes over noise seeds (see the module
    docstring).

    Parameters
    ----------
    n_seeds : int
        Noise seeds (>= 2); seed ``k`` is ``numpy.random.default_rng(1000 + k)``.
    duration : float
        Length (s) of the PRBS record at 1 ms (the unloaded arm of notebook 09).
    order : int
        State dimension of the OE models: 14 leaves a residual at the noise level (the
        covariance assumes the model holds the system; at order 6 the unmodelled anti-alias
        filter and higher modes leave a residual 4.6 times the noise and the intervals miss).
    snr_db : float
        Output signal-to-noise ratio (dB).
    level : float
        Confidence level, in (0, 1).
    max_nfev : int
        Residual evaluations of each OE fit, started from the OE model of an extra seed
        (999): the start only speeds the search, each seed's optimum is its own.
    n_modes : int
        Flexible modes checked.
    n_jobs : int
        joblib workers (processes).
    progress : bool
        Show a tqdm text bar over the seeds.

    Returns
    -------
    CoverageStudy
    """
    import pandas as pd
    from joblib import Parallel, delayed

    n_seeds = check_int("n_seeds", n_seeds, low=2)
    duration = check_finite_positive("duration", duration)
    order = check_int("order", order, low=2)
    snr_db = check_real("snr_db", snr_db)
    level = check_real("level", level, low=0.0, high=1.0, low_open=True, high_open=True)
    max_nfev = check_int("max_nfev", max_nfev, low=1)
    n_jobs = check_int("n_jobs", n_jobs, low=1)
    progress = check_bool("progress", progress)
    rec = ident.identification_record("prbs", duration, snr_db=math.inf, seed=0)
    u, y_clean = np.asarray(rec.u), np.asarray(rec.y_clean)
    noise_std = float(np.std(y_clean)) * 10 ** (-snr_db / 20)
    fn_true, zeta_true = true_modes(rec, n_modes)
    y0 = y_clean + noise_std * np.random.default_rng(999).standard_normal(len(u))
    init = ident.oe(u, y0, rec.dt, order, max_nfev=200)
    seeds = [1000 + k for k in range(n_seeds)]
    jobs = (delayed(_one)(u, y_clean, noise_std, s, rec.dt, init, max_nfev, level, fn_true) for s in seeds)
    out = Parallel(n_jobs=n_jobs, return_as="generator")(jobs)
    with progress_bar(progress, n_seeds, "coverage seeds") as bar:
        results = []
        for r in out:
            results.append(r)
            bar.update()
    est = pd.DataFrame([r for rows, _ in results for r in rows])
    summary = []
    for k in range(n_modes):
        e = est[est["mode"] == k + 1]
        for q, true in (("f_n", fn_true[k]), ("zeta", zeta_true[k])):
            held = (e[f"{q}_low"] <= true) & (true <= e[f"{q}_high"])
            summary.append(
                {
                    "mode": k + 1,
                    "quantity": q,
                    "true": true,
                    "mean_estimate": e[q].mean(),
                    "mean_std": e[f"{q}_std"].mean(),
                    "scatter": e[q].std(ddof=1),
                    "coverage": float(held.mean()),
                }
            )
    return CoverageStudy(
        table=pd.DataFrame(summary).set_index(["mode", "quantity"]),
        estimates=est,
        level=level,
        n_seeds=n_seeds,
        order=order,
        sigma_ratio=float(np.mean([r for _, r in results])),
    )
