"""Order selection's one result type and its one loop: estimate each order, score it, judge its free run.

Both order selections of the workbook return an :class:`OrderSelection` built by
:func:`select_orders`: the paper's (:func:`flexarm.arx.select_order`, ARX by RLS scored by
MSE on the whole record, Section 3.1.2) and the one beyond it
(:func:`flexarm.ident.select_order`, ARX, N4SID or OE scored by the free-run fit on
validation data, with AIC). The loop is the same for both: for each order, estimate the model
(an estimator's failure may be a row with its reason), score it (a free run that leaves its
bound is a row marked diverged) and give the stability verdict of its poles; then rank the
rows by a criterion, among the stable models if asked.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["FREE_RUN_OK", "OrderSelection", "Scored", "best_order", "select_orders", "selection"]

#: The ``free_run`` verdict of a stable model whose free run stayed within its bound.
FREE_RUN_OK = "ok"


@dataclass(frozen=True)
class OrderSelection:
    """What an order selection returns (:func:`flexarm.arx.select_order`,
    :func:`flexarm.ident.select_order`).

    Attributes
    ----------
    table : pandas.DataFrame
        One row per order tried (the index, ``order``): the scores of the selection that made
        it, then ``max_pole_modulus`` and ``free_run``: ``"ok"`` (a stable model whose free
        run stayed within the bound), ``"unstable model"`` (a pole on or outside the unit
        circle, but the free run stayed within the bound), ``"diverged at sample k"`` (the
        free run left the bound) or ``"failed: <reason>"`` (the estimator raised for that
        order; its scores are NaN).
    best_order : int
        The order the ``criterion`` picks.
    models : dict
        Order -> model estimated for it (failed orders left out).
    method : str
        How the models were estimated (``"rls"`` for the paper's ARX by recursive least
        squares; ``"arx"``, ``"n4sid"`` or ``"oe"`` beyond it).
    n_train : int
        Samples estimated on.
    criterion : str
        The table's column that ranks the orders.
    initial_state : str
        Where the free runs start: ``"zero"`` (at rest) or ``"estimate"`` (the least-squares
        initial state of the record, as MATLAB's ``compare``).
    best_by : dict
        Column of ``table`` -> the order it picks, ``criterion`` included (the paper's:
        ``"mse_one_step"`` and ``"mse_free_run"``; beyond it ``"fit_free_run"``, ``"aic"`` and,
        for ARX, ``"fit_one_step"``).
    notes : tuple of str
        What a reader should know: an unstable model that the ranking passed over or had to
        keep, the best order at the top of those tried, failed orders.
    """

    table: object
    best_order: int
    models: dict
    method: str
    n_train: int
    criterion: str
    initial_state: str = "zero"
    best_by: Mapping = field(default_factory=dict)
    notes: tuple = ()

    @property
    def best(self):
        """The model of :attr:`best_order`."""
        return self.models[self.best_order]

    @property
    def best_at_top_end(self) -> bool:
        """Whether the best order is the highest one tried (of several): the range does not
        bracket it, and higher orders may do better."""
        return len(self.table) > 1 and self.best_order == int(self.table.index.max())


@dataclass(frozen=True)
class Scored:
    """What a selection's ``score`` returns for one model: its table columns, and the sample
    where its free run left the bound (None when it stayed within it)."""

    columns: dict  # column name -> value, in the table's column order
    diverged_at: int | None = None  # sample where the free run left its bound, or None


def _radius(poles) -> float:
    p = np.asarray(poles)
    return float(np.max(np.abs(p))) if p.size else 0.0


def select_orders(
    orders: Iterable[int],
    estimate: Callable,
    score: Callable,
    poles: Callable,
    *,
    columns: Iterable[str],
    failures: tuple = (),
):
    """The loop of every order selection: ``(table, models)``.

    Parameters
    ----------
    orders : iterable of int
        Orders to try, already checked.
    estimate : callable
        ``estimate(n) -> model``.
    score : callable
        ``score(model) -> Scored``: the model's columns, and where its free run diverged.
    poles : callable
        ``poles(model) -> array`` of its z-plane poles (the stability verdict).
    columns : iterable of str
        The score columns, in order (a failed order's are NaN).
    failures : tuple of exception types
        What ``estimate`` may raise for one order: the order is then a row with its reason,
        never the end of the selection. Empty (the paper's selection): every error stops it.

    Returns
    -------
    table : pandas.DataFrame
        Indexed by ``order``: the score columns, ``max_pole_modulus`` and ``free_run``
        (see :class:`OrderSelection`).
    models : dict
        Order -> model (failed orders left out).
    """
    import pandas as pd

    columns = tuple(columns)
    rows, models = [], {}
    for n in orders:
        try:
            model = estimate(n)
        except failures as exc:
            rows.append({"order": n, **dict.fromkeys(columns, np.nan), "max_pole_modulus": np.nan,
                         "free_run": f"failed: {exc}"})
            continue
        models[n] = model
        radius = _radius(poles(model))
        scored = score(model)
        if scored.diverged_at is not None:
            status = f"diverged at sample {scored.diverged_at}"
        else:
            status = FREE_RUN_OK if radius < 1.0 else "unstable model"
        rows.append({"order": n, **scored.columns, "max_pole_modulus": radius, "free_run": status})
    return pd.DataFrame(rows).set_index("order"), models


def best_order(table, column: str, *, largest: bool, stable_only: bool, tolerance: float = 0.0):
    """``(order, notes)``: the row of ``table`` with the best finite ``column``.

    With ``stable_only`` the ranking is among the rows whose ``free_run`` is ``"ok"`` (poles
    inside the unit circle and a bounded free run); when no row is, among every finite one,
    and the notes say so. Without it, every finite row ranks, and a note says when the best is
    not a stable model. Rows within ``tolerance`` of the best value tie, and the lowest order
    of them wins (a note names the ties); ``tolerance = 0`` keeps the best value alone.
    """
    values = table[column].astype(float)
    finite = values[np.isfinite(values)]
    if finite.empty:
        finite = values.dropna()  # e.g. every free run diverged: -inf / inf still rank
    ok = finite[table.loc[finite.index, "free_run"] == FREE_RUN_OK]
    notes = []

    def pick(s):
        top = int(s.idxmax()) if largest else int(s.idxmin())
        if not tolerance or not np.isfinite(s[top]):
            return top
        ties = s[np.abs(s - s[top]) <= tolerance]
        low = int(min(ties.index))
        if low != top:
            tied = sorted(int(n) for n in ties.index)
            notes.append(f"by {column}, orders {tied} are within {tolerance:g} of "
                         f"the best ({s[top]:.6g} at order {top}): the lowest, {low}, is chosen")
        return low

    if stable_only and not ok.empty:
        overall = int(finite.idxmax()) if largest else int(finite.idxmin())
        best = pick(ok)
        if overall not in ok.index:
            notes.insert(0,
                f"by {column}, order {overall} ({table.loc[overall, 'free_run']}, largest pole modulus "
                f"{table.loc[overall, 'max_pole_modulus']:.6g}) would rank first; the best stable model "
                f"with a bounded free run is order {best}"
            )
        return best, notes
    best = pick(finite)
    verdict = table.loc[best, "free_run"]
    if verdict != FREE_RUN_OK:
        reason = "no order gave a stable model with a bounded free run; " if stable_only else ""
        notes.insert(0, f"{reason}the best order by {column}, {best}, is not a stable model ({verdict}, "
                     f"largest pole modulus {table.loc[best, 'max_pole_modulus']:.6g})")
    return best, notes


def selection(table, models, *, criterion: str, largest: bool, stable_only: bool, method: str,
              n_train: int, initial_state: str, also: Mapping = None,
              tolerance: float = 0.0) -> OrderSelection:
    """The :class:`OrderSelection` of a table from :func:`select_orders`, ranked by ``criterion``
    (see :func:`best_order`), with the orders other columns pick (``also``: column ->
    whether larger is better) and the notes: the ranking's, the best order at the top of those
    tried, failed orders. ``tolerance`` applies to ``criterion`` only."""
    best, notes = best_order(table, criterion, largest=largest, stable_only=stable_only, tolerance=tolerance)
    best_by = {criterion: best}
    for column, big in (also or {}).items():
        best_by[column] = best_order(table, column, largest=big, stable_only=stable_only)[0]
    if len(table) > 1 and best == int(table.index.max()):
        notes.append(f"the best {criterion} is at the highest order tried ({best}): try higher orders "
                     "to bracket it")
    failed = [n for n, r in table["free_run"].items() if str(r).startswith("failed")]
    if failed:
        notes.append(f"orders {failed} failed (see the free_run column)")
    return OrderSelection(table=table, best_order=best, models=models, method=method, n_train=n_train,
                          criterion=criterion, initial_state=initial_state, best_by=best_by,
                          notes=tuple(notes))
