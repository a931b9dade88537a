"""NARX training speed: trainlm-style LM vs scipy's MINPACK LM vs full-batch Adam.

Run: ``.venv/bin/python benchmarks/bench_narx.py``. The paper's network (8 neurons, delay 6)
on the training half of the paper record, all three from the same Nguyen-Widrow initial
weights (seed 0), on the same rows (no validation block, so that all three minimise the same
sum of squares):

* ``flexarm.narx.train_lm``: 200 epochs (min_grad 0, so that it runs all of them), with
  torch's threads (all cores) and with one thread (bit-reproducible, as grid_search and
  trained_model run it); the issue's target is <= 5 s. Median of 3 runs each.
* ``scipy.optimize.least_squares(method="lm")`` (MINPACK lmder, QR of J each iteration) with
  the same analytic Jacobian, up to the same number of Jacobian evaluations.
* ``torch.optim.Adam`` on the full batch, given the wall time train_lm took on one thread.

Then the free run over the whole record (68,842 samples; the PID notebook's closed loops
need <= 1 s) and the one-step prediction. Prints medians and ratios.
"""

from __future__ import annotations

import time

import numpy as np
import torch
from _timing import median_time
from scipy.optimize import least_squares

from flexarm import datasets, narx

NEURONS, DELAYS, SEED, EPOCHS = 8, 6, 0, 200
TARGET_S = 5.0



def one_step_mse(model, X, T):
    with torch.no_grad():
        e = T - model(torch.from_numpy(X)).numpy()
    return float(np.mean(e * e))


def main() -> int:
    n_threads = torch.get_num_threads()
    torch.set_num_threads(1)  # scipy's callbacks and Adam: one thread, like train_lm's second run
    rec = datasets.paper_record()
    half = rec.n // 2
    u, y = rec.u[:half], rec.y[:half]
    X, T = narx.regressors(u, y, DELAYS)
    start = narx.NARXModel(NEURONS, DELAYS, SEED)
    start.configure(u, y)
    theta0 = start.get_flat().clone()
    print(f"paper record, first half: {half} samples, {len(T)} rows; {NEURONS} neurons, "
          f"delay {DELAYS}: {start.n_parameters} weights; initial one-step MSE "
          f"{one_step_mse(start, X, T):.3g}")

    def fresh():
        m = narx.NARXModel(NEURONS, DELAYS, SEED)
        m.load_state_dict(start.state_dict())
        return m

    # --- train_lm ----------------------------------------------------------------------
    def run_lm(**kw):
        m = fresh()
        h = narx.train_lm(m, u, y, epochs=EPOCHS, min_grad=0.0, val_fraction=0.0, **kw)
        return m, h

    torch.set_num_threads(n_threads)
    t_lm2, (m_lm2, h_lm2) = median_time(run_lm, 3)  # default threads: torch's (all cores)
    torch.set_num_threads(1)
    t_lm, (m_lm, h_lm) = median_time(lambda: run_lm(threads=1), 3)
    rows = [(f"flexarm.narx.train_lm, {n_threads} threads", t_lm2, h_lm2.epochs, h_lm2.epochs,
             one_step_mse(m_lm2, X, T)),
            ("flexarm.narx.train_lm, 1 thread", t_lm, h_lm.epochs, h_lm.epochs,
             one_step_mse(m_lm, X, T))]

    # --- scipy least_squares(method="lm"), same Jacobian ---------------------------------
    gx, cx, gy, cy = start._scaling()
    Xn = torch.from_numpy(X * gx + cx)
    Tn = T * gy + cy
    n = NEURONS
    counts = {"jac": 0}

    def fun(theta):
        with torch.no_grad():
            yn = narx._forward_n(torch.from_numpy(theta), Xn, n).numpy()
        return (yn - Tn) / gy

    XnT = Xn.T.contiguous()

    def jac(theta):
        counts["jac"] += 1
        with torch.no_grad():
            JT, _ = narx._jacobian_n(torch.from_numpy(theta), Xn, n, XnT)
        return JT.numpy().T / gy

    t0 = time.perf_counter()
    sol = least_squares(fun, theta0.numpy(), jac=jac, method="lm", max_nfev=EPOCHS * 2,
                        xtol=1e-15, ftol=1e-15, gtol=1e-15)
    t_sp = time.perf_counter() - t0
    m_sp = fresh()
    m_sp.set_flat(sol.x)
    rows.append(("scipy least_squares(method='lm')", t_sp, sol.nfev, counts["jac"],
                 one_step_mse(m_sp, X, T)))

    # --- Adam, full batch, the same wall time ---------------------------------------------
    best = None
    for lr in (1e-3, 1e-2):
        m_ad = fresh()
        opt = torch.optim.Adam(m_ad.parameters(), lr=lr)
        Xt, Tt = torch.from_numpy(X), torch.from_numpy(T)
        steps = 0
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < t_lm:
            opt.zero_grad()
            loss = torch.mean((m_ad(Xt) - Tt) ** 2)
            loss.backward()
            opt.step()
            steps += 1
        res = (f"torch.optim.Adam, lr={lr:g}, same time", time.perf_counter() - t0, steps, steps,
               one_step_mse(m_ad, X, T))
        rows.append(res)
        best = res if best is None or res[4] < best[4] else best

    print()
    print(f"{'method':40s} {'time (s)':>9s} {'evals':>6s} {'jacs':>6s} {'train MSE':>11s} "
          f"{'time/LM':>8s}")
    for name, t, nf, nj, e in rows:
        print(f"{name:40s} {t:9.2f} {nf:6d} {nj:6d} {e:11.3g} {t / t_lm:8.2f}")
    per_epoch = t_lm / h_lm.epochs * 1e3
    ok = t_lm2 <= TARGET_S
    print(f"\ntrain_lm: {EPOCHS} epochs in {t_lm2:.2f} s with {n_threads} threads "
          f"({t_lm2 / EPOCHS * 1e3:.1f} ms per epoch), {t_lm:.2f} s with 1 thread "
          f"({per_epoch:.1f} ms); target <= {TARGET_S:g} s: {'met' if ok else 'MISSED'}")
    print(f"MSE ratios to train_lm: scipy {rows[2][4] / rows[1][4]:.3g}, "
          f"best Adam {best[4] / rows[1][4]:.3g}")

    # --- free run and one-step prediction over the whole record ---------------------------
    t_sim, _ = median_time(lambda: m_lm.simulate(rec.u, rec.y[:DELAYS], bound=1e6), 5)
    t_pred, _ = median_time(lambda: m_lm.predict(rec.u, rec.y), 5)
    print(f"free run over {rec.n} samples: {t_sim:.3f} s ({t_sim / rec.n * 1e6:.2f} us per sample; "
          f"target <= 1 s: {'met' if t_sim <= 1.0 else 'MISSED'}); one-step prediction {t_pred:.4f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
