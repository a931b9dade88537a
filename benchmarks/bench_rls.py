"""RLS speed on the training half of the paper record: blocked rls vs per-sample loop vs padasip.

Run: ``.venv/bin/python benchmarks/bench_rls.py`` (needs ``benchmarks/requirements.txt``).
Prints the median of several runs of each, their ratios, the order sweep of Section 3.1.2,
and checks that the three implementations give the same parameters.
"""

from __future__ import annotations

import sys
from fractions import Fraction

import numpy as np
from _timing import median_time

from flexarm import arx, datasets

ORDER = 2
P0 = 1e6
REPEATS = {"fast": 21, "slow": 3}
TARGETS = {"rls order 2": 0.05, "order sweep 1..10": 2.0}



def exact_theta(Phi, target, p0):
    """The RLS estimate (forgetting 1, theta0 = 0) in exact rational arithmetic."""
    cols = [[Fraction(x) for x in c] for c in Phi.T]
    tgt = [Fraction(x) for x in target]
    d = len(cols)

    def dot(a, b):
        return sum(x * z for x, z in zip(a, b, strict=True))

    M = [[(Fraction(1) / Fraction(p0) if i == j else 0) + dot(cols[i], cols[j]) for j in range(d)]
         + [dot(cols[i], tgt)] for i in range(d)]
    for c in range(d):  # Gauss-Jordan
        for r in range(d):
            if r != c:
                f = M[r][c] / M[c][c]
                M[r] = [x - f * z for x, z in zip(M[r], M[c], strict=True)]
    return np.array([float(M[i][d] / M[i][i]) for i in range(d)])


def run_padasip(Phi, target):
    import padasip as pa

    f = pa.filters.FilterRLS(Phi.shape[1], mu=1.0, eps=1.0 / P0, w="zeros")
    f.run(target, Phi)
    return f.w.copy()


def main() -> int:
    rec = datasets.paper_record()
    n = rec.n // 2
    u, y = rec.u[:n], rec.y[:n]
    Phi, target = arx.regressors(u, y, ORDER, ORDER)
    print(f"paper record, first half: {n} samples, {len(target)} regressor rows, "
          f"na = nb = {ORDER}, forgetting 1, p0 = {P0:g}")

    rows = []
    t_fast, fast = median_time(lambda: arx.rls(u, y, ORDER, ORDER, p0=P0), REPEATS["fast"])
    rows.append(("rls (blocked, with history)", t_fast, fast.theta))
    t_end, end = median_time(
        lambda: arx.rls(u, y, ORDER, ORDER, p0=P0, history=False), REPEATS["fast"]
    )
    rows.append(("rls (final estimate only)", t_end, end.theta))
    t_ref, ref = median_time(lambda: arx.rls_reference(u, y, ORDER, ORDER, p0=P0), REPEATS["slow"])
    rows.append(("rls_reference (per-sample loop)", t_ref, ref.theta))
    try:
        t_pa, th_pa = median_time(lambda: run_padasip(Phi, target), REPEATS["slow"])
        rows.append(("padasip.filters.FilterRLS", t_pa, th_pa))
    except ImportError:
        print("padasip not installed: pip install -r benchmarks/requirements.txt")
    t_ls, th_ls = median_time(lambda: arx.least_squares(u, y, ORDER, ORDER), REPEATS["fast"])

    print(f"\n{'implementation':34s} {'median (s)':>11s} {'x blocked':>10s}   theta")
    for name, t, th in rows:
        print(f"{name:34s} {t:11.4f} {t / t_fast:10.1f}   {np.array2string(th, precision=8)}")
    print(f"{'numpy lstsq (not RLS: no prior)':34s} {t_ls:11.4f} {t_ls / t_fast:10.1f}   "
          f"{np.array2string(th_ls, precision=8)}")

    # agreement, relative to each parameter's size: with one another, and with the estimate
    # computed in exact rational arithmetic (the regressors are nearly collinear, so every
    # floating-point implementation carries its own rounding)
    exact = exact_theta(Phi, target, P0)
    ok = True
    print("\nlargest relative difference  vs blocked rls  vs exact arithmetic")
    for name, _, th in rows:
        rel = float(np.max(np.abs(th - fast.theta) / np.abs(fast.theta)))
        rel_x = float(np.max(np.abs(th - exact) / np.abs(exact)))
        good = rel < 1e-4
        ok &= good
        print(f"  {name:34s} {rel:9.2e}  {rel_x:9.2e}  {'agree' if good else 'DIFFERENT'}")

    t_sweep, sel = median_time(lambda: arx.select_order(rec.u, rec.y, dt=rec.dt, p0=P0), 5)
    t_sweep_h, _ = median_time(
        lambda: [arx.rls(u, y, k, k, p0=P0) for k in range(1, 11)], 3
    )
    print(f"\norder sweep 1..10 (select_order: 10 fits + one-step and free-run MSE): "
          f"{t_sweep:.3f} s median")
    print(f"rls with full parameter history at orders 1..10: {t_sweep_h:.3f} s median")
    print(f"best order (one-step MSE): {sel.best_order}")

    print("\ntargets:")
    for name, t in (("rls order 2", t_fast), ("order sweep 1..10", t_sweep)):
        met = t <= TARGETS[name]
        ok &= met
        print(f"  {name:20s} {t:.4f} s <= {TARGETS[name]} s: {'met' if met else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
