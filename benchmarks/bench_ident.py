"""Identification that simulates, on the FD arm (issue 12): fit, resonances and time per method.

The lab records of `flexarm.experiment.identification_record`: tip deflection, 1 ms sampling,
40 dB SNR, modal damping 0.01, weak stabilising hub PD. Estimation on a 20 s PRBS (seed 0);
validation on a 10 s chirp (seed 1, also used to pick the orders) and a 10 s bang-bang
(seed 2, held out). For each payload (0, 50, 100 g) it prints the order chosen by the
validation free-run fit and by AIC, the free-run fit (%) of ARX, N4SID and OE (started from
N4SID) on both validation records, the one-step fit of ARX beside its free run, the first
three identified resonances against the FD arm's (time discretisation included) and the
exact Euler-Bernoulli ones, and the time of each estimate (one run each: they take seconds).

The peers the issue also asks for (sysidentpy's FROLS and NARXNN) are not installed here.
"""

import time

import numpy as np

from flexarm import experiment, fd, ident, modes
from flexarm.validation import fit_percent

PAYLOADS_G = (0, 50, 100)
ORDERS = (6, 8, 10, 12, 14)
ARX_ORDERS = (2, 4, 6, 8, 10, 12)


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def _fits(model, vals):
    try:
        return [fit_percent(v.y, ident.simulate(model, v.u)) for v in vals]
    except OverflowError:
        return [-np.inf] * len(vals)


def main():
    print(f"{'payload':>7} {'model':>6} {'order':>5} {'fit chirp':>9} {'fit bang':>9} "
          f"{'f1 err%':>8} {'f2 err%':>8} {'f3 err%':>8} {'time s':>7}")
    for grams in PAYLOADS_G:
        kw = dict(payload=grams / 1000)
        est = experiment.identification_record("prbs", 20.0, seed=0, **kw)
        chirp = experiment.identification_record("chirp", 10.0, seed=1, **kw)
        bang = experiment.identification_record("bang_bang", 10.0, seed=2, **kw)
        vals = (chirp, bang)
        f_fd = fd.natural_frequencies(est.params, est.n_segments, 3, dt=est.fd_time_step)
        f_exact = modes.natural_frequencies(est.params, 3)
        sel, t_sel = _timed(lambda e=est, c=chirp: ident.select_order(e.u, e.y, c.u, c.y, e.dt, ORDERS))
        arx_sel = ident.select_order(est.u, est.y, chirp.u, chirp.y, est.dt, ARX_ORDERS, method="arx")
        n = sel.best_fit_order
        n4, t_n4 = _timed(lambda e=est, n=n: ident.n4sid(e.u, e.y, e.dt, n))
        oe, t_oe = _timed(lambda e=est, m=n4: ident.oe(e.u, e.y, e.dt, init=m))
        na = arx_sel.best_fit_order
        arx, t_arx = _timed(lambda e=est, na=na: ident.arx(e.u, e.y, e.dt, na))
        print(f"-- {grams} g: FD resonances {np.round(f_fd, 3)} Hz, exact {np.round(f_exact, 3)} Hz; "
              f"N4SID order by fit {n}, by AIC {sel.best_aic_order} (selection {t_sel:.1f} s); "
              f"ARX order by fit {na}, by AIC {arx_sel.best_aic_order}, by one-step fit "
              f"{arx_sel.best_one_step_order}")
        for name, model, order, t in (("arx", arx, na, t_arx), ("n4sid", n4, n, t_n4), ("oe", oe, n, t_oe)):
            fits = _fits(model, vals)
            fn = ident.resonances(model, max_hz=1.2 * f_fd[-1])[0][:3]
            err = np.full(3, np.nan)
            err[: len(fn)] = (fn / f_fd[: len(fn)] - 1) * 100
            print(f"{grams:>5} g {name:>6} {order:>5} {fits[0]:9.2f} {fits[1]:9.2f} "
                  f"{err[0]:8.3f} {err[1]:8.3f} {err[2]:8.3f} {t:7.2f}")
        if len(fn) == 3:
            gap = (fn / f_exact - 1) * 100
            print(f"{'':>7} {'oe vs exact Euler-Bernoulli:':>30} {gap[0]:8.3f} {gap[1]:8.3f} {gap[2]:8.3f} %")
        row = arx_sel.table.loc[na]
        print(f"{'':>7} ARX({na}) one-step fit on the chirp {row['fit_one_step']:.2f} % "
              f"against its free run {row['fit_free_run']:.2f} %")
        print(sel.table[["n_params", "fit_free_run", "aic", "max_pole_modulus"]].round(3).to_string())


if __name__ == "__main__":
    main()
