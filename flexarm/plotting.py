"""Figure boilerplate shared by the notebooks: style, saving, time and frequency plots."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib as mpl
import numpy as np

from . import paths
from .files import atomic_path

__all__ = [
    "STYLE",
    "frf_axes",
    "mark_frequencies",
    "savefig",
    "use_style",
]

#: The workbook's matplotlib style: readable at notebook width, the same in every figure.
STYLE = {
    "figure.figsize": (7.0, 3.6),
    "figure.dpi": 100,
    "savefig.dpi": 120,
    "savefig.bbox": "tight",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "legend.fontsize": 9,
    "legend.frameon": False,
    "lines.linewidth": 1.2,
    "svg.hashsalt": "flexarm",
}


def use_style() -> None:
    """Apply :data:`STYLE` to matplotlib's rcParams (call once, in a notebook's imports cell)."""
    mpl.rcParams.update(STYLE)


def savefig(fig, name: str, folder: str | os.PathLike | None = None) -> Path:
    """Save ``fig`` as ``figures/<name>.png``, atomically and byte-for-byte reproducibly.

    The PNG carries no software or date metadata, so re-running an unchanged notebook
    rewrites an identical file.
    """
    folder = Path(folder) if folder is not None else paths.FIGURES
    path = folder / f"{name}.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", metadata={"Software": None})
    return path


def frf_axes(fig=None, *, title: str | None = None):
    """A magnitude (dB) over phase (deg) pair of axes sharing a frequency axis (Hz)."""
    import matplotlib.pyplot as plt

    if fig is None:
        fig = plt.figure(figsize=(7.0, 4.8))
    ax_mag, ax_ph = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    ax_mag.set_ylabel("magnitude (dB)")
    ax_ph.set_ylabel("phase (deg)")
    ax_ph.set_xlabel("frequency (Hz)")
    if title:
        ax_mag.set_title(title)
    return fig, (ax_mag, ax_ph)


def mark_frequencies(ax, freqs, *, label: str | None = "exact resonances", color="0.4") -> None:
    """Dashed vertical lines at ``freqs`` (Hz), labelled once in the legend."""
    for i, f in enumerate(np.atleast_1d(freqs)):
        ax.axvline(f, ls="--", lw=0.8, color=color, label=label if i == 0 else None)
