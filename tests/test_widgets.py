"""The explorer's logic: set widget values, check the plotted data and the numbers move."""

import dataclasses

import numpy as np
import pytest

from flexarm import modes, widgets
from flexarm.params import ArmParameters


@pytest.fixture(scope="module")
def explorer():
    return widgets.Explorer()


def test_moving_the_payload_changes_the_model_the_gains_and_the_numbers(explorer):
    explorer.controls["payload_g"].value = 0.0
    before, html_before = explorer.last_result, explorer.metrics.value
    explorer.controls["payload_g"].value = 50.0
    after = explorer.last_result
    assert after.settings.payload == 0.05
    np.testing.assert_allclose(after.resonances, modes.natural_frequencies(ArmParameters(payload=0.05), 3))
    assert after.gains != before.gains  # the ARX model was re-identified and the PID re-tuned
    assert not np.array_equal(after.y_closed, before.y_closed)
    assert "50 g" in explorer.metrics.value and explorer.metrics.value != html_before
    assert explorer.plot.value[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_paper_model_does_not_see_the_payload():
    a = widgets.explore(widgets.ExplorerSettings(plant="eq16", payload=0.0, horizon=0.3))
    b = widgets.explore(widgets.ExplorerSettings(plant="eq16", payload=0.08, horizon=0.3))
    assert a.gains == b.gains
    np.testing.assert_array_equal(a.y_closed, b.y_closed)
    assert a.phase_margin == pytest.approx(60.0, abs=1.0)


def test_step_reference_with_auto_tuning_tracks_and_reports_overshoot():
    r = widgets.explore(widgets.ExplorerSettings(plant="arx", horizon=0.5))
    assert r.phase_margin == pytest.approx(60.0, abs=1.0)
    assert np.isfinite(r.overshoot) and r.overshoot > 0
    assert r.steady_state_error < 1e-6
    assert abs(r.y_closed[-1] - 1.0) < 1e-6


def test_manual_gains_are_used_as_given():
    r = widgets.explore(
        widgets.ExplorerSettings(plant="eq16", auto_tune=False, kp=-1e4, ki=-1e6, kd=0.0, horizon=0.2)
    )
    assert r.gains == (-1e4, -1e6, 0.0)
    assert np.isnan(r.phase_margin)


def test_a_disturbance_moves_the_controlled_output():
    calm = widgets.explore(widgets.ExplorerSettings(plant="arx", horizon=0.4))
    pushed = widgets.explore(widgets.ExplorerSettings(plant="arx", horizon=0.4, disturbance="step"))
    assert np.max(np.abs(pushed.disturbance)) == pytest.approx(0.1)
    before, after = calm.t < 0.2, (calm.t >= 0.2) & (calm.t < 0.21)  # the step comes at half the horizon
    np.testing.assert_array_equal(pushed.y_closed[before], calm.y_closed[before])
    assert np.max(np.abs(pushed.y_closed[after] - calm.y_closed[after])) > 0.05  # then is rejected
    assert abs(pushed.y_closed[-1] - calm.y_closed[-1]) < 1e-6


def test_the_arm_loop_diverges_and_says_so_instead_of_raising():
    r = widgets.explore(widgets.ExplorerSettings(plant="arm", horizon=0.6))
    assert "unstable closed loop: largest pole" in r.message and r.max_pole > 1.0
    assert np.isnan(r.overshoot) and np.isnan(r.steady_state_error)
    assert np.all(np.isfinite(r.y_open))  # the uncontrolled arm is fine


def test_plot_result_draws_three_panels():
    fig = widgets.plot_result(widgets.explore(widgets.ExplorerSettings(plant="eq16", horizon=0.2)))
    assert len(fig.axes) == 3
    assert len(fig.axes[0].lines[1].get_xdata()) <= 2001


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"payload": 0.15}, r"payload must be in \[0.0, 0.1\], got 0.15"),
        ({"plant": "rigid"},
         r"plant must be one of \('eq16', 'arx', 'narx', 'arm', 'arm_loop'\), got 'rigid'"),
        ({"n_segments": 4}, r"n_segments must be an integer in \[8, 40\], got 4"),
        ({"phase_margin": 90.0}, r"phase_margin must be in \(0.0, 90.0\), got 90.0"),
        ({"kp": float("nan")}, r"kp must be"),
        ({"controller": "pid"}, r"controller must be one of \('lqg', .*\), got 'pid'"),
        ({"load_torque": -1.5}, r"load_torque must be in \[-1.0, 1.0\], got -1.5"),
    ],
)
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        widgets.ExplorerSettings(**kwargs)


