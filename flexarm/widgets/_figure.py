"""The explorer's figure: the live four-panel plot (drawn in place, PNG), plot_result, torque_limits."""

from __future__ import annotations

import io

import numpy as np

from .._checks import check_instance
from ._settings import CONTROLLERS, PLANTS, ExplorerResult

__all__ = ["LivePlot", "plot_result", "torque_limits"]


class LivePlot:
    """The explorer's four panels, built once; :meth:`draw` only updates their data, which is
    what keeps a redraw interactive (``benchmarks/bench_widgets.py`` compares it with a new
    figure per update)."""

    def __init__(self, fig):
        self.fig = fig
        self.ax_y, self.ax_u, self.ax_f = fig.subplots(1, 3)
        (self.open_line,) = self.ax_y.plot([], [], c="0.55", lw=1, label="uncontrolled (bang-bang torque)")
        self.closed_line = self.ax_y.plot([], [], color="tab:blue", label="controlled (PID)")[0]
        self.ref_line = self.ax_y.plot([], [], color="k", ls="--", lw=0.8, label="reference")[0]
        self.torque_line = self.ax_u.plot([], [], color="tab:green")[0]
        self.frf_open = self.ax_f.semilogy([1.0], [1.0], color="0.55")[0]
        self.frf_closed = self.ax_f.semilogy([1.0], [1.0], color="tab:blue")[0]
        self.res_lines = [self.ax_f.axvline(1.0, ls="--", lw=0.8, color="tab:red") for _ in range(3)]
        self.res_lines[0].set_label("arm resonances")
        # Titles at a fixed height and one legend for the figure (the FRF panel draws the same
        # two cases in the same colours): a redraw then lays out no legend against the data
        # ("best") and places no title against the tick labels: a fifth of its cost.
        for ax, xlabel, ylabel, title in (
            (self.ax_y, "time (s)", "tip displacement (normalised)", "tip response"),
            (self.ax_u, "time (s)", "torque (N m)", "control torque"),
            (self.ax_f, "frequency (Hz)", "|H|", "FRF under the bang-bang torque"),
        ):
            ax.set(xlabel=xlabel, ylabel=ylabel)
            ax.set_title(title, y=1.0, pad=4)
        self.ax_f.set_xlim(0, 100)
        self.legend = fig.legend(
            handles=[self.open_line, self.closed_line, self.ref_line, self.res_lines[0]],
            loc="upper center",
            bbox_to_anchor=(0.5, 0.93),
            ncol=4,
            frameon=False,
        )
        fig.subplots_adjust(left=0.06, right=0.99, top=0.78, bottom=0.16, wspace=0.3)

    #: Per kind of plant: the legend's first two labels, the panels' y labels and the FRF's title.
    _TEXTS = {
        False: (
            ("uncontrolled (bang-bang torque)", "controlled (PID)"),
            ("tip displacement (normalised)", "torque (N m)", "|H|"),
            "FRF under the bang-bang torque",
        ),
        True: (
            ("uncontrolled (open-loop bang-bang slew)", "controlled ({})"),
            ("tip displacement (m)", "applied torque (N m)", "|H| (m / N m)"),
            "FRF hub load torque -> tip deflection",
        ),
    }

    def _label(self, r: ExplorerResult):
        loop = r.settings.plant == "arm_loop"
        (open_label, closed_label), ylabels, frf_title = self._TEXTS[loop]
        texts = self.legend.get_texts()
        texts[0].set_text(open_label)
        texts[1].set_text(closed_label.format(CONTROLLERS[r.settings.controller]))
        for ax, label in zip((self.ax_y, self.ax_u, self.ax_f), ylabels, strict=True):
            ax.set_ylabel(label)
        self.ax_f.set_title(frf_title, y=1.0, pad=4)

    def draw(self, r: ExplorerResult):
        self._label(r)
        # every k-th sample: the record is sampled at 25 kHz, its content is below 100 Hz, and
        # 2,000 points a line instead of 25,000 keep an update interactive
        k = -(-len(r.t) // 2000)  # ceil
        t = r.t[::k]
        for line, y in (
            (self.open_line, r.y_open),
            (self.closed_line, r.y_closed),
            (self.ref_line, r.reference),
        ):
            line.set_data(t, y[::k])
        # the arm loop's marginal poles (|z| = 1 to rounding: an integrator on the rigid body) are not
        # unstable
        unstable = r.max_pole > 1.0 + 1e-9 if r.settings.plant == "arm_loop" else r.max_pole >= 1.0
        shown = (r.reference, r.y_open) if unstable else (r.y_closed, r.reference, r.y_open)
        finite = np.concatenate([v[np.isfinite(v)] for v in shown])  # an unstable loop runs off the axes
        lo, hi = np.percentile(finite, [0.5, 99.5]) if finite.size else (-1.0, 1.0)
        pad = 0.15 * (hi - lo) + 1e-9
        self.ax_y.set(xlim=(0, r.t[-1]), ylim=(lo - pad, hi + pad))
        self.torque_line.set_data(t, r.control_torque[::k])
        self.ax_u.set(xlim=(0, r.t[-1]), ylim=torque_limits(r.control_torque[::k]))
        band = (r.frf_freq > 0) & (r.frf_freq <= 100)
        self.frf_open.set_data(r.frf_freq[band], r.frf_open[band])
        self.frf_closed.set_data(r.frf_freq[band], r.frf_closed[band])
        mags = np.concatenate([r.frf_open[band], r.frf_closed[band]])
        mags = mags[np.isfinite(mags) & (mags > 0)]
        if mags.size:
            self.ax_f.set_ylim(mags.min() / 2, mags.max() * 2)
        for line, fr in zip(self.res_lines, r.resonances, strict=True):
            line.set_xdata([fr, fr])
        self.fig.suptitle(
            f"{PLANTS[r.settings.plant]}, payload {1000 * r.settings.payload:g} g"
            + (f"  ({r.message[:80]}...)" if r.message else ""),
            fontsize=10,
        )
        return self.fig

    def png(self) -> bytes:
        """Render with a kept Agg canvas and encode with PIL at low compression, not ``savefig``."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from PIL import Image

        canvas = (
            self.fig.canvas if isinstance(self.fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(self.fig)
        )
        canvas.draw()
        buf = io.BytesIO()
        Image.fromarray(np.asarray(canvas.buffer_rgba())).save(buf, format="png", compress_level=1)
        return buf.getvalue()


def torque_limits(torque) -> tuple[float, float]:
    """The torque axis's limits for a curve: its finite range, padded by 8 % of it.

    Scaled to what the curve shows, not to a fixed range nor symmetric about zero; a flat
    curve gets +-10 % of its value (+-1 N m when it is zero), no curve at all [-1, 1].

    Parameters
    ----------
    torque : array_like
        The torque drawn (N m).

    Returns
    -------
    tuple of float
        ``(low, high)`` (N m), ``low < high``.

    Raises
    ------
    ValueError
        If ``torque`` is not numeric.
    """
    try:
        v = np.asarray(torque, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"torque must be an array of numbers (N m), got {type(torque).__name__}") from None
    v = v[np.isfinite(v)]
    if not v.size:
        return (-1.0, 1.0)
    lo, hi = float(v.min()), float(v.max())
    pad = 0.08 * (hi - lo)
    if not pad > 0:  # a flat curve (the padding of a zero range, or one below rounding)
        pad = 0.1 * abs(hi) if hi else 1.0
    return (lo - pad, hi + pad)


def plot_result(result: ExplorerResult, fig=None):
    """Tip response with and without control, the control torque, the FRFs and the numbers."""
    check_instance("result", result, ExplorerResult, "an ExplorerResult (from explore)")
    if fig is not None and not hasattr(fig, "subplots"):
        raise ValueError(f"fig must be a matplotlib Figure or None, got {type(fig).__name__}")
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(12, 3.8))
    return LivePlot(fig).draw(result)

