"""The progress bar of the package's long computations: one text bar, made in one place.

Every long loop of the package (Table 1's grid, Levenberg-Marquardt's epochs, the payload
sweeps, the multisine realisations, the coverage seeds) shows the same bar: plain
``tqdm.tqdm`` on stderr, not ``tqdm.auto``'s widget. The text bar reads the same in a terminal,
in a notebook and in a log; in a committed notebook it is a stderr stream of bar lines only,
which :func:`flexarm.workbook.strip_volatile` removes (its timings differ every run). Its
format is tqdm's default (the unit ``it``, no postfix), the one the runner's pattern knows.
"""

from __future__ import annotations

__all__ = ["bar"]


def bar(progress: bool, total: int | None, desc: str):
    """A tqdm text bar over ``total`` steps, named ``desc``; a disabled one (which prints
    nothing) when ``progress`` is False.

    ``progress`` has been checked by the caller (:func:`flexarm._checks.check_bool`, before
    any work). Use it as a context manager, so that a computation that raises closes it.
    """
    from tqdm import tqdm  # the text bar: it stays readable, and strippable, in a notebook

    return tqdm(total=total, desc=desc, disable=not progress)
