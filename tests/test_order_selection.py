"""The one order-selection result type, and the preference for a stable model."""

from __future__ import annotations

import control
import numpy as np
import pytest

from flexarm import arx, ident
from flexarm._order_selection import OrderSelection, Scored, select_orders


def test_both_selections_return_the_one_type():
    rng = np.random.default_rng(3)
    u = rng.standard_normal(600)
    y = arx.ARXModel([-1.5, 0.7], [1.0, 0.5], dt=1.0).simulate(u) + 1e-3 * rng.standard_normal(600)
    paper = arx.select_order(u, y, orders=[1, 2, 3], dt=1.0)
    beyond = ident.select_order(u[:300], y[:300], u[300:], y[300:], 1.0, [1, 2, 3], method="arx")
    assert type(paper) is OrderSelection and type(beyond) is OrderSelection
    assert arx.OrderSelection is ident.OrderSelection is OrderSelection
    assert (paper.method, paper.initial_state, paper.n_train) == ("rls", "zero", 300)
    assert (beyond.method, beyond.initial_state, beyond.n_train) == ("arx", "estimate", 300)
    # order 1 misses the second pole; `best` is the best order's model, and order 3 is the top
    # end of [1, 2, 3] exactly when it wins (its note says to try higher orders)
    for sel in (paper, beyond):
        assert sel.best_order in (2, 3) and sel.best is sel.models[sel.best_order]
        assert sel.best_at_top_end == (sel.best_order == 3)
        assert any("highest order tried (3)" in note for note in sel.notes) == (sel.best_order == 3)
    assert beyond.best_by["fit_free_run"] == beyond.best_order
    np.testing.assert_allclose(beyond.models[2].a, [-1.5, 0.7], atol=1e-3)
    assert set(paper.best_by) == {"mse_one_step", "mse_free_run"}
    assert set(beyond.best_by) == {"fit_free_run", "aic", "fit_one_step"}


def test_the_loop_turns_failures_and_divergences_into_rows():
    def estimate(n):
        if n == 3:
            raise ValueError("order 3 is refused")
        return n

    def score(n):
        return Scored({"x": float(n)}, diverged_at=7 if n == 2 else None)

    table, models = select_orders([1, 2, 3, 4], estimate, score, lambda n: [0.5 * n], columns=("x",),
                                  failures=(ValueError,))
    assert list(table["free_run"]) == ["ok", "diverged at sample 7", "failed: order 3 is refused",
                                       "unstable model"]
    assert list(table["max_pole_modulus"].iloc[[0, 1, 3]]) == [0.5, 1.0, 2.0]
    assert np.isnan(table.loc[3, "x"]) and sorted(models) == [1, 2, 4]
    with pytest.raises(ValueError, match="order 3 is refused"):  # no failures given: it stops
        select_orders([3], estimate, score, lambda n: [0.5], columns=("x",))


