"""The Explorer: ipywidgets controls wired to explore and the live figure, with a metrics table."""

from __future__ import annotations

import dataclasses
import html
import time

import numpy as np

from .._checks import check_instance
from . import _lab
from ._compute import explore
from ._figure import LivePlot
from ._settings import CONTROLLERS, DISTURBANCES, PLANTS, REFERENCES, ExplorerResult, ExplorerSettings

__all__ = ["Explorer"]

#: The explorer's own style, scoped to its widget. ipywidgets greys a disabled control out by
#: opacity: a slider's track to 0.35, a text box or a drop-down to 0.6 (``--jp-widgets-disabled-
#: opacity``), whose text Chromium already draws at 30 % grey: too faint to read. A disabled
#: control here (the class ``fa-disabled``) keeps 0.75 and dark text on a grey ground, its
#: description in italics: still visibly off, and legible.
_CSS = """<style>
.fa-explorer { --jp-widgets-disabled-opacity: 0.75; }
.fa-explorer .fa-disabled [disabled].noUi-target { opacity: 0.75; }
.fa-explorer .fa-disabled input:disabled,
.fa-explorer .fa-disabled select:disabled { color: #222; -webkit-text-fill-color: #222; background: #eee; }
.fa-explorer .fa-disabled .widget-label,
.fa-explorer .fa-disabled .widget-readout { color: #444; font-style: italic; }
.fa-explorer .fa-payload-estimate { color: #222; padding-left: 8px; }
</style>"""


def _metrics_html(r: ExplorerResult, update_ms: float) -> str:
    if r.settings.plant == "arm_loop":
        items = {
            "plant": PLANTS[r.settings.plant],
            "payload": f"{1000 * r.settings.payload:g} g",
            "controller": CONTROLLERS[r.settings.controller],
            "load_torque": f"{r.settings.load_torque:g} N m at 3.5 s",
            "settling_time": f"{r.settling_time:.3f} s" if np.isfinite(r.settling_time) else "not settled",
            "residual_rms": f"{1e3 * r.residual_rms:.3f} mm",
            "peak_torque": (f"{np.max(np.abs(r.control_torque)):.3f} N m"
                            if np.all(np.isfinite(r.control_torque)) else "n/a"),
            "max_pole": f"{r.max_pole:.6f}",
            "resonances": ", ".join(f"{f:.2f}" for f in r.resonances) + " Hz",
            "update_ms": f"{update_ms:.0f} ms",
        }
        return _html_table(items, r.message)
    kp, ki, kd = r.gains
    items = {
        "plant": PLANTS[r.settings.plant],
        "payload": f"{1000 * r.settings.payload:g} g",
        "overshoot": f"{r.overshoot:.2f} %" if np.isfinite(r.overshoot) else "n/a",
        "steady_state_error": f"{r.steady_state_error:.3g}",
        "gains": f"Kp={kp:.4g}, Ki={ki:.4g}, Kd={kd:.4g}",
        "phase_margin": f"{r.phase_margin:.1f} deg" if np.isfinite(r.phase_margin) else "manual",
        "resonances": ", ".join(f"{f:.2f}" for f in r.resonances) + " Hz",
        "update_ms": f"{update_ms:.0f} ms",
    }
    return _html_table(items, r.message)


def _html_table(items: dict, message: str) -> str:
    rows = "".join(
        f"<tr><td>{html.escape(k.replace('_', ' '))}</td><td data-name='{k}'>{html.escape(v)}</td></tr>"
        for k, v in items.items()
    )
    note = f"<p style='color:#a00'>{html.escape(message)}</p>" if message else ""
    return f"<table class='fa-metrics-table'>{rows}</table>{note}"


