"""Figure and table boilerplate shared by the notebooks: style, saving, time and frequency plots."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib as mpl
import numpy as np

from ._checks import (
    as_signal,
    check_bool,
    check_choice,
    check_finite,
    check_finite_positive,
    check_instance,
    check_name,
)
from .files import OUTPUT_ENV, atomic_path, destination, output_folder

__all__ = [
    "STYLE",
    "bla_figure",
    "error_figure",
    "frf_axes",
    "frf_coherence_axes",
    "frf_comparison_figure",
    "loop_response_figure",
    "mark_frequencies",
    "metric_by_payload_figure",
    "plot_correlation_test",
    "plot_frf",
    "savefig",
    "slew_response_figure",
    "step_metrics_table",
    "use_style",
    "zoomed_record_axes",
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


def _check_mapping(name: str, value) -> None:
    check_instance(name, value, dict, "a dict of label -> value")


def _check_figure(name: str, fig) -> None:
    if fig is not None and not hasattr(fig, "subplots"):
        raise ValueError(f"{name} must be a matplotlib Figure or None, got {type(fig).__name__}")


def _check_axes(name: str, ax) -> None:
    if not hasattr(ax, "axvline"):
        raise ValueError(f"{name} must be a matplotlib Axes, got {type(ax).__name__}")


def _check_windows(name: str, zooms) -> list:
    """``zooms`` as a list of (t0, t1) pairs with t0 < t1, or ``ValueError``."""
    if isinstance(zooms, str | bytes) or not hasattr(zooms, "__iter__"):
        raise ValueError(f"{name} must be a sequence of (t0, t1) time windows, got {zooms!r:.60}")
    out = []
    for i, w in enumerate(zooms):
        if np.ndim(w) != 1 or len(w) != 2:
            raise ValueError(f"{name}[{i}] must be a (t0, t1) time window, got {w!r:.60}")
        t0, t1 = (check_finite(f"{name}[{i}]", v) for v in w)
        if not t0 < t1:
            raise ValueError(f"{name}[{i}] must be a window (t0, t1) with t0 < t1, got {w!r:.60}")
        out.append((t0, t1))
    return out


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
    check_name("name", name)
    if not hasattr(fig, "savefig"):
        raise ValueError(f"fig must be a matplotlib Figure, got {type(fig).__name__}")
    staged = folder is None and bool(os.environ.get(OUTPUT_ENV))
    if folder is not None and not isinstance(folder, str | os.PathLike):
        raise ValueError(f"folder must be a str or os.PathLike path or None, got {type(folder).__name__}")
    path = (Path(folder) if folder is not None else output_folder(name)) / f"{name}.png"
    with atomic_path(path, make_parents=not staged) as tmp:
        fig.savefig(tmp, format="png", metadata={"Software": None})
    return destination(path)  # under the runner: where the staged file is swapped in


def frf_axes(fig=None, *, title: str | None = None):
    """A magnitude (dB) over phase (deg) pair of axes sharing a frequency axis (Hz)."""
    import matplotlib.pyplot as plt

    _check_figure("fig", fig)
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
    _check_axes("ax", ax)
    freqs = np.atleast_1d(freqs)
    if freqs.ndim != 1 or freqs.dtype.kind not in "iuf" or not np.all(np.isfinite(freqs)):
        raise ValueError(f"freqs must be finite frequencies (Hz), a number or a 1-D array, got {freqs!r:.60}")
    for i, f in enumerate(freqs):
        ax.axvline(f, ls="--", lw=0.8, color=color, label=label if i == 0 else None)


def frf_coherence_axes(fig=None, *, title: str | None = None):
    """Magnitude (dB), phase (deg) and coherence axes sharing a frequency axis (Hz)."""
    import matplotlib.pyplot as plt

    _check_figure("fig", fig)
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
    if isinstance(axes, str | bytes) or not hasattr(axes, "__len__") or len(axes) < 2:
        raise ValueError(f"axes must be the axes of frf_axes or frf_coherence_axes, got {axes!r:.60}")
    f = as_signal("f", f)
    H = np.asarray(H)
    if H.shape != f.shape:
        raise ValueError(f"H must have the shape of f {f.shape}, got {H.shape}")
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


def zoomed_record_axes(zooms=(), *, figsize=None, height_ratios=(1.3, 1), max_ticks: int = 4):
    """A full-width axes for a whole record on top, and a row of smaller axes under it, one
    per time window, each limited to its window; the windows are shaded on the top axes.

    Parameters
    ----------
    zooms : sequence of (float, float)
        Time windows (s), one zoom axes each (none: the top axes alone).
    figsize : (float, float), optional
        Figure size (in); default 7 x 5.6 with zooms, 7 x 3.6 without.
    height_ratios : (float, float)
        Heights of the top row and the zoom row.
    max_ticks : int
        At most this many major ticks on each zoom's time axis.

    Returns
    -------
    (matplotlib.figure.Figure, Axes, list of Axes)
        The figure (constrained layout), the top axes and the zoom axes.

    Notes
    -----
    Only the zooms' x limits are set: the caller chooses what each axes shows, and its y range.
    """
    import matplotlib.pyplot as plt

    zooms = _check_windows("zooms", zooms)
    if figsize is None:
        figsize = (7.0, 5.6) if zooms else (7.0, 3.6)
    fig = plt.figure(figsize=figsize, layout="constrained")
    grid = fig.add_gridspec(2 if zooms else 1, max(1, len(zooms)),
                            height_ratios=list(height_ratios) if zooms else [1])
    top = fig.add_subplot(grid[0, :])
    axes = [fig.add_subplot(grid[1, i]) for i in range(len(zooms))]
    for ax, (t0, t1) in zip(axes, zooms, strict=True):
        ax.set_xlim(t0, t1)
        ax.set_xlabel("time (s)")
        ax.xaxis.set_major_locator(mpl.ticker.MaxNLocator(max_ticks))
        top.axvspan(t0, t1, color="0.85", zorder=0)
    return fig, top, axes


def loop_response_figure(results: dict, *, zooms=(), title: str | None = None,
                         ylabel: str = "normalised output $y$", reference_label: str = "reference $r$"):
    """Closed-loop responses: the whole record on top, zoomed time windows below.

    Parameters
    ----------
    results : dict
        Label -> :class:`flexarm.pid.ClosedLoopResult` (or anything with ``t``, ``y`` and
        ``reference``); the reference of the first is drawn dashed.
    zooms : sequence of (float, float)
        Time windows (s) drawn in a row of smaller axes under the whole record
        (:func:`zoomed_record_axes`), each scaled to the samples inside it.
    title, ylabel, reference_label : str
        Texts.

    Returns
    -------
    (matplotlib.figure.Figure, list of Axes)
    """
    _check_mapping("results", results)
    if not results:
        raise ValueError("results must hold at least one run, got an empty dict")
    zooms = _check_windows("zooms", zooms)
    fig, top, zoom_axes = zoomed_record_axes(zooms)
    axes = [top] + zoom_axes
    first = next(iter(results.values()))
    for ax in axes:
        ax.plot(first.t, first.reference, "k--", lw=0.9, label=reference_label)
        for label, res in results.items():
            ax.plot(res.t, res.y, label=label)
    for ax, (t0, t1) in zip(zoom_axes, zooms, strict=True):
        keep = (first.t >= t0) & (first.t <= t1)
        vals = np.concatenate([first.reference[keep]] + [r.y[keep] for r in results.values()])
        pad = 0.08 * (np.ptp(vals) or 1.0)
        ax.set_ylim(vals.min() - pad, vals.max() + pad)
    top.set(xlabel="time (s)", ylabel=ylabel, xlim=(first.t[0], first.t[-1]))
    top.legend(loc="best")
    if zooms:
        axes[1].set_ylabel("zoom")
    if title:
        top.set_title(title)
    return fig, axes


def frf_comparison_figure(panels: dict, *, fmax: float, resonances=None,
                          resonance_label: str = "arm resonances", title: str | None = None,
                          legend: str = "each", figsize=(7.6, 3.8)):
    """Magnitudes of frequency responses side by side, one panel per reading, sharing the
    dB axis: the controlled-vs-uncontrolled comparison of Figs. 18 and 22.

    Parameters
    ----------
    panels : dict
        Panel title -> dict of curve label -> :class:`flexarm.validation.FRF`, or
        ``(FRF, style)`` with ``style`` a dict of line properties (``color``, ``ls``, ...).
        Each curve is drawn over ``0 < f <= fmax``, in the order given.
    fmax : float
        Top of the frequency axis (Hz).
    resonances : array_like, optional
        Frequencies (Hz) marked by dashed lines on every panel (:func:`mark_frequencies`).
    resonance_label : str
        Legend entry of the resonance lines.
    title : str, optional
        The figure's title (above all panels).
    legend : {"each", "last"}
        A legend on every panel, or on the last one only (when every panel shows the same
        curves).
    figsize : (float, float)
        Figure size (in).

    Returns
    -------
    (matplotlib.figure.Figure, list of Axes)

    Raises
    ------
    ValueError
        If ``panels`` is empty, ``fmax`` is not positive, or ``legend`` is neither value.
    """
    import matplotlib.pyplot as plt

    if isinstance(fmax, bool) or not isinstance(fmax, int | float | np.number) or not 0 < fmax < np.inf:
        raise ValueError(f"fmax must be a positive frequency (Hz), got {fmax!r}")
    _check_mapping("panels", panels)
    if not panels:
        raise ValueError("panels must hold at least one panel, got an empty dict")
    if legend not in ("each", "last"):
        raise ValueError(f"legend must be 'each' or 'last', got {legend!r}")
    fig, axes = plt.subplots(1, len(panels), sharey=True, figsize=figsize, layout="constrained",
                             squeeze=False)
    axes = list(axes[0])
    for ax, (panel_title, curves) in zip(axes, panels.items(), strict=True):
        for label, curve in curves.items():
            frf, style = curve if isinstance(curve, tuple) else (curve, {})
            keep = (frf.f > 0) & (frf.f <= fmax)
            ax.plot(frf.f[keep], frf.magnitude_db[keep], label=label, **style)
        if resonances is not None:
            mark_frequencies(ax, resonances, label=resonance_label)
        ax.set(xlabel="frequency (Hz)", title=panel_title, xlim=(0, fmax))
        if legend == "each":
            ax.legend(fontsize=8)
    axes[0].set_ylabel("|H| (dB)")
    if legend == "last":
        axes[-1].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig, axes


def step_metrics_table(runs: dict, t, reference, *, step_time: float, disturbance_time: float,
                       u_scale: float | None = None):
    """The step metrics of closed-loop runs, one column per run (notebooks 05 and 06).

    Parameters
    ----------
    runs : dict
        Label -> :class:`flexarm.pid.ClosedLoopResult`, all sampled at ``t``.
    t : array_like
        Sample times (s).
    reference : array_like
        The step reference of every run.
    step_time, disturbance_time : float
        The step's metrics (:func:`flexarm.pid.step_metrics`) are taken over
        ``step_time <= t < disturbance_time``; the disturbance's over ``t >= disturbance_time``.
    u_scale : float, optional
        Torque (N m) of a normalised control ``u = 1``; adds the peak torque.

    Returns
    -------
    pandas.DataFrame
        Rows: overshoot (%), steady-state error, rise time (ms), settling time (ms),
        peak |y - r| after the disturbance starts, |y - r| at the end, peak |u| (normalised),
        and peak |torque| (N m) if ``u_scale`` is given. The first four are NaN for a loop
        that does not settle before the disturbance (:attr:`flexarm.pid.StepMetrics.settled`);
        the overshoot is measured against the reference.

    Raises
    ------
    ValueError
        If the window before the disturbance is empty, or as :func:`flexarm.pid.step_metrics`.
    """
    import pandas as pd

    from . import pid

    _check_mapping("runs", runs)
    t = as_signal("t", t, min_length=2)
    reference = as_signal("reference", reference, min_length=2)
    step_time = check_finite("step_time", step_time)
    disturbance_time = check_finite("disturbance_time", disturbance_time)
    if u_scale is not None:
        u_scale = check_finite_positive("u_scale", u_scale)
    window = (t >= step_time) & (t < disturbance_time)
    if not window.any():
        raise ValueError(
            f"step_time and disturbance_time must bracket samples of t, got [{step_time!r}, "
            f"{disturbance_time!r}) against t in [{t[0]!r}, {t[-1]!r}]"
        )
    after = t >= disturbance_time
    rows = {}
    for label, res in runs.items():
        m = pid.step_metrics(t[window], res.y[window], reference[window])
        peak_after = np.abs(res.e[after]).max() if after.any() else np.nan
        rows[label] = {
            "overshoot (%)": m.overshoot,
            "steady-state error": m.steady_state_error,
            "rise time (ms)": 1e3 * m.rise_time,
            "settling time (ms)": 1e3 * m.settling_time,
            "peak |y - r| after the disturbance starts": peak_after,
            "|y - r| at the end": abs(res.e[-1]),
            "peak |u| (normalised)": np.abs(res.u).max(),
        }
        if u_scale is not None:
            rows[label]["peak |torque| (N m)"] = np.abs(res.u).max() * u_scale
    return pd.DataFrame(rows)


def plot_correlation_test(ax, result, name: str, *, color="tab:blue", label=None) -> None:
    """One Billings-Voon correlation function of ``result`` (a
    :class:`flexarm.validation.CorrelationTests`) against its 95 % band.

    The lags the test covers are drawn as stems; lags it does not cover (tau < 1 for
    ``phi_ee``, tau < 0 for ``phi_e_eu``) as faint dots. The y range fits the function and
    the band (so that a band of +-0.0075 stays visible beside a function near 1); the
    verdict goes in the corner.
    """
    from .validation import CORRELATION_TESTS, CorrelationTests

    _check_axes("ax", ax)
    check_instance("result", result, CorrelationTests, "a CorrelationTests (from correlation_tests)")
    check_choice("name", name, tuple(CORRELATION_TESTS))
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
    if ok is None:  # a u^2 test with a +-a input: u^2 is constant, the test says nothing
        verdict, colour = "not applicable (u$^2$ constant)", "0.4"
    else:
        verdict = ("passes" if ok else "fails") + f" ({result.outside[name]}/{result.tested[name]} out)"
        colour = "tab:green" if ok else "tab:red"
    ax.text(0.99, 0.04, verdict, transform=ax.transAxes, ha="right", va="bottom", fontsize=8,
            color=colour,
            bbox=dict(fc="white", ec="none", alpha=0.85, pad=1.0))


# --- identification errors (notebooks 02 and 03) -------------------------------------------


def error_figure(t, errors: dict, *, title: str | None = None, mark: float | None = None, lw=0.8,
                 color="tab:red", figsize=(7.0, 5.0)):
    """Errors between an actual and an estimated output, one panel each, sharing the time
    axis (s): the one-step and free-run errors of Figs. 7 and 12.

    Parameters
    ----------
    t : array_like
        Sample times (s).
    errors : dict
        Y-axis label -> error ``y - y_hat`` at ``t`` (output units), one panel each, top down.
    title : str, optional
        Title of the top panel.
    mark : float, optional
        A time (s) marked by a grey vertical line on every panel (the end of the training data).
    lw : float or sequence of float
        Line width of the errors, one for all panels or one per panel.
    color : color
        Colour of the errors.
    figsize : (float, float)
        Figure size (in).

    Returns
    -------
    (matplotlib.figure.Figure, list of Axes)

    Raises
    ------
    ValueError
        If ``errors`` is empty, or ``lw`` is a sequence of the wrong length.

    Notes
    -----
    Every y axis is labelled in scientific notation, so that an error of 1e-6 reads as such.
    """
    import matplotlib.pyplot as plt

    _check_mapping("errors", errors)
    if not errors:
        raise ValueError("errors must hold at least one error signal, got an empty dict")
    widths = [lw] * len(errors) if np.ndim(lw) == 0 else list(lw)
    if len(widths) != len(errors):
        raise ValueError(f"lw must be one width or one per panel ({len(errors)}), got {len(widths)}")
    fig, axes = plt.subplots(len(errors), 1, figsize=figsize, sharex=True, squeeze=False)
    axes = list(axes[:, 0])
    for ax, (ylabel, err), width in zip(axes, errors.items(), widths, strict=True):
        ax.plot(t, err, color=color, lw=float(width))
        ax.set_ylabel(ylabel)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    if title:
        axes[0].set_title(title)
    axes[-1].set_xlabel("time (s)")
    if mark is not None:
        for ax in axes:
            ax.axvline(mark, color="0.5", lw=0.8)
    return fig, axes


def metric_by_payload_figure(table, column: str, *, ylabel: str, title: str, goal=None, goal_label=None,
                             log: bool = False):
    """Grouped bars of one metric: a group per controller, a bar per payload.

    ``table`` has columns ``controller``, ``payload_g`` and ``column`` (as
    :func:`flexarm.vibration.evaluate` returns); infinite values are drawn at the top of the
    axis, hatched. ``goal``: a horizontal line (e.g. the settling-time goal). The legend sits
    outside the axes, on the right, so that it covers no bar. On a log axis a value at or
    below 0 cannot be drawn: it is marked with a cross at the bottom of the axis.
    """
    import matplotlib.pyplot as plt
    import pandas as pd

    check_instance("table", table, pd.DataFrame, "a pandas.DataFrame (as vibration.evaluate returns)")
    if not isinstance(column, str) or column not in table.columns:
        raise ValueError(
            f"column must be one of the table's columns {list(table.columns)!r:.80}, got {column!r}"
        )
    missing = [c for c in ("controller", "payload_g") if c not in table.columns]
    if missing:
        raise ValueError(f"table must have the columns 'controller' and 'payload_g', it lacks {missing!r}")
    if not pd.api.types.is_numeric_dtype(table[column]) or pd.api.types.is_bool_dtype(table[column]):
        raise ValueError(f"column {column!r} must hold numbers, got dtype {table[column].dtype}")
    if goal is not None:
        goal = check_finite("goal", goal)
    log = check_bool("log", log)
    names = list(dict.fromkeys(table["controller"]))
    payloads = sorted(set(table["payload_g"]))
    fig, ax = plt.subplots(figsize=(9.6, 3.8))
    never = False
    width = 0.8 / len(payloads)
    finite = table[column].replace([np.inf, -np.inf], np.nan).dropna()
    if log:
        finite = finite[finite > 0]
    top = float(finite.max()) * (3.0 if log else 1.15) if len(finite) else 1.0
    bottom = float(finite.min()) / 3.0 if log and len(finite) else None
    for i, grams in enumerate(payloads):
        rows = table[table["payload_g"] == grams].set_index("controller").reindex(names)
        vals = rows[column].to_numpy(dtype=float)
        capped = ~np.isfinite(vals) & ~np.isnan(vals)
        x = np.arange(len(names)) + (i - (len(payloads) - 1) / 2) * width
        ax.bar(x, np.where(capped, top, vals), width, label=f"{grams} g", color=f"C{i}",
               hatch=None, edgecolor="none")  # fmt: skip
        if capped.any():
            ax.bar(x[capped], np.full(capped.sum(), top), width, color="none", edgecolor="k", hatch="//",
                   label=None)  # fmt: skip
            never = True
        if log and bottom is not None:
            low = np.isfinite(vals) & (vals <= 0)
            if low.any():
                ax.plot(x[low], np.full(low.sum(), bottom * 1.3), "x", color=f"C{i}", ms=5)
    if never:  # one legend entry for the hatching, after the payloads
        ax.bar([np.nan], [np.nan], color="none", edgecolor="k", hatch="//", label="never (inf)")
    if goal is not None:
        ax.axhline(goal, color="k", lw=1.0, ls="--", label=goal_label)
    if log:
        ax.set_yscale("log")
        if bottom is not None:
            ax.set_ylim(bottom, top)
    ax.set_xticks(np.arange(len(names)), names, rotation=25, ha="right")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(title="payload", loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, title_fontsize=8)
    fig.tight_layout()
    return fig


def slew_response_figure(runs: dict, names, payloads, *, angle: float, length: float, t_max=None):
    """Tip displacement, tip deflection and torque of the slews of ``names``, one column per
    payload of ``payloads`` (kg; ``runs``: ``(name, payload) -> LoopResult`` from
    :func:`flexarm.vibration.evaluate`), up to ``t_max`` (s; default the whole run). The titles
    give the payloads in grams.

    The displacement and deflection axes are fixed (to 1.75 times the slew, and +-60 mm): a
    run that diverges leaves them rather than flattening the others.
    """
    import matplotlib.pyplot as plt

    if not isinstance(runs, dict):
        raise ValueError(f"runs must be a dict of (name, payload) -> LoopResult, got {type(runs).__name__}")
    angle = check_finite_positive("angle", angle)
    length = check_finite_positive("length", length)
    lists = {}
    for arg, values in (("names", names), ("payloads", payloads)):
        if isinstance(values, str | bytes) or not hasattr(values, "__iter__"):
            raise ValueError(f"{arg} must be a non-empty list, got {values!r:.60}")
        lists[arg] = list(values)
        if not lists[arg]:
            raise ValueError(f"{arg} must be a non-empty list, got none")
    names, payloads = lists["names"], lists["payloads"]
    if t_max is not None:
        t_max = check_finite_positive("t_max", t_max)
    missing = [(name, p) for p in payloads for name in names if (name, p) not in runs]
    if missing:
        raise ValueError(
            f"runs must hold every (name, payload) of names and payloads, it lacks {missing!r:.80}"
        )
    n = len(payloads)
    fig, axes = plt.subplots(3, n, figsize=(4.2 * n, 7.0), sharex=True, squeeze=False)
    for j, payload in enumerate(payloads):
        for k, name in enumerate(names):
            res = runs[(name, payload)]
            kw = dict(color=f"C{k}", lw=0.9, label=name)
            keep = slice(None) if t_max is None else res.t <= t_max
            axes[0, j].plot(res.t[keep], res.clean.tip_displacement[keep], **kw)
            axes[1, j].plot(res.t[keep], 1e3 * res.clean.tip_deflection[keep], **kw)
            axes[2, j].plot(res.t[keep], res.torque_applied[keep], **kw)
        axes[0, j].axhline(angle * length, color="k", lw=0.6, ls=":")
        axes[0, j].set_ylim(-0.25 * angle * length, 1.75 * angle * length)  # runaways leave the axis
        axes[1, j].set_ylim(-60, 60)
        axes[0, j].set_title(f"payload {1000 * payload:g} g")
        axes[2, j].set_xlabel("time (s)")
    axes[0, 0].set_ylabel("tip displacement (m)")
    axes[1, 0].set_ylabel("tip deflection (mm)")
    axes[2, 0].set_ylabel("torque (N m)")
    axes[0, -1].legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


def bla_figure(results: dict, *, title: str, resonances=None):
    """The BLA at several excitation levels with its total and noise distortion levels.

    ``results``: label (e.g. the RMS torque) -> :class:`flexarm.ident.BLAResult`. One colour a
    level: the BLA magnitude (solid), the standard deviation of its total distortion, noise
    plus nonlinear (dashed), and of the noise alone (dotted), all in dB. On a linear system
    the dashed and dotted lines coincide; a nonlinearity lifts the dashed one.
    """
    import matplotlib.pyplot as plt

    _check_mapping("results", results)
    fields = ("frequency", "bla", "var_total", "var_noise")  # a BLAResult (not imported: a floor above)
    if not results or not all(all(hasattr(r, f) for f in fields) for r in results.values()):
        raise ValueError("results must map labels to flexarm.ident.BLAResult, at least one")
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    for i, (label, r) in enumerate(results.items()):
        f = r.frequency
        ax.semilogx(f, 20 * np.log10(np.abs(r.bla)), color=f"C{i}", label=f"BLA, {label}")
        ax.semilogx(f, 10 * np.log10(r.var_total), color=f"C{i}", ls="--", lw=0.9)
        ax.semilogx(f, 10 * np.log10(r.var_noise), color=f"C{i}", ls=":", lw=0.9)
    ax.plot([], [], color="0.3", ls="--", lw=0.9, label="total distortion (noise + nonlinear)")
    ax.plot([], [], color="0.3", ls=":", lw=0.9, label="noise")
    if resonances is not None:
        mark_frequencies(ax, resonances, label=None)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("dB (m per N m)")
    ax.set_title(title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, ncol=3)
    return fig