def test_a_bad_value_in_the_dashboard_shows_its_error(explorer):
    explorer.controls["kp"].value = float("inf")
    assert "kp must be finite" in explorer.metrics.value
    explorer.controls["kp"].value = 0.0


def test_the_uncontrolled_response_is_the_models_own_free_run():
    """The open loop keeps the model's one-sample delay (b0 = 0): y(0) = 0, as ARXModel.simulate."""
    from flexarm import arx, signals

    r = widgets.explore(widgets.ExplorerSettings(plant="eq16", horizon=0.3))
    u = signals.bang_bang(r.t, r.settings.torque_amplitude, 0.1, 0.4, 0.7) / 0.3  # normalised as the record
    np.testing.assert_allclose(r.y_open, arx.PAPER_EQ16.simulate(u), rtol=1e-12, atol=1e-15)
    assert r.y_open[np.argmax(u > 0)] == 0.0  # no direct feed-through


def test_a_diverging_uncontrolled_model_is_reported_not_raised(monkeypatch):
    from flexarm import pid

    def diverging(num, den):  # the free run's filter: 0 for 100 samples, then NaN
        return np.r_[np.zeros(100), np.nan], np.ones(1)

    # the free run of a transfer-function plant (not its loops) filters through pid.zinv_coefficients
    monkeypatch.setattr(pid, "zinv_coefficients", diverging)
    widgets.clear_caches()
    r = widgets.explore(widgets.ExplorerSettings(plant="eq16", horizon=0.3, phase_margin=55.0))
    widgets.clear_caches()
    assert "the uncontrolled model diverged at sample 100" in r.message
    assert np.all(np.isnan(r.frf_open)) and np.all(np.isfinite(r.frf_closed))


