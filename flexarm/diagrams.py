"""Schematics and block diagrams of the paper's figures, drawn with matplotlib.

The primitives at the top (:class:`Diagram`) serve every block diagram; each figure has one
function below them, named after what it shows.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, FancyArrowPatch, FancyBboxPatch

__all__ = ["Diagram", "arm_schematic"]


class Diagram:
    """A blank axes in data units with helpers for blocks, summing junctions and arrows.

    Examples
    --------
    >>> d = Diagram(8, 3)
    >>> a = d.block(2, 1.5, "PID")
    >>> b = d.block(5, 1.5, "G(z)")
    >>> d.arrow(a.right, b.left, "u(k)")
    """

    def __init__(self, width: float, height: float, *, figsize=None, title: str | None = None):
        scale = 0.9
        self.fig, self.ax = plt.subplots(figsize=figsize or (width * scale, height * scale))
        self.ax.set_xlim(0, width)
        self.ax.set_ylim(0, height)
        self.ax.set_aspect("equal")
        self.ax.axis("off")
        if title:
            self.ax.set_title(title)

    class _Box:
        def __init__(self, x, y, w, h):
            self.x, self.y, self.w, self.h = x, y, w, h

        @property
        def left(self):
            return (self.x - self.w / 2, self.y)

        @property
        def right(self):
            return (self.x + self.w / 2, self.y)

        @property
        def top(self):
            return (self.x, self.y + self.h / 2)

        @property
        def bottom(self):
            return (self.x, self.y - self.h / 2)

    def block(self, x, y, text, w=1.6, h=0.8, *, color="#e8f0fa", fontsize=10):
        """A rounded box centred at ``(x, y)``; returns an object with left/right/top/bottom."""
        self.ax.add_patch(
            FancyBboxPatch(
                (x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.02,rounding_size=0.08",
                fc=color, ec="0.2", lw=1.0,
            )
        )
        self.ax.text(x, y, text, ha="center", va="center", fontsize=fontsize)
        return self._Box(x, y, w, h)

    def junction(self, x, y, r=0.18, signs: dict | None = None):
        """A summing junction; ``signs`` maps "left"/"bottom"/"top" to "+" or "-"."""
        self.ax.add_patch(Circle((x, y), r, fc="white", ec="0.2", lw=1.0))
        self.ax.plot([x - r * 0.6, x + r * 0.6], [y, y], color="0.2", lw=0.8)
        self.ax.plot([x, x], [y - r * 0.6, y + r * 0.6], color="0.2", lw=0.8)
        offsets = {"left": (-1.6 * r, 0.9 * r), "bottom": (0.9 * r, -1.6 * r), "top": (0.9 * r, 1.6 * r)}
        for side, sign in (signs or {}).items():
            dx, dy = offsets[side]
            self.ax.text(x + dx, y + dy, sign, ha="center", va="center", fontsize=10)
        return self._Box(x, y, 2 * r, 2 * r)

    def arrow(self, p0, p1, label: str | None = None, *, via=(), label_pos="above", fontsize=9):
        """An arrow from ``p0`` to ``p1`` through the corner points ``via``, with a label."""
        pts = [tuple(p0), *map(tuple, via), tuple(p1)]
        for a, b in zip(pts[:-2], pts[1:-1], strict=False):
            self.ax.plot([a[0], b[0]], [a[1], b[1]], color="0.2", lw=1.0)
        self.ax.add_patch(
            FancyArrowPatch(pts[-2], pts[-1], arrowstyle="-|>", mutation_scale=10, color="0.2", lw=1.0)
        )
        if label:
            a, b = pts[0], pts[1]
            mx, my = (a[0] + b[0]) / 2, (a[1] + b[1]) / 2
            dy = 0.18 if label_pos == "above" else -0.18
            va = "bottom" if label_pos == "above" else "top"
            self.ax.text(mx, my + dy, label, ha="center", va=va, fontsize=fontsize)

    def line(self, *pts):
        """A plain polyline through ``pts`` (a signal branch, no arrowhead)."""
        xs, ys = zip(*pts, strict=True)
        self.ax.plot(xs, ys, color="0.2", lw=1.0)

    def dot(self, x, y):
        """A branch point."""
        self.ax.plot([x], [y], "o", color="0.2", ms=3)

    def text(self, x, y, s, **kw):
        """Free text at ``(x, y)`` (centred by default)."""
        kw.setdefault("ha", "center")
        kw.setdefault("va", "center")
        kw.setdefault("fontsize", 10)
        self.ax.text(x, y, s, **kw)


def arm_schematic(deflection: float = 0.12, theta_deg: float = 28.0):
    """Fig. 1: the single-link flexible manipulator, drawn to show the symbols of Eqs. (1)-(2).

    The hub (inertia I_h) turns by theta(t) under the torque tau(t); the moving frame XOY turns
    with it, and the beam of length L bends by the elastic deflection so that a point at ``x``
    sits at ``w(x, t) = x theta(t) + deflection(x, t)`` from the stationary axis OX0; the
    payload M_p sits at the tip.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(7.0, 5.2))
    ax.set_aspect("equal")
    ax.axis("off")
    th = np.deg2rad(theta_deg)
    L = 4.0
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    # stationary axes X0 O Y0
    ax.annotate("", xy=(5.2, 0), xytext=(-0.9, 0), arrowprops=dict(arrowstyle="-|>", color="0.3"))
    ax.annotate("", xy=(0, 3.7), xytext=(0, -0.9), arrowprops=dict(arrowstyle="-|>", color="0.3"))
    ax.text(5.25, -0.05, "$X_0$", va="top")
    ax.text(-0.15, 3.7, "$Y_0$", ha="right")
    # moving axes X O Y (rotated by theta)
    for vec, name in (((5.0, 0.0), "$X$"), ((0.0, 2.2), "$Y$")):
        end = rot @ np.array(vec)
        ax.annotate("", xy=end, xytext=(0, 0), arrowprops=dict(arrowstyle="-|>", color="tab:blue", ls="--"))
        ax.text(*(end * 1.04), name, color="tab:blue")
    # beam: clamped to the hub tangent to X, bending away from it (first-mode-like shape)
    xs = np.linspace(0, L, 100)
    defl = deflection * L * (1.5 * (xs / L) ** 2 - 0.5 * (xs / L) ** 3) * -1.0
    beam = rot @ np.vstack([xs, defl])
    ax.plot(beam[0], beam[1], color="0.15", lw=4, solid_capstyle="round")
    # hub and payload
    ax.add_patch(Circle((0, 0), 0.42, fc="0.75", ec="0.2", lw=1.2, zorder=3))
    ax.text(-0.55, -0.55, "hub, $I_h$", ha="right", va="top")
    tip = beam[:, -1]
    ax.add_patch(Circle(tip, 0.2, fc="tab:red", ec="0.2", zorder=4))
    ax.text(tip[0] + 0.28, tip[1] + 0.1, "payload $M_p$", va="bottom")
    # torque tau(t) around the hub
    ax.add_patch(
        FancyArrowPatch((0.62, -0.35), (-0.2, 0.7), connectionstyle="arc3,rad=0.7",
                        arrowstyle="-|>", mutation_scale=12, color="tab:green", lw=1.4, zorder=5)
    )
    ax.text(0.75, 0.55, r"$\tau(t)$", color="tab:green")
    # theta arc
    arc_t = np.linspace(0, th, 30)
    ax.plot(1.6 * np.cos(arc_t), 1.6 * np.sin(arc_t), color="tab:blue", lw=1)
    ax.text(1.75 * np.cos(th / 2), 1.75 * np.sin(th / 2), r"$\theta(t)$", color="tab:blue", va="center")
    # w(x, t) at a point x along the arm
    i = 70
    p_beam = beam[:, i]
    p_axis = np.array([p_beam[0], 0.0])
    ax.annotate("", xy=p_beam, xytext=p_axis, arrowprops=dict(arrowstyle="<->", color="tab:purple"))
    ax.text(p_beam[0] + 0.08, p_beam[1] / 2, "$w(x,t)$", color="tab:purple", va="center")
    p_x = rot @ np.array([xs[i], 0.0])
    ax.annotate("", xy=p_beam, xytext=p_x, arrowprops=dict(arrowstyle="<->", color="tab:orange"))
    ax.text(p_x[0] - 0.1, (p_x[1] + p_beam[1]) / 2 + 0.05, r"$\vartheta(x,t)$", color="tab:orange",
            ha="right", va="center")
    ax.text(*(rot @ np.array([L / 2, 0.35])), "$E, I, \\rho$, length $L$", rotation=theta_deg,
            ha="center", va="bottom", fontsize=9)
    ax.text(-0.2, -0.25, "O", ha="right", va="top")
    ax.set_xlim(-1.6, 6.2)
    ax.set_ylim(-1.2, 3.9)
    ax.set_title("Fig. 1 - single-link flexible manipulator")
    return fig