class Explorer:
    """The ipywidgets dashboard. ``Explorer().widget`` is what notebook 07 displays.

    ``controls`` maps each :class:`ExplorerSettings` field to its widget (``"payload_g"``: the
    ``payload`` field's slider, in grams; beside it the label ``payload_estimate`` shows, for
    the plant ``"arm_loop"``, :attr:`ExplorerResult.payload_estimate`); changing a value
    recomputes (sliders use ``continuous_update=False``). ``last_result`` and ``metrics.value``
    hold what is shown, so tests can check them.
    """

    def __init__(self, settings: ExplorerSettings = ExplorerSettings()):
        import ipywidgets as w

        check_instance("settings", settings, ExplorerSettings)

        s = settings
        # wide enough for the longest description, "torque amplitude (N m)", in full
        style = {"description_width": "175px"}
        lay = w.Layout(width="450px")
        slider = dict(continuous_update=False, style=style, layout=lay)

        def dropdown(choices, value, description):  # shows the labels, holds the keys
            return w.Dropdown(
                options=[(v, k) for k, v in choices.items()],
                value=value,
                description=description,
                style=style,
                layout=lay,
            )

        self.controls = {
            "payload_g": w.FloatSlider(
                1000 * s.payload, min=0, max=100, step=5, description="payload (g)", **slider
            ),
            "torque_amplitude": w.FloatSlider(
                s.torque_amplitude,
                min=0.05,
                max=1.0,
                step=0.05,
                description="torque amplitude (N m)",
                **slider,
            ),
            "pulse_width": w.FloatSlider(
                s.pulse_width, min=0.05, max=0.4, step=0.05, description="pulse width (s)", **slider
            ),
            "n_segments": w.IntSlider(
                s.n_segments, min=8, max=40, step=2, description="FD segments", **slider
            ),
            "plant": dropdown(PLANTS, s.plant, "plant model"),
            "reference": dropdown(REFERENCES, s.reference, "reference"),
            "auto_tune": w.Checkbox(s.auto_tune, description="auto-tune the PID", style=style, layout=lay),
            "phase_margin": w.FloatSlider(
                s.phase_margin, min=30, max=85, step=5, description="phase margin (deg)", **slider
            ),
            "kp": w.FloatText(s.kp, description="manual Kp", style=style, layout=lay),
            "ki": w.FloatText(s.ki, description="manual Ki", style=style, layout=lay),
            "kd": w.FloatText(s.kd, description="manual Kd", style=style, layout=lay),
            "disturbance": dropdown(DISTURBANCES, s.disturbance, "disturbance"),
            "controller": dropdown(CONTROLLERS, s.controller, "vibration controller"),
            "load_torque": w.FloatSlider(
                s.load_torque, min=-1.0, max=1.0, step=0.05, description="load torque step (N m)", **slider
            ),
        }
        self.controls["payload_g"].add_class("fa-payload")
        #: Beside the payload slider: the payload the arm's first slew estimates (plant "arm_loop").
        self.payload_estimate = w.Label(
            "", tooltip="the payload estimated from the hub angle and the torque of a first slew (RLS)"
        )
        self.payload_estimate.add_class("fa-payload-estimate")
        self.metrics = w.HTML()
        self.metrics.add_class("fa-metrics")
        from matplotlib.figure import Figure

        self._live = LivePlot(Figure(figsize=(12, 3.8), dpi=72))
        self.plot = w.Image(format="png")
        self.plot.add_class("fa-plot")
        self.last_result: ExplorerResult | None = None
        self._settings = s
        self._enable()
        for c in self.controls.values():
            c.observe(self._on_change, names="value")
        rows = [w.HBox([c, self.payload_estimate]) if k == "payload_g" else c
                for k, c in self.controls.items()]  # fmt: skip
        panel = w.VBox(rows)
        self.widget = w.VBox([w.HBox([panel, self.metrics]), self.plot, w.HTML(_CSS)])
        self.widget.add_class("fa-explorer")
        self.update()

    def settings(self) -> ExplorerSettings:
        """The settings the controls currently show."""
        values = {k: c.value for k, c in self.controls.items()}
        values["payload"] = values.pop("payload_g") / 1000  # the slider shows grams
        return dataclasses.replace(self._settings, **values)

    #: The class of a disabled control, styled by the explorer's CSS to stay legible.
    DISABLED_CLASS = "fa-disabled"

    #: The controls a plant "arm_loop" does not use, and those only it uses.
    _PID_ONLY = ("torque_amplitude", "pulse_width", "reference", "auto_tune", "phase_margin", "disturbance")
    _LOOP_ONLY = ("controller", "load_torque")

    def _enable(self):
        """Grey out (``disabled``) what the current settings do not use: the manual gains while
        auto-tune is on, the phase margin while it is off, and per kind of plant its controls."""
        loop = self.controls["plant"].value == "arm_loop"
        auto = self.controls["auto_tune"].value
        for name in ("kp", "ki", "kd"):
            self.controls[name].disabled = loop or auto
        for name in self._PID_ONLY:
            self.controls[name].disabled = loop
        self.controls["phase_margin"].disabled = loop or not auto
        for name in self._LOOP_ONLY:
            self.controls[name].disabled = not loop
        for c in self.controls.values():  # legible when disabled (see _CSS)
            (c.add_class if c.disabled else c.remove_class)(self.DISABLED_CLASS)

    def _on_change(self, change):
        self._enable()
        self.update()

    def update(self) -> ExplorerResult:
        """Recompute and redraw; return the new result (a bad value shows its error instead)."""
        start = time.perf_counter()
        if self.controls["plant"].value == "arm_loop" and not _lab.designs_made():
            # the first choice of the lab loop designs its controllers: say so while it does
            self.metrics.value = (
                "<p>designing the vibration controllers on the identified models (about 10 s, "
                "once a session; minutes more if the models are not on disk yet)...</p>"
            )
        try:
            result = explore(self.settings())
        except ValueError as exc:
            self.metrics.value = f"<p style='color:#a00'>{html.escape(str(exc))}</p>"
            return self.last_result
        self._live.draw(result)
        self.plot.value = self._live.png()
        self.last_result = result
        estimate = result.payload_estimate
        self.payload_estimate.value = f"estimate: {1000 * estimate:.1f} g" if np.isfinite(estimate) else ""
        self.update_seconds = time.perf_counter() - start
        self.metrics.value = _metrics_html(result, 1e3 * self.update_seconds)
        return result