def _hub_angle_record(seed=5, n=4000, dt=1e-2):
    """A hub angle: a lightly damped 2 Hz mode behind the rigid-body integrator, a PRBS torque
    held 10 samples, 40 dB output noise; the first half to estimate on, the second to validate."""
    w, z = 2 * np.pi * 2.0, 0.05
    sysc = control.tf([w * w], [1, 2 * z * w, w * w]) * control.tf([1], [1, 0])
    sysd = control.c2d(control.ss(sysc), dt)
    rng = np.random.default_rng(seed)
    u = np.repeat(np.sign(rng.standard_normal(n // 10)), 10)
    y0 = ident.free_run(sysd, u)
    y = y0 + np.std(y0) * 0.01 * rng.standard_normal(n)
    h = n // 2
    return u[:h], y[:h], u[h:], y[h:], dt


def test_select_order_prefers_a_stable_model_over_an_unstable_one_that_fits_better():
    # ARX(1) puts the integrator's pole just outside the unit circle (|z| = 1.0003), and its
    # free run over the 20 s validation record stays bounded and fits it best; a selection by
    # fit alone would pick it. The stable ARX(2) is chosen instead, and the notes say why.
    ue, ye, uv, yv, dt = _hub_angle_record()
    sel = ident.select_order(ue, ye, uv, yv, dt, [1, 2, 3, 4], method="arx")
    t = sel.table
    by_fit = int(t["fit_free_run"].idxmax())
    assert t.loc[by_fit, "free_run"] == "unstable model" and t.loc[by_fit, "max_pole_modulus"] > 1.0
    assert np.abs(np.roots(np.r_[1.0, sel.models[by_fit].a])).max() > 1.0  # independently of the table
    ok = t[t["free_run"] == "ok"]
    assert sel.best_order == int(ok["fit_free_run"].idxmax()) != by_fit
    assert t.loc[sel.best_order, "fit_free_run"] < t.loc[by_fit, "fit_free_run"]
    assert np.abs(np.roots(np.r_[1.0, sel.best.a])).max() < 1.0
    # the table's fit is compare's, from the estimated start
    fit = ident.compare(sel.best, uv, yv).fit
    assert t.loc[sel.best_order, "fit_free_run"] == pytest.approx(fit, abs=1e-9)
    assert any(f"order {by_fit} (unstable model" in note and f"order {sel.best_order}" in note
               for note in sel.notes)


def test_with_no_stable_model_the_best_unstable_one_is_kept_and_named():
    rng = np.random.default_rng(4)
    u = rng.standard_normal(400)
    grow = control.ss([[1.002]], [[1.0]], [[1.0]], [[0.0]], 1.0)  # a slow instability
    y = ident.free_run(grow, u) + 1e-3 * rng.standard_normal(400)
    sel = ident.select_order(u, y, u, y, 1.0, (1, 2), method="n4sid")
    assert set(sel.table["free_run"]) == {"unstable model"}
    assert sel.best_order == int(sel.table["fit_free_run"].idxmax())
    assert sel.notes[0].startswith("no order gave a stable model with a bounded free run; the best order "
                                   f"by fit_free_run, {sel.best_order}, is not a stable model")


def test_the_papers_selection_still_ranks_every_order_and_says_when_the_best_is_unstable():
    # a growing record: the first-order fit has the pole 1.02, the paper's one-step MSE keeps it
    t = np.arange(400.0)
    sel = arx.select_order(np.ones(400), 1.02**t, orders=[1], train_fraction=1.0, dt=1.0)
    assert sel.best_order == 1 and sel.table.loc[1, "free_run"] == "unstable model"
    assert sel.notes == ("the best order by mse_one_step, 1, is not a stable model (unstable model, "
                         f"largest pole modulus {sel.table.loc[1, 'max_pole_modulus']:.6g})",)


def test_orders_within_the_tolerance_tie_and_the_lowest_wins():
    import pandas as pd

    from flexarm._order_selection import best_order

    table = pd.DataFrame({"fit": [90.0, 98.99, 98.995, 99.0, 97.0],
                          "max_pole_modulus": [0.9] * 4 + [1.1],
                          "free_run": ["ok"] * 4 + ["unstable model"]},
                         index=pd.Index([2, 4, 6, 8, 10], name="order"))
    assert best_order(table, "fit", largest=True, stable_only=True) == (8, [])
    best, notes = best_order(table, "fit", largest=True, stable_only=True, tolerance=0.02)
    assert best == 4 and notes == ["by fit, orders [4, 6, 8] are within 0.02 of the best (99 at order 8): "
                                   "the lowest, 4, is chosen"]
    assert best_order(table, "fit", largest=True, stable_only=True, tolerance=0.007)[0] == 6
    # the paper's MSE ranks downwards, and an unstable best is kept when stability is not asked
    assert best_order(table, "max_pole_modulus", largest=True, stable_only=False)[0] == 10
