"""Figure boilerplate shared by the notebooks: style, saving, time and frequency plots."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib as mpl
import numpy as np

from .files import OUTPUT_ENV, atomic_path, destination, output_folder

__all__ = [
    "STYLE",
    "frf_axes",
    "frf_coherence_axes",
    "loop_response_figure",
    "mark_frequencies",
    "plot_correlation_test",
    "plot_frf",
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
    """Save ``fig`` as ``<output_folder>/<name>.png``, atomically and byte-for-byte reproducibly.

    The PNG carries no software or date metadata, so re-running an unchanged notebook
    rewrites an identical file. The folder is :func:`flexarm.files.output_folder` (the run's
    staging folder under the runner; ``runs/<name>/`` for an interactive kernel whose
    parameters differ from the defaults; else ``figures/``) unless ``folder`` is given.
    """
    staged = folder is None and bool(os.environ.get(OUTPUT_ENV))
    path = (Path(folder) if folder is not None else output_folder(name)) / f"{name}.png"
    with atomic_path(path, make_parents=not staged) as tmp:
        fig.savefig(tmp, format="png", metadata={"Software": None})
    return destination(path)  # under the runner: where the staged file is swapped in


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


def frf_coherence_axes(fig=None, *, title: str | None = None):
    """Magnitude (dB), phase (deg) and coherence axes sharing a frequency axis (Hz)."""
    import matplotlib.pyplot as plt

    if fig is None:
        fig = plt.figure(figsize=(7.0, 6.0))
    axes = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1, 0.9]})
    for ax, label in zip(axes, ("magnitude (dB)", "phase (deg)", "coherence"), strict=True):
        ax.set_ylabel(label)
    axes[2].set_ylim(-0.05, 1.05)
    axes[2].set_xlabel("frequency (Hz)")
    if title:
        axes[0].set_title(title)
    return fig, tuple(axes)


def plot_frf(axes, f, H, *, coherence=None, fmax: float | None = None, label=None, **line_kw):
    """Draw a frequency response ``H(f)`` on ``axes`` from :func:`frf_axes` or
    :func:`frf_coherence_axes`: magnitude in dB, unwrapped phase in degrees, and the coherence
    on the third axes if given. ``fmax`` (Hz) limits the band drawn."""
    f = np.asarray(f)
    H = np.asarray(H)
    keep = f <= fmax if fmax is not None else np.ones(len(f), bool)
    with np.errstate(divide="ignore"):
        mag = 20 * np.log10(np.abs(H[keep]))
    (line,) = axes[0].plot(f[keep], mag, label=label, **line_kw)
    line_kw = {**line_kw, "color": line.get_color()}
    axes[1].plot(f[keep], np.degrees(np.unwrap(np.angle(H[keep]))), **line_kw)
    if coherence is not None and len(axes) > 2:
        axes[2].plot(f[keep], np.asarray(coherence)[keep], **line_kw)
    return line


# --- PID closed loops (notebooks 05 and 06) ---------------------------------------------


def loop_response_figure(results: dict, *, zooms=(), title: str | None = None,
                         ylabel: str = "normalised output $y$", reference_label: str = "reference $r$"):
    """Closed-loop responses: the whole record on top, zoomed time windows below.

    Parameters
    ----------
    results : dict
        Label -> :class:`flexarm.pid.ClosedLoopResult` (or anything with ``t``, ``y`` and
        ``reference``); the reference of the first is drawn dashed.
    zooms : sequence of (float, float)
        Time windows (s) drawn in a row of smaller axes under the whole record.
    title, ylabel, reference_label : str
        Texts.

    Returns
    -------
    (matplotlib.figure.Figure, list of Axes)
    """
    import matplotlib.pyplot as plt

    zooms = list(zooms)
    fig = plt.figure(figsize=(7.0, 5.6 if zooms else 3.6), layout="constrained")
    grid = fig.add_gridspec(2 if zooms else 1, max(1, len(zooms)), height_ratios=[1.3, 1] if zooms else [1])
    top = fig.add_subplot(grid[0, :])
    axes = [top] + [fig.add_subplot(grid[1, i]) for i in range(len(zooms))]
    first = next(iter(results.values()))
    for ax in axes:
        ax.plot(first.t, first.reference, "k--", lw=0.9, label=reference_label)
        for label, res in results.items():
            ax.plot(res.t, res.y, label=label)
    for ax, (t0, t1) in zip(axes[1:], zooms, strict=True):
        ax.set_xlim(t0, t1)
        keep = (first.t >= t0) & (first.t <= t1)
        vals = np.concatenate([first.reference[keep]] + [r.y[keep] for r in results.values()])
        pad = 0.08 * (np.ptp(vals) or 1.0)
        ax.set_ylim(vals.min() - pad, vals.max() + pad)
        ax.set_xlabel("time (s)")
        ax.xaxis.set_major_locator(mpl.ticker.MaxNLocator(4))
        top.axvspan(t0, t1, color="0.85", zorder=0)
    top.set(xlabel="time (s)", ylabel=ylabel, xlim=(first.t[0], first.t[-1]))
    top.legend(loc="best")
    if zooms:
        axes[1].set_ylabel("zoom")
    if title:
        top.set_title(title)
    return fig, axes


def plot_correlation_test(ax, result, name: str, *, color="tab:blue", label=None) -> None:
    """One Billings-Voon correlation function of ``result`` (a
    :class:`flexarm.validation.CorrelationTests`) against its 95 % band.

    The lags the test covers are drawn as stems; lags it does not cover (tau < 1 for
    ``phi_ee``, tau < 0 for ``phi_e_eu``) as faint dots. The y range fits the function and
    the band (so that a band of +-0.0075 stays visible beside a function near 1); the
    verdict goes in the corner.
    """
    from .validation import CORRELATION_TESTS

    lags = result.lags
    phi = getattr(result, name)
    tested = result.tested_mask(name)
    ax.vlines(lags[tested], 0, phi[tested], color=color, lw=1.0, label=label)
    ax.plot(lags[tested], phi[tested], "o", color=color, ms=2.5)
    ax.plot(lags[~tested], phi[~tested], "o", color=color, ms=2.0, alpha=0.3)
    for s in (1, -1):
        ax.axhline(s * result.band, color="tab:red", ls="--", lw=0.9)
    ax.axhline(0, color="0.3", lw=0.6)
    lim = min(1.05, max(1.3 * float(np.max(np.abs(phi))), 3.0 * result.band))
    ax.set_ylim(-lim, lim)
    ax.set_ylabel(CORRELATION_TESTS[name][0])
    ok = result.passed[name]
    verdict = ("passes" if ok else "fails") + f" ({result.outside[name]}/{result.tested[name]} out)"
    ax.text(0.99, 0.04, verdict, transform=ax.transAxes, ha="right", va="bottom", fontsize=8,
            color="tab:green" if ok else "tab:red",
            bbox=dict(fc="white", ec="none", alpha=0.85, pad=1.0))