def _direct(s):
    """What the explorer must show for an LTI plant, computed here from flexarm's public API
    and the explorer's documented recipe, reading every field of the settings."""
    from flexarm import arx, datasets, fd, pid, signals

    params = ArmParameters(payload=s.payload)
    t = signals.time_vector(int(round(s.horizon / s.dt)), s.dt)
    u = signals.bang_bang(t, s.torque_amplitude, 0.1, 0.1 + s.pulse_width, 0.1 + 2 * s.pulse_width) / 0.3
    if s.plant == "eq16":
        model = arx.PAPER_EQ16
    else:  # order 2, recursive least squares on the first half of the arm's own record
        rec = datasets.paper_record(params=params, n_segments=s.n_segments, dt=s.dt)
        model = arx.ARXModel.fit(rec.u[: rec.n // 2], rec.y[: rec.n // 2], 2, 2, dt=s.dt)
    if s.plant == "arm":
        plant = pid.arm_plant(params, s.dt, n_segments=s.n_segments, u_scale=0.3, y_scale=rec.y_scale)
        y_open = fd.simulate(0.3 * u, s.dt, params, s.n_segments).tip_displacement / rec.y_scale
    else:
        plant, y_open = model.to_tf(), model.simulate(u)
    if s.auto_tune:
        ctrl = pid.tune_pid(model.to_tf(), s.phase_margin).controller
    else:
        ctrl = pid.DiscretePID(s.kp, s.ki, s.kd, dt=s.dt)
    r = signals.step(t, 1.0, 0.1) if s.reference == "step" else u
    d = {
        "none": np.zeros_like(t),
        "step": signals.step(t, 0.1, 0.5 * t[-1]),
        "repeating": signals.repeating_sequence(t, [0.0, 0.05, 0.1], [0.0, 0.1, 0.0]),
    }[s.disturbance]
    max_pole = np.abs(pid.closed_loop_poles(plant, ctrl)).max()
    y_closed = pid.closed_loop(plant, ctrl, r, d).y if max_pole < 1 else None
    return y_open, y_closed, (ctrl.kp, ctrl.ki, ctrl.kd), max_pole


def test_every_control_reaches_the_result_it_should():
    """A session that moves every control in turn, each result against :func:`_direct`: a
    control dropped from a cached part's key (ignored), or read from the wrong field, shows."""
    s = widgets.ExplorerSettings(plant="arx", horizon=0.3)
    session = [s]
    for change in (
        {"phase_margin": 50.0},
        {"reference": "bang_bang"},
        {"disturbance": "step"},
        {"torque_amplitude": 0.5},
        {"pulse_width": 0.1},
        {"disturbance": "repeating"},
        {"reference": "step"},
        {"payload": 0.03},
        {"n_segments": 16},
        {"horizon": 0.4},
        {"auto_tune": False, "kp": 2e3, "ki": 1e5},
        {"kd": 2.0},
        {"plant": "eq16", "auto_tune": True},
        {"plant": "arm"},
        {"payload": 0.06, "n_segments": 12, "pulse_width": 0.05},
    ):
        session.append(dataclasses.replace(session[-1], **change))
    for s in session:
        r = widgets.explore(s)
        y_open, y_closed, gains, max_pole = _direct(s)
        np.testing.assert_allclose(r.y_open, y_open, rtol=1e-9, atol=1e-12, err_msg=str(s))
        np.testing.assert_allclose(r.gains, gains, rtol=1e-12, err_msg=str(s))
        assert r.max_pole == pytest.approx(max_pole, rel=1e-12), s
        if y_closed is not None:
            np.testing.assert_allclose(r.y_closed, y_closed, rtol=1e-9, atol=1e-12, err_msg=str(s))


def test_a_change_recomputes_only_the_parts_that_see_it(monkeypatch):
    from flexarm import pid

    runs = {"free": 0, "loops": 0, "tunings": 0}

    def counting(name, f):
        def wrapped(*args, **kwargs):
            runs[name] += 1
            return f(*args, **kwargs)

        return wrapped

    # the free run of a transfer-function plant filters through pid.zinv_coefficients, once a run
    monkeypatch.setattr(pid, "zinv_coefficients", counting("free", pid.zinv_coefficients))
    monkeypatch.setattr(pid, "closed_loop", counting("loops", pid.closed_loop))
    monkeypatch.setattr(pid, "tune_pid", counting("tunings", pid.tune_pid))
    widgets.clear_caches()
    s = widgets.ExplorerSettings(plant="arx", horizon=0.2)
    changes = [
        (None, None, (1, 2, 1)),  # the free run; the step loop and the bang-bang one (its FRF); a tuning
        ("phase_margin", 50.0, (0, 2, 1)),  # the free run does not see the controller
        ("torque_amplitude", 0.6, (1, 1, 0)),  # nor does the step loop see the torque
        ("disturbance", "step", (0, 2, 0)),
        ("reference", "bang_bang", (0, 0, 0)),  # the bang-bang loop ran already
        ("payload", 0.02, (1, 1, 1)),  # a new arm: re-identified, re-tuned; one loop to run
    ]
    for field, value, counts in changes:
        if field is not None:
            s = dataclasses.replace(s, **{field: value})
        before = dict(runs)
        widgets.explore(s)
        assert tuple(runs[k] - before[k] for k in ("free", "loops", "tunings")) == counts, field
    widgets.clear_caches()


def test_a_narx_loop_that_does_not_settle_reports_no_overshoot():
    # the auto-tuned PI around the network bursts near the Nyquist rate to the end of the 1 s
    # horizon: step_metrics calls it not settled, so no overshoot (it used to print one against the
    # last sample of a burst) and no steady-state error
    r = widgets.explore(widgets.ExplorerSettings(plant="narx", horizon=1.0))
    assert "the closed loop does not settle within the horizon" in r.message
    assert np.isnan(r.overshoot) and np.isnan(r.steady_state_error)
    assert np.all(np.isfinite(r.y_closed))


# --- the plant "arm_loop": the vibration controllers on the FD arm in the lab loop -----------


def _arm_loop_direct(s):
    """The arm-loop plant's runs by the public API alone: arm_loop.simulate with the design's
    controller, command and anti-windup, the load-torque step at 3.5 s, the damped arm."""
    from flexarm import arm_loop

    designs = widgets.vibration_designs()
    params = ArmParameters(payload=s.payload, damping_ratio=0.01)
    settings = arm_loop.LoopSettings(n_segments=s.n_segments)

    def run(d, load):
        return arm_loop.simulate(
            d.controller, 6.5, inputs=d.inputs or None, reference=d.reference, feedforward=d.feedforward,
            disturbance=arm_loop.Disturbance(hub_torque_step=load, hub_torque_step_time=3.5),
            params=params, settings=settings, anti_windup_gain=d.anti_windup_gain,
        )  # fmt: skip

    return run(designs["bang_bang"], 0.0), run(designs[s.controller], s.load_torque)


@pytest.mark.parametrize(
    "change",
    [
        {},
        {"controller": "zvd_pd", "load_torque": -0.4},
        {"controller": "pd_deflection_rate", "payload": 0.05, "n_segments": 14},
    ],
)
def test_the_arm_loop_plant_is_arm_loop_simulate_with_the_design_and_the_load(change):
    s = dataclasses.replace(widgets.ExplorerSettings(plant="arm_loop", load_torque=0.3), **change)
    r = widgets.explore(s)
    opened, closed = _arm_loop_direct(s)
    np.testing.assert_array_equal(r.t, closed.t)
    np.testing.assert_allclose(r.y_open, opened.clean.tip_displacement, rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.y_closed, closed.clean.tip_displacement, rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.control_torque, closed.torque_applied, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(r.disturbance, np.where(closed.t >= 3.5 - 1e-9, s.load_torque, 0.0))
    assert np.max(np.abs(r.control_torque)) <= 1.0  # the drive's saturation
    assert np.isfinite(r.settling_time) and 0 < r.residual_rms < 0.05


def test_the_load_torque_moves_the_controlled_arm_after_its_step_only():
    base = widgets.ExplorerSettings(plant="arm_loop", controller="lqg", load_torque=0.0)
    a = widgets.explore(base)
    b = widgets.explore(dataclasses.replace(base, load_torque=0.5))
    before = a.t < 3.5 - 1e-9
    np.testing.assert_array_equal(a.y_closed[before], b.y_closed[before])
    np.testing.assert_array_equal(a.y_open, b.y_open)  # the uncontrolled slew runs without the load
    assert np.max(np.abs(b.y_closed[~before] - a.y_closed[~before])) > 1e-4  # m: the load pushes the tip
    # the LQG's feedback takes most of the load back, and its integral the rest, slowly: with the
    # estimator robustified (process noise 0.1, notebook 10) the integral's time constant is about
    # a minute, so the offset is a fraction of its peak and still shrinking at the end
    d = np.abs(b.y_closed - a.y_closed)
    assert d[-1] < 0.2 * d[~before].max()
    assert d[-1] < d[np.searchsorted(a.t, 5.0)]


def _frequency_response(sys, z):
    """``C (z I - A)^-1 B + D`` of a SISO state space, by a dense solve per frequency.

    Not ``control.frequency_response``: with slycot installed it evaluates by slycot's
    ``tb05ad`` (balancing and a Hessenberg form), which on the LQG loop (an integrator, a
    controller of condition number 6e6) is 7 % off at 0.1 Hz, where this solve and the
    explorer's modal evaluation agree to 1e-11."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    eye = np.eye(A.shape[0])
    return np.array([(C @ np.linalg.solve(zk * eye - A, B) + D)[0, 0] for zk in z])


#: Notebook 10's designs on its family of models (widgets.family_designs), checked together in
#: test_the_family_designs_run_in_the_explorer_as_arm_loop_simulate_runs_them: each arm-loop test
#: designs the controllers anew (some 10 s; conftest clears the caches after every test).
FAMILY = ("robust_pid", "scheduled", "min_time", "hinf", "lqg_ltr")


@pytest.mark.parametrize("controller", [c for c in widgets.CONTROLLERS if c not in FAMILY])
def test_the_load_torque_frf_is_python_controls_on_the_interconnection(controller):
    _check_load_torque_frf(controller)


def _check_load_torque_frf(controller):
    import control

    from flexarm import arm_loop

    s = widgets.ExplorerSettings(plant="arm_loop", controller=controller, payload=0.025, n_segments=16)
    r = widgets.explore(s)
    d = _explorer_design(controller, 0.025, 16)[0]
    settings = arm_loop.LoopSettings(n_segments=16)
    arm = arm_loop.arm_state_space(ArmParameters(payload=0.025, damping_ratio=0.01), settings)
    sensors = list(arm_loop.SENSORS)
    arm = control.ss(arm.A, arm.B, arm.C, arm.D, arm.dt, inputs=["u", "tip_force"], outputs=sensors)
    k = arm_loop.linear_controller(d.controller, d.inputs, settings.dt)
    drive = control.summing_junction(["torque", "load"], "u")
    inplist = ["load"] + (["reference"] if "reference" in d.inputs else [])
    loop = control.interconnect(
        [arm, k, drive], inplist=inplist, outlist=["tip_deflection"], check_unused=False
    )
    z = np.exp(1j * 2 * np.pi * r.frf_freq * settings.dt)
    closed = np.abs(_frequency_response(loop[0, 0], z))
    opened = np.abs(_frequency_response(arm[sensors.index("tip_deflection"), 0], z))
    np.testing.assert_allclose(r.frf_closed, closed, rtol=1e-8, err_msg=controller)
    np.testing.assert_allclose(r.frf_open, opened, rtol=1e-10, err_msg=controller)
    assert r.max_pole == pytest.approx(np.max(np.abs(loop.poles())), abs=1e-9), controller
    # feedback damps the arm's first resonance against the load (all but the pure-PID tip loops)
    first = np.argmin(np.abs(r.frf_freq - r.resonances[0]))
    if controller == "hinf":  # its S/KS weights shape the hub angle's loop: 13.4 dB at the tip
        assert r.frf_closed[first] < 0.25 * r.frf_open[first], controller  # by 12 dB at least
    elif controller not in ("pid_tip", "pid_optimised"):
        assert r.frf_closed[first] < 0.2 * r.frf_open[first], controller  # by 14 dB at least


def _legible_when_disabled(controls):
    """Each disabled control, and only those, carries the explorer's class that keeps it legible."""
    return all((widgets.Explorer.DISABLED_CLASS in c._dom_classes) is c.disabled for c in controls.values())


def test_the_gains_are_greyed_out_while_auto_tune_is_on(explorer):
    c = explorer.controls
    for plant in ("arx", "eq16", "arx"):
        c["plant"].value = plant
        for auto in (True, False, True):
            c["auto_tune"].value = auto
            assert [c[k].disabled for k in ("kp", "ki", "kd")] == [auto] * 3
            assert c["phase_margin"].disabled is (not auto)
            assert c["controller"].disabled and c["load_torque"].disabled
            assert _legible_when_disabled(c)
    c["plant"].value = "arm_loop"
    pid_only = ("kp", "ki", "kd", "auto_tune", "phase_margin", "reference", "disturbance")
    assert all(c[k].disabled for k in pid_only)
    assert not c["controller"].disabled and not c["load_torque"].disabled
    assert _legible_when_disabled(c)
    c["controller"].value = "pd_deflection_rate"
    assert explorer.last_result.settings.controller == "pd_deflection_rate"
    assert "hub PD + tip-deflection rate" in explorer.metrics.value
    c["plant"].value = "arx"
    assert c["controller"].disabled and c["kp"].disabled  # auto-tune is on
    assert _legible_when_disabled(c)


def test_the_disabled_style_is_in_the_explorer_and_keeps_controls_legible(explorer):
    import re

    css = "".join(c.value for c in explorer.widget.children if "<style>" in getattr(c, "value", ""))
    # ipywidgets' own: 0.6 for text boxes and drop-downs, 0.35 for a slider's track; here legible,
    # and still visibly off (tests/test_browser.py measures the opacity Chromium draws with)
    inputs = re.search(r"--jp-widgets-disabled-opacity: ([0-9.]+);", css)
    slider = re.search(r"\.fa-disabled \[disabled\]\.noUi-target \{ opacity: ([0-9.]+); \}", css)
    assert inputs and slider
    assert all(0.6 <= float(m.group(1)) < 1.0 for m in (inputs, slider))
    # the widest description, in full: tests/test_browser.py checks no label is cut in Chromium
    assert explorer.controls["torque_amplitude"].style.description_width == "175px"


@pytest.mark.parametrize(
    "settings",
    [widgets.ExplorerSettings(plant="arx", horizon=0.3),
     widgets.ExplorerSettings(plant="arx", horizon=0.3, disturbance="step", phase_margin=45.0),
     widgets.ExplorerSettings(plant="arm_loop", controller="zvd_pd"),
     widgets.ExplorerSettings(plant="arm_loop", controller="pid_tip", load_torque=-0.3)],
)
def test_the_torque_axis_is_scaled_to_the_curve(settings):
    fig = widgets.plot_result(widgets.explore(settings))
    ax_u = fig.axes[1]
    x, u = ax_u.lines[0].get_data()
    lo, hi = ax_u.get_ylim()
    assert lo < u.min() and u.max() < hi  # contains the curve
    assert hi - lo <= 1.2 * (u.max() - u.min())  # and is not much wider than it


def test_torque_limits_of_flat_and_empty_curves():
    assert widgets.torque_limits([0.5, 0.5]) == pytest.approx((0.45, 0.55))
    assert widgets.torque_limits([0.0, 0.0]) == (-1.0, 1.0)
    assert widgets.torque_limits([np.nan]) == (-1.0, 1.0)
    assert widgets.torque_limits([-1.0, np.inf, 3.0]) == pytest.approx((-1.32, 3.32))


# --- notebook 10's family of designs and the payload estimate (plant "arm_loop") ------------


def _explorer_design(controller, payload, n_segments):
    """The design and task the explorer runs, by the public API: a fixed design as it is, a
    scheduled one designed for its own estimate at ``payload`` (the payload is never given)."""
    from flexarm import arm_loop, vibration

    task = vibration.SlewTask(step=0.0, impulse=0.0)
    if controller in ("scheduled", "min_time"):
        return widgets.family_designs()[controller].for_payload(
            payload, task, settings=arm_loop.LoopSettings(n_segments=n_segments)
        )
    designs = {**widgets.vibration_designs(), **widgets.family_designs()}
    return designs[controller], task


def test_the_family_designs_run_in_the_explorer_as_arm_loop_simulate_runs_them():
    from flexarm import arm_loop

    for controller in FAMILY:
        s = widgets.ExplorerSettings(plant="arm_loop", controller=controller, payload=0.04, load_torque=0.3,
                                     n_segments=16)
        r = widgets.explore(s)
        design, task = _explorer_design(controller, 0.04, 16)
        closed = arm_loop.simulate(
            design.controller, task.horizon, inputs=design.inputs, reference=design.reference,
            feedforward=design.feedforward,
            disturbance=arm_loop.Disturbance(hub_torque_step=0.3, hub_torque_step_time=3.5),
            params=ArmParameters(payload=0.04, damping_ratio=0.01),
            settings=arm_loop.LoopSettings(n_segments=16), anti_windup_gain=design.anti_windup_gain,
        )  # fmt: skip
        y, u = closed.clean.tip_displacement, closed.torque_applied
        np.testing.assert_allclose(r.y_closed, y, rtol=0, atol=1e-15, err_msg=controller)
        np.testing.assert_allclose(r.control_torque, u, rtol=0, atol=1e-15, err_msg=controller)
        assert r.max_pole < 1.0 and not r.message, controller  # all five are stable at 40 g (notebook 10)
        # each slew settles (no bound on the vibration: lqg_ltr's tip rings at 16 mm RMS)
        assert np.isfinite(r.settling_time), controller
        if controller in ("scheduled", "min_time"):
            # designed for the estimate the explorer shows, and meeting notebook 10's goal for them
            # at 40 g, off the family's grid: measured 0.63 / 0.48 s, 0.13 / 0.14 mm
            assert design.parameters["payload_estimate"] == pytest.approx(r.payload_estimate, rel=1e-12)
            assert r.settling_time <= 0.8 and r.residual_rms <= 5e-4, controller
        _check_load_torque_frf(controller)
    # notebook 10: designed on the 25 g model, hinf holds 25-100 g; at 0 g a pole leaves the unit circle
    r = widgets.explore(widgets.ExplorerSettings(plant="arm_loop", controller="hinf", payload=0.0))
    assert r.max_pole > 1.0 and "unstable closed loop: largest pole" in r.message


def test_the_minimum_time_slew_is_shorter_and_so_is_its_reference():
    base = widgets.ExplorerSettings(plant="arm_loop", controller="scheduled", payload=0.0)
    slow = widgets.explore(base)
    fast = widgets.explore(dataclasses.replace(base, controller="min_time"))
    # the rigid slew each design runs, from 0.1 s: 0.6 s, and 2 sqrt(theta J / (0.9 N m)) with the
    # estimated J (0.27 g high), rounded up to an even number of 1 ms samples
    end = {r.settings.controller: r.t[np.argmax(r.reference >= r.reference[-1] - 1e-12)]
           for r in (slow, fast)}  # fmt: skip
    assert end["scheduled"] == pytest.approx(0.7, abs=1.5e-3)
    j = ArmParameters().total_inertia
    assert end["min_time"] - 0.1 == pytest.approx(2 * np.sqrt(0.5 * j / 0.9), abs=4e-3)
    assert fast.settling_time < slow.settling_time
    assert np.max(np.abs(fast.control_torque)) <= 1.0


def test_the_payload_estimate_beside_the_slider_is_near_the_true_payload(explorer):
    """The label shows the first slew's estimate. Measured on the default 20-segment arm: 0.27,
    0.34, 0.79, 1.03 and 1.11 g high at 0, 10, 40, 75 and 100 g (3.4 % of 10 g, 1.1 % of
    100 g); asserted: within 1.2 g, and within 3.5 % from 10 g up (not 5 % of every payload:
    at 5 g the 0.3 g offset is 6 %)."""
    c = explorer.controls
    c["plant"].value = "arm_loop"
    for grams in (0.0, 10.0, 40.0, 75.0, 100.0):
        c["payload_g"].value = grams
        label = explorer.payload_estimate.value
        estimate = float(label.removeprefix("estimate: ").removesuffix(" g"))
        assert label == f"estimate: {1000 * explorer.last_result.payload_estimate:.1f} g"
        assert abs(estimate - grams) <= 1.2, label
        if grams >= 10:
            assert abs(estimate - grams) <= 0.035 * grams, label
    c["controller"].value = "zvd_pd"  # whichever controller is chosen: the first slew's
    assert explorer.payload_estimate.value == label
    c["plant"].value = "arx"  # the PID plants estimate nothing
    assert explorer.payload_estimate.value == ""
    c["payload_g"].value = 0.0
    c["controller"].value = "lqg"


def test_clear_caches_rebuilds_the_family_designs():
    before = widgets.family_designs()
    assert widgets.family_designs()["scheduled"] is before["scheduled"]  # built once
    widgets.clear_caches()
    after = widgets.family_designs()
    assert after["scheduled"] is not before["scheduled"]
    np.testing.assert_array_equal(after["scheduled"].family.inertias, before["scheduled"].family.inertias)
