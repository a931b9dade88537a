"""Tests of flexarm.vibration: shapers, LQG, margins, export, metrics, the optimiser."""

import dataclasses
import math

import control
import numpy as np
import pytest
from scipy import signal

from flexarm import arm_loop, ident, vibration
from flexarm.params import ArmParameters
from flexarm.pid import DiscretePID

TS = 1e-3


def _second_order(f_hz, zeta, dt=TS):
    wn = 2 * math.pi * f_hz
    return signal.cont2discrete(([wn * wn], [1.0, 2 * zeta * wn, wn * wn]), dt, method="zoh")


def _toy_models(j=0.05, f_hz=10.0, zeta=0.02, length=0.96):
    """A rigid body plus one flexible mode, torque -> (hub angle, tip deflection), at 1 ms."""
    wn = 2 * math.pi * f_hz
    # states: theta, theta', q, q' (modal); the mode is driven by the torque and seen in both
    A = np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, -wn * wn, -2 * zeta * wn]], dtype=float)
    B = np.array([[0.0], [1 / j], [0.0], [1.0]])
    C = np.array([[1.0, 0, 0.02, 0], [0, 0, -0.05, 0]])
    sysd = control.c2d(control.ss(A, B, C, np.zeros((2, 1))), TS, "zoh")
    Ad, Bd, Cd = (np.asarray(m) for m in (sysd.A, sysd.B, sysd.C))
    g_th = control.ss(Ad, Bd, Cd[:1], [[0.0]], TS)
    g_d = control.ss(Ad, Bd, Cd[1:], [[0.0]], TS)
    g_w = control.ss(Ad, Bd, Cd[1:] + length * Cd[:1], [[0.0]], TS)
    plant = control.ss(Ad, Bd, Cd, np.zeros((2, 1)), TS, inputs=["torque"],
                       outputs=["hub_angle", "tip_deflection"])  # fmt: skip
    return vibration.IdentifiedModels(
        hub_angle=g_th, tip_deflection=g_d, tip_displacement=g_w, plant=plant,
        resonances_hz=np.array([f_hz]), damping=np.array([zeta]), inertia=j, fit_percent={},
        dt=TS, damping_ratio=zeta, snr_db=40.0, payload=0.0, order=4,
    )  # fmt: skip


# --- shapers -------------------------------------------------------------------------------


@pytest.mark.parametrize("maker", [vibration.zv_shaper, vibration.zvd_shaper])
@pytest.mark.parametrize("zeta", [0.0, 0.01, 0.1])
def test_shaper_amplitudes_sum_to_one_and_cancel_their_mode(maker, zeta):
    sh = maker(11.8, zeta)
    assert sh.amplitudes.sum() == pytest.approx(1.0, abs=1e-15)
    assert np.all(sh.amplitudes > 0) and sh.times[0] == 0.0 and np.all(np.diff(sh.times) > 0)
    assert vibration.residual_vibration(sh, 11.8, zeta) < 1e-12
    # another mode is not cancelled
    assert vibration.residual_vibration(sh, 20.0, zeta) > 1e-2


def test_zvd_is_more_robust_than_zv_to_a_mistuned_frequency():
    zv, zvd = vibration.zv_shaper(10.0, 0.02), vibration.zvd_shaper(10.0, 0.02)
    assert vibration.residual_vibration(zvd, 11.0, 0.02) < 0.5 * vibration.residual_vibration(zv, 11.0, 0.02)


@pytest.mark.parametrize("maker", [vibration.zv_shaper, vibration.zvd_shaper])
def test_shaped_step_leaves_a_second_order_system_at_rest(maker):
    zeta = 0.05
    wd = math.pi / (25 * TS)  # half a damped period = 25 samples: impulses on the grid
    f_hz = wd / math.sqrt(1 - zeta**2) / (2 * math.pi)
    sh = maker(f_hz, zeta)
    np.testing.assert_allclose(sh.times / TS, np.round(sh.times / TS), atol=1e-9)
    num, den, _ = _second_order(f_hz, zeta)
    step = np.ones(400)
    shaped = vibration.shape(step, TS, sh)
    assert shaped[-1] == pytest.approx(1.0, abs=1e-14)
    tail = slice(int(round(sh.times[-1] / TS)) + 1, None)
    y_raw = signal.lfilter(num[0], den, step)
    y_shaped = signal.lfilter(num[0], den, shaped)
    raw = np.max(np.abs(y_raw[tail] - 1.0))
    assert np.max(np.abs(y_shaped[tail] - 1.0)) < 1e-9 * raw


def test_shape_splits_an_impulse_between_samples():
    sh = vibration.Shaper(np.array([0.0, 2.5 * TS]), np.array([0.5, 0.5]))
    out = vibration.shape(np.r_[1.0, np.zeros(5)], TS, sh)
    np.testing.assert_allclose(out, [0.5, 0, 0.25, 0.25, 0, 0])


def test_bang_bang_and_rigid_trajectory_reach_the_slew():
    task = vibration.SlewTask()
    j = 0.05
    a = 4 * task.angle * j / task.duration**2
    u = vibration.bang_bang_command(task, a, TS)
    assert u.sum() == pytest.approx(0.0, abs=1e-12)
    theta = vibration.rigid_trajectory(u, TS, j)
    assert theta[-1] == pytest.approx(task.angle, rel=1e-9)
    with pytest.raises(ValueError, match="step_time"):
        vibration.SlewTask(step_time=1.0)


# --- metrics -------------------------------------------------------------------------------


def test_settling_time_of_a_first_order_step():
    tau = 0.2
    t = np.arange(0, 3, 1e-4)
    y = 1 - np.exp(-t / tau)
    assert vibration.settling_time(t, y, 1.0, 0.02) == pytest.approx(tau * math.log(50), abs=2e-4)
    assert vibration.settling_time(t, y, 2.0, 0.02) == math.inf
    assert vibration.settling_time(t, np.ones_like(t), 1.0, 0.02) == 0.0


def test_itae_of_a_constant_error():
    t = np.arange(1000) * TS
    assert vibration.itae(t, np.ones(1000)) == pytest.approx(np.sum(t) * TS)
    assert vibration.itae(t, -2 * np.ones(1000)) == pytest.approx(2 * np.sum(t) * TS)


def test_spectrum_peaks_at_a_sinusoid_with_its_amplitude():
    t = np.arange(2000) * TS
    y = 0.3 * np.sin(2 * np.pi * 25.0 * t)
    f, amp = vibration.spectrum(t, y, start=0.0, end=2.0)
    assert f[np.argmax(amp)] == pytest.approx(25.0, abs=0.05)
    assert amp.max() == pytest.approx(0.3 * 2.0 / 2, rel=1e-3)  # A T / 2


# --- designs on a known model --------------------------------------------------------------


def test_lqg_gains_are_python_controls():
    models = _toy_models()
    ctrl, aw, gains = vibration.lqg_design(
        models,
        tip_weight=1e-2,
        deflection_weight=1e-3,
        torque_weight=0.3,
        integral_weight=0.1,
        state_noise=0.0,
    )
    A, B = np.asarray(models.plant.A), np.asarray(models.plant.B)
    C = np.asarray(models.plant.C)
    n = A.shape[0]
    cw = C[1] + 0.96 * C[0]
    Aa = np.block([[A, np.zeros((n, 1))], [TS * C[:1], np.ones((1, 1))]])
    Ba = np.vstack([B, [[0.0]]])
    Q = np.zeros((n + 1, n + 1))
    Q[:n, :n] = np.outer(cw, cw) / 1e-4 + np.outer(C[1], C[1]) / 1e-6
    Q[n, n] = 100.0
    Q += 1e-9 * np.trace(Q) / (n + 1) * np.eye(n + 1)
    K, _, _ = control.dlqr(Aa, Ba, Q, [[1 / 0.09]], method="scipy")
    np.testing.assert_allclose(gains["K"], np.asarray(K)[0], rtol=1e-10)
    noise = arm_loop.SensorNoise()
    L, _, _ = control.dlqe(
        A, B, C, [[0.05**2]], np.diag([noise.hub_angle**2, noise.tip_deflection**2]), method="scipy"
    )
    np.testing.assert_allclose(gains["L"], L, rtol=1e-10)
    inputs = ("reference", "hub_angle", "tip_deflection")
    assert vibration.closed_loop_spectral_radius(ctrl, inputs, models=models) < 1.0
    # with integral action the hub settles on the reference despite a held torque on the model
    poles = np.linalg.eigvals(np.asarray(ctrl.A) - np.outer(aw, np.asarray(ctrl.C)[0]))
    assert np.max(np.abs(poles)) < 1.0


def test_margins_agree_with_python_control_on_the_loop():
    models = _toy_models()
    pd = DiscretePID(2.0, 0.0, 0.4, dt=TS, tf=5e-3)
    gm, pm = vibration.loop_margins(pd, ("reference", "hub_angle"), models, n_frequencies=20000)
    loop = control.series(pd.to_tf(), control.tf(models.hub_angle))
    # python-control's own frequency response of the series loop (its "poly" margins are lost
    # in rounding at the double pole z = 1)
    w = np.logspace(np.log10(2 * np.pi * 0.01), np.log10(np.pi / TS * 0.999), 20000)
    gm_ref, pm_ref, *_ = control.stability_margins(control.frd(loop(np.exp(1j * w * TS)), w))
    assert pm == pytest.approx(pm_ref, abs=0.05)
    assert gm == pytest.approx(20 * math.log10(gm_ref), abs=0.05)


def test_spectral_radius_on_the_arm_is_python_controls_closed_loop():
    pd = DiscretePID(1.5, 0.0, 0.3, dt=TS, tf=5e-3)
    params = ArmParameters(damping_ratio=0.01)
    rho = vibration.closed_loop_spectral_radius(pd, ("reference", "hub_angle"), params=params)
    arm = arm_loop.arm_state_space(params)
    g = control.ss(arm.A, np.asarray(arm.B)[:, :1], np.asarray(arm.C)[:1], [[0.0]], TS)
    cl = control.feedback(g, control.ss(pd.to_tf()))
    assert rho == pytest.approx(np.max(np.abs(np.linalg.eigvals(np.asarray(cl.A)))), abs=1e-9)
    assert rho < 1.0


def test_exported_controllers_reproduce_the_loop():
    models = _toy_models()
    task = vibration.SlewTask(horizon=6.5)
    settings = arm_loop.LoopSettings(torque_limit=math.inf, anti_windup=False)
    ctrl, aw, _ = vibration.lqg_design(models)
    pd = DiscretePID(1.0, 0.0, 0.2, dt=TS, tf=5e-3)
    ff = vibration.bang_bang_command(task, 0.2, TS)[:500]
    designs = {
        "lqg": vibration.ControllerDesign(
            "lqg", "feedback", ctrl, ("reference", "hub_angle", "tip_deflection"),
            np.full(500, 0.1), np.zeros(500), 0.5, aw, "",
        ),
        "pd": vibration.ControllerDesign("pd", "feedforward", pd, ("reference", "hub_angle"),
                                         np.full(500, 0.1), ff, 0.5, None, ""),
    }  # fmt: skip
    out = vibration.export_controllers(designs, settings)
    assert out["dt"] == TS and out["torque_limit"] == math.inf
    for name, des in designs.items():
        e = out["controllers"][name]
        assert e["inputs"] == list(des.inputs) and e["output"] == "torque" and e["dt"] == TS
        exported = control.ss(np.array(e["A"]), np.array(e["B"]), np.array(e["C"]), np.array(e["D"]), e["dt"])
        kw = dict(reference=des.reference, feedforward=des.feedforward, settings=settings,
                  params=ArmParameters(damping_ratio=0.01))  # fmt: skip
        a = arm_loop.simulate(
            des.controller, 0.5, inputs=des.inputs, anti_windup_gain=des.anti_windup_gain, **kw
        )
        b = arm_loop.simulate(
            exported, 0.5, inputs=tuple(e["inputs"]), anti_windup_gain=des.anti_windup_gain, **kw
        )
        scale = np.max(np.abs(a.torque_applied))
        np.testing.assert_allclose(b.torque_applied, a.torque_applied, rtol=0, atol=1e-12 * scale)


def test_optimiser_is_deterministic_and_improves_on_its_start():
    models = _toy_models()
    r = 0.96 * vibration.rigid_trajectory(
        vibration.bang_bang_command(vibration.SlewTask(), 0.3, TS), TS, 0.05
    )
    r = r[:1500]
    start = DiscretePID(1.0, 0.1, 0.3, dt=TS, tf=5e-3)
    a, ha = vibration.optimise_pid(models.tip_displacement, r, start, max_evaluations=25)
    b, hb = vibration.optimise_pid(models.tip_displacement, r, start, max_evaluations=25)
    assert (a.kp, a.ki, a.kd, a.tf) == (b.kp, b.ki, b.kd, b.tf)
    np.testing.assert_array_equal(ha, hb)
    assert len(ha) <= 26 and ha.min() < ha[0]


def test_designs_and_evaluation_on_a_known_model(capsys, progress_bar):
    models = _toy_models(j=ArmParameters().total_inertia)
    designs = vibration.design_controllers(models, optimiser_evaluations=8)
    assert {"bang_bang", "bang_bang_pd", "zv_pd", "zvd_pd", "pd_deflection_rate", "lqg"} <= set(designs)
    bb = designs["bang_bang"]
    # the open-loop torque turns the model's rigid body by the slew angle
    assert vibration.rigid_trajectory(bb.feedforward, TS, models.inertia)[-1] == pytest.approx(0.5, rel=1e-6)
    for name in ("zv_pd", "zvd_pd"):  # shaping keeps the torque's integral and the end angle
        d = designs[name]
        assert d.reference[-1] == pytest.approx(0.5, rel=1e-6)
        assert d.command_end > bb.command_end
    capsys.readouterr()
    table, runs = vibration.evaluate(designs, models, payloads=(0.0,))
    progress_bar(capsys.readouterr().err, "payloads", 1, 1)  # a bar over the payloads, by default
    assert len(table) == len(designs) and set(runs) == {(n, 0.0) for n in designs}
    ref = table.set_index("controller").loc["bang_bang"]
    # open loop: the arm's own modal damping, and less attenuation than under the weak PD
    np.testing.assert_allclose([ref.zeta_mode1, ref.zeta_mode2, ref.zeta_mode3], 0.01, rtol=1e-4)
    assert max(ref.att_mode1, ref.att_mode2, ref.att_mode3) < 0 and not ref.stable
    assert np.all(table["peak_torque"] <= 1.0)  # the drive's limit
    floor = vibration.floor_time(0.5, ArmParameters().total_inertia, 1.0)
    np.testing.assert_allclose(table["floor_time"], floor)
    np.testing.assert_allclose(table["settling_ratio"], table["settling_time"] / floor)


def test_evaluate_in_parallel_gives_the_in_process_table_and_its_bar(capsys, progress_bar):
    import pandas as pd
    from joblib import parallel_config

    models = _toy_models(j=ArmParameters().total_inertia)
    full = vibration.design_controllers(models, optimiser_evaluations=8)
    designs = {k: full[k] for k in ("bang_bang", "zv_pd")}
    here, _ = vibration.evaluate(designs, models, payloads=(0.01, 0.0), progress=False)
    assert capsys.readouterr().err == ""
    with parallel_config("threading"):  # joblib's parallel path, without starting processes
        there, _ = vibration.evaluate(designs, models, payloads=(0.01, 0.0), n_jobs=2)
    progress_bar(capsys.readouterr().err, "payloads", 2, 2)
    assert here["payload_g"].tolist() == [0, 10, 0, 10]
    pd.testing.assert_frame_equal(here, there)


def _toy_narx(a=0.95, b=0.05, eps=1e-3):
    """A one-neuron NARX network that is, to ``1e-6``, the lag ``y(t) = a y(t-1) + b u(t-1)``."""
    import torch

    from flexarm.narx import NARXModel

    net = NARXModel(1, 1, dt=TS)
    # [W1 (y, u), b1, W2, b2]: W2 tanh(eps (a y + b u)) ~ a y + b u
    net.set_flat(torch.tensor([eps * a, eps * b, 0.0, 1.0 / eps, 0.0], dtype=torch.float64))
    with torch.no_grad():
        net.u_range.copy_(torch.tensor([-1.0, 1.0], dtype=torch.float64))
        net.y_range.copy_(torch.tensor([-1.0, 1.0], dtype=torch.float64))
        net.configured.fill_(True)
    return net


def test_narx_optimiser_is_deterministic_bounded_and_improves_on_its_start():
    net = _toy_narx()
    r = np.r_[np.linspace(0.0, 0.2, 200), np.full(400, 0.2)]
    start = DiscretePID(0.5, 0.5, 0.0, dt=TS, tf=5e-3)
    a, ha = vibration.optimise_pid_narx(net, r, start, max_evaluations=30, search_factor=10.0)
    b, hb = vibration.optimise_pid_narx(net, r, start, max_evaluations=30, search_factor=10.0)
    assert (a.kp, a.ki, a.kd, a.tf) == (b.kp, b.ki, b.kd, b.tf)
    np.testing.assert_array_equal(ha, hb)
    assert len(ha) <= 31 and ha.min() < 0.9 * ha[0]
    # within a factor 10 of the start (ki and kp start at 0.5; kd at 0 is searched from 1e-6)
    assert 0.05 - 1e-12 <= a.kp <= 5.0 + 1e-12 and 0.05 - 1e-12 <= a.ki <= 5.0 + 1e-12
    assert a.kd <= 1e-5 + 1e-15
    # the returned PID tracks better on the network than the start
    from flexarm.pid import closed_loop

    t = np.arange(len(r)) * TS
    err = [vibration.itae(t, r - closed_loop(net, pid, r).y) for pid in (start, a)]
    assert err[1] < err[0]
    # a range at least the reference's changes nothing; a smaller one scales the simulation
    c, hc = vibration.optimise_pid_narx(net, r, start, max_evaluations=30, search_factor=10.0,
                                        output_range=1.0)
    np.testing.assert_array_equal(hc, ha)
    _, hd = vibration.optimise_pid_narx(net, r, start, max_evaluations=30, search_factor=10.0,
                                        output_range=0.02)
    assert not np.array_equal(hd, ha)


def test_narx_optimiser_refuses_bad_arguments():
    net, start = _toy_narx(), DiscretePID(0.5, 0.5, 0.0, dt=TS)
    r = np.linspace(0.0, 0.1, 50)
    with pytest.raises(ValueError, match="^network must be a NARXModel"):
        vibration.optimise_pid_narx(_toy_models().tip_displacement, r, start)
    with pytest.raises(ValueError, match="^search_factor must be > 1"):
        vibration.optimise_pid_narx(net, r, start, search_factor=1.0)
    with pytest.raises(ValueError, match="^max_evaluations"):
        vibration.optimise_pid_narx(net, r, start, max_evaluations=2)


def test_identified_narx_is_cached_and_reports_its_fits(tmp_path, monkeypatch):
    from flexarm import paths

    monkeypatch.setattr(paths, "CACHE", tmp_path)
    kw = dict(neurons=2, delays=2, epochs=2, parallel_epochs=2, chunk=100)
    a = vibration.identified_narx(**kw)
    assert len(list(tmp_path.glob("vibration_narx_*.npz"))) == 1
    b = vibration.identified_narx(**kw)
    np.testing.assert_array_equal(a.network.get_flat(), b.network.get_flat())
    assert a.fit_percent == b.fit_percent and a.stop == b.stop
    assert set(a.fit_percent) == {"series_parallel", "parallel"}
    assert set(a.fit_percent["parallel"]) == {"estimation", "chirp", "bang_bang"}
    assert a.network.dt == TS and a.output == "tip_displacement"
    # SI units: the output range is the record's, in metres (the slew's tip is under 1 m)
    assert 0.01 < a.output_range < 1.0
    assert float(a.network.y_range.abs().max()) == pytest.approx(a.output_range, rel=0.5)
    with pytest.raises(ValueError, match="^output must be one of"):
        vibration.identified_narx(output="tip")
    with pytest.raises(ValueError, match="^chunk"):
        vibration.identified_narx(chunk=0)


# --- honest metrics, designs at the floor ----------------------------------------------------


def test_frequency_response_is_python_controls():
    from flexarm.vibration._common import frequency_response

    rng = np.random.default_rng(0)
    A = rng.standard_normal((6, 6))
    A *= 0.95 / np.max(np.abs(np.linalg.eigvals(A)))
    B, C, D = rng.standard_normal((6, 3)), rng.standard_normal((2, 6)), rng.standard_normal((2, 3))
    sys_ = control.ss(A, B, C, D, TS)
    w = np.logspace(0, np.log10(np.pi / TS * 0.99), 300)
    got = frequency_response(A, B, C, D, TS, w)
    ref = sys_.frequency_response(w)
    expected = np.moveaxis(ref.magnitude * np.exp(1j * ref.phase), -1, 0)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)


def test_arm_margins_are_python_controls_on_the_fd_arm():
    pd = DiscretePID(1.5, 0.0, 0.3, dt=TS, tf=5e-3)
    params = ArmParameters(payload=0.05, damping_ratio=0.01)
    gm, pm = vibration.loop_margins(pd, ("reference", "hub_angle"), params=params, n_frequencies=20000)
    arm = arm_loop.arm_state_space(params)
    g = control.ss(arm.A, np.asarray(arm.B)[:, :1], np.asarray(arm.C)[:1], [[0.0]], TS)
    loop = control.series(control.ss(pd.to_tf()), g)
    w = np.logspace(np.log10(2 * np.pi * 0.01), np.log10(np.pi / TS * 0.999), 20000)
    resp = loop.frequency_response(w)
    gms, pms, *_ = control.stability_margins(
        control.frd(resp.magnitude * np.exp(1j * resp.phase), w), returnall=True
    )
    up = [x for x in np.atleast_1d(gms) if np.isfinite(x) and x > 1]
    assert gm == pytest.approx(20 * math.log10(min(up)) if up else math.inf, abs=0.05)
    pms = np.abs(np.mod(np.atleast_1d(pms) + 180, 360) - 180)
    assert pm == pytest.approx(float(np.min(pms)), abs=0.05)


def test_modal_damping_of_the_arm_alone_is_its_own():
    params = ArmParameters(payload=0.025, damping_ratio=0.02)
    zeta, rho, poles = vibration.modal_damping(None, (), params)
    np.testing.assert_allclose(zeta, 0.02, rtol=1e-4)
    assert rho == pytest.approx(1.0, abs=1e-12)  # the free rigid body
    assert math.isnan(vibration.integrator_time_constant(poles, TS))  # |p| = 1 is no integrator


def test_integrator_time_constant_and_stability_rule():
    assert vibration.integrator_time_constant([0.5, 1 - 1e-5], TS) == pytest.approx(TS / 1e-5, rel=1e-4)
    assert math.isnan(vibration.integrator_time_constant([0.5, 1 - 2e-4], TS))
    assert vibration.STABILITY_MARGIN == 1e-4


def test_disturbance_response_matches_a_chirp_on_the_nonlinear_loop():
    models = _toy_models(j=ArmParameters().total_inertia)
    design = vibration.two_dof_design(models, name="x")
    params = ArmParameters(damping_ratio=0.01)
    check = vibration.chirp_check(design, params, duration=20.0, segment=2.0, band_hz=(5.0, 40.0))
    assert check.peak_torque < 1.0  # the drive never saturated
    for f in vibration_modes(params)[:2]:
        near = np.abs(check.f - f) < 0.15 * f
        err = 20 * np.log10(check.measured[near].max() / check.predicted[near].max())
        assert abs(err) < 1.0


def vibration_modes(params):
    from flexarm import fd

    return fd.natural_frequencies(params, 20, 3)


def test_attenuation_of_the_reference_loop_is_zero():
    params = ArmParameters(payload=0.05, damping_ratio=0.01)
    ref, inputs = vibration.weakest_stabilising_pd(params)
    np.testing.assert_allclose(vibration.disturbance_attenuation(ref, inputs, params), 0.0, atol=1e-12)


def test_rate_gain_limit_is_where_the_hub_rate_loop_goes_unstable():
    params = ArmParameters(damping_ratio=0.01)
    limit = vibration.rate_gain_limit(params, TS)
    assert limit == pytest.approx(2 * params.hub_inertia / TS)
    inputs = ("reference", "hub_angle", "hub_velocity")
    radius = {}
    for kd in (0.9 * limit, 1.1 * limit):
        pd = control.ss([], [], [], [[0.0, -1.0, -kd]], TS)  # u = -theta - kd omega
        radius[kd] = vibration.closed_loop_spectral_radius(pd, inputs, params=params)
    assert radius[0.9 * limit] < 1.0 < radius[1.1 * limit]


def test_estimate_inertia_is_the_recursive_least_squares_and_exact_on_a_rigid_body():
    task = vibration.SlewTask()
    u = vibration.bang_bang_command(task, 0.3, TS)
    t = np.arange(len(u)) * TS
    theta = vibration.rigid_trajectory(u, TS, 0.07)
    _, j = vibration.estimate_inertia(t, theta, u, p0=1e9)
    assert j[-1] == pytest.approx(0.07, rel=1e-6)
    # the per-sample scalar RLS update gives the same estimates
    rng = np.random.default_rng(1)
    noisy = theta + 1e-3 * rng.standard_normal(len(t))
    tw, jw = vibration.estimate_inertia(t, noisy, u, start=0.1, end=2.0, p0=10.0)
    keep = (t >= 0.1 - 1e-12) & (t <= 2.0)
    y, uu = noisy[keep] - noisy[keep][0], u[keep]
    phi = vibration.rigid_trajectory(uu, TS, 1.0)
    b, p = 0.0, 10.0
    for k in range(len(y)):
        gain = p * phi[k] / (1.0 + phi[k] * p * phi[k])
        b += gain * (y[k] - phi[k] * b)
        p -= gain * phi[k] * p
    assert 1.0 / jw[-1] == pytest.approx(b, rel=1e-9)
    assert len(tw) == keep.sum()


def test_minimum_time_task_has_even_halves_and_respects_the_limit():
    task = vibration.SlewTask()
    fast = vibration.minimum_time_task(task, 0.0723, 1.0, headroom=0.9)
    n = round(fast.duration / TS)
    assert n % 2 == 0 and fast.duration >= vibration.floor_time(0.5, 0.0723, 0.9)
    assert fast.duration < vibration.floor_time(0.5, 0.0723, 0.9) + 2 * TS
    u = vibration.bang_bang_command(fast, 0.5 * 0.0723 / (fast.duration / 2) ** 2, TS)
    assert np.max(np.abs(u)) <= 0.9 and abs(u.sum()) < 1e-12  # no net impulse: the arm stops


def test_two_dof_reference_is_the_models_hub_prediction_and_ends_at_the_slew():
    from flexarm import ident

    models = _toy_models(j=0.05)
    d = vibration.two_dof_design(models, shaper="zvd", name="x")
    assert d.reference[-1] == pytest.approx(0.5, rel=1e-9)
    before = np.arange(len(d.reference)) * TS < d.command_end
    # during the command the reference is the model's own prediction (rigid part exact)
    pred = ident.free_run(models.hub_angle, d.feedforward)
    np.testing.assert_allclose(d.reference[before], pred[before], atol=1e-6)
    assert d.parameters["kd"] <= vibration.TAP_RATE_GAIN + 1e-12


def test_scheduled_family_interpolates_the_payload_linearly_in_inertia():
    grid = [_toy_models(j=0.05), _toy_models(j=0.08), _toy_models(j=0.14)]
    fam = vibration.ScheduledFamily(np.array([0.0, 0.03, 0.09]), tuple(grid), np.array([0.05, 0.08, 0.14]))
    assert fam.payload_of(0.065) == pytest.approx(0.015)
    assert fam.payload_of(0.17) == pytest.approx(0.12)  # extrapolated
    d = fam.design(0.065, name="s")
    assert d.parameters["inertia_estimate"] == 0.065 and d.parameters["inertia"] == 0.065
    assert d.reference[-1] == pytest.approx(0.5, rel=1e-9)


def test_scheduled_family_identifies_the_grid_in_order_with_a_bar(monkeypatch, capsys, progress_bar):
    from flexarm.vibration import _models

    calls = []

    def identified(payload, **identify):  # the grid's models, without identifying the FD arm
        calls.append((payload, identify))
        return _toy_models(j=0.05 + payload)

    monkeypatch.setattr(_models, "identified_models", identified)
    fam = vibration.scheduled_family([0.09, 0.0, 0.03], seed=3)
    progress_bar(capsys.readouterr().err, "grid payloads", 3, 3)
    assert calls == [(0.0, {"seed": 3}), (0.03, {"seed": 3}), (0.09, {"seed": 3})]
    np.testing.assert_allclose(fam.payloads, [0.0, 0.03, 0.09])
    np.testing.assert_allclose(fam.inertias, [0.05, 0.08, 0.14])
    vibration.scheduled_family([0.0, 0.03], progress=False)
    assert capsys.readouterr().err == ""
    with pytest.raises(TypeError, match="progress must be True or False, got 'yes'"):
        vibration.scheduled_family([0.0, 0.03], progress="yes")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"shaper": "zvdd"}, "shaper must be"),
        ({"weights": [0.5, 0.6]}, "weights must be"),
        ({"inertia": -1.0}, "inertia"),
    ],
)
def test_two_dof_design_refuses_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        vibration.two_dof_design(_toy_models(), **kwargs)


# --- another arm's identified model -----------------------------------------------------------


def _exact_arm(payload=0.0):
    """The FD arm's own linear state space from the torque (noise-free loop, no torque limit)."""
    import control

    settings = arm_loop.LoopSettings(noise=arm_loop.SensorNoise.off(), torque_limit=np.inf)
    params = ArmParameters(payload=payload, damping_ratio=0.01)
    arm = arm_loop.arm_state_space(params, settings)
    ss = control.ss(arm.A, np.asarray(arm.B)[:, :1], arm.C, np.asarray(arm.D)[:, :1], arm.dt,
                    outputs=list(arm.output_labels))
    return ss, params, settings


def test_as_identified_models_takes_a_state_space_with_named_outputs_and_refuses_without():
    import control

    ss, params, _ = _exact_arm()
    m = vibration.as_identified_models(ss, length=params.length)
    assert m.plant.output_labels == ["hub_angle", "tip_deflection"] and m.order == ss.nstates
    np.testing.assert_array_equal(np.asarray(m.plant.C), np.asarray(ss.C)[[0, 2]])
    # the tip displacement is deflection + L angle, as the arm's own sensor row
    np.testing.assert_allclose(np.asarray(m.tip_displacement.C)[0], np.asarray(ss.C)[3], atol=1e-12)
    assert m.resonances_hz[0] == pytest.approx(ident.resonances(ss[2, 0])[0][0], rel=1e-12)
    no_tip = r".*it has no 'tip_deflection' \(its outputs: \['hub_angle', 'y1'\]\)"
    outputs = r"^model must have the outputs \['hub_angle', 'tip_deflection'\] "
    with pytest.raises(ValueError, match=outputs + no_tip):
        vibration.as_identified_models(control.ss(ss.A, ss.B, np.asarray(ss.C)[:2], [[0.0], [0.0]], ss.dt,
                                                  outputs=["hub_angle", "y1"]))
    with pytest.raises(ValueError, match=r"it has no 'hub_angle' \(it has: \['tip_deflection'\]\)"):
        vibration.as_identified_models({"tip_deflection": ss[2, 0]})
    fed = control.ss(ss.A, ss.B, np.asarray(ss.C)[2:3], [[0.5]], ss.dt)
    feedthrough = r"^model must have no feed-through from the torque .*D = \[0.0, 0.5\]"
    with pytest.raises(ValueError, match=feedthrough):
        vibration.as_identified_models({"hub_angle": ss[0, 0], "tip_deflection": fed})
    with pytest.raises(ValueError, match=r"must be discrete with dt = 0.001 s, got dt = 0.002"):
        vibration.as_identified_models({"hub_angle": ss[0, 0], "tip_deflection": control.ss(
            ss.A, ss.B, np.asarray(ss.C)[2:3], [[0.0]], 0.002)})
    # two SISO models side by side: the same outputs, and the tip's own modes
    side = vibration.as_identified_models({"hub_angle": ss[0, 0], "tip_deflection": ss[2, 0]})
    u = np.random.default_rng(0).standard_normal(400) * 0.1
    np.testing.assert_allclose(ident.free_run(side.tip_deflection, u), ident.free_run(ss[2, 0], u),
                               atol=1e-15)
    np.testing.assert_allclose(side.resonances_hz, m.resonances_hz, rtol=1e-12)
    assert side.tip_displacement is None and side.length is None  # no length given: no tip displacement


def test_a_design_on_the_exact_model_simulates_as_the_arms_loop_runs_it():
    # the FD arm's own linear model as "identified": simulate_on_model must reproduce the FD
    # arm's digital loop (noise off, no torque limit) up to the hub velocity, which the model
    # derives from its hub row (logm) where the arm reads its tachometer
    ss, params, settings = _exact_arm()
    m = vibration.as_identified_models(ss, length=params.length)
    task = vibration.SlewTask()
    design = vibration.two_dof_design(m, task, settings=settings, name="robust_pid")
    run = vibration.simulate_on_model(design, m)
    arm = arm_loop.simulate(design.controller, task.horizon, inputs=design.inputs, reference=design.reference,
                            feedforward=design.feedforward, params=params, settings=settings)
    assert len(run.t) == len(arm.t)
    assert np.max(np.abs(run.hub_angle - arm.measured.hub_angle)) < 0.01 * task.angle
    tip = np.max(np.abs(arm.measured.tip_deflection))
    assert np.max(np.abs(run.tip_deflection - arm.measured.tip_deflection)) < 0.05 * tip
    # (the derived velocity row is 8 % off the tachometer's in norm; the torque follows within 3 %)
    assert np.max(np.abs(run.torque - arm.torque_applied)) < 0.03 * np.max(np.abs(arm.torque_applied))
    assert abs(run.hub_angle[-1] - task.angle) < 0.01 * task.angle  # it ends the slew
    with pytest.raises(ValueError, match=r"^design must have a controller to simulate on the model"):
        vibration.simulate_on_model(dataclasses.replace(design, controller=None), m)
def test_frequency_response_equals_python_control_plain_and_block_by_block():
    """The one frequency-response helper against control.StateSpace.frequency_response, on a
    random stable MIMO system, and on a block-diagonal one solved block by block (the arm's
    modes); a block size that does not divide the states, or an A that is not block-diagonal,
    is refused."""
    rng = np.random.default_rng(3)
    dt, omega = 1e-3, np.linspace(0.0, np.pi / 1e-3, 700)  # up to Nyquist, past one chunk
    turns = rng.uniform(0.1, 3, 4)
    blocks = [0.9 * np.array([[np.cos(w), -np.sin(w)], [np.sin(w), np.cos(w)]]) for w in turns]
    a_block = np.zeros((8, 8))
    for k, blk in enumerate(blocks):
        a_block[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = blk
    a_full = rng.standard_normal((6, 6))
    a_full *= 0.9 / np.max(np.abs(np.linalg.eigvals(a_full)))
    for A, kw in ((a_full, {}), (a_block, {"blocks": 2})):
        n = A.shape[0]
        B, C, D = rng.standard_normal((n, 2)), rng.standard_normal((3, n)), rng.standard_normal((3, 2))
        got = vibration.frequency_response(A, B, C, D, dt, omega, **kw)
        want = control.ss(A, B, C, D, dt).frequency_response(omega).complex  # (out, in, n_omega)
        np.testing.assert_allclose(got, np.moveaxis(want, -1, 0), rtol=1e-9, atol=1e-12)
    static = vibration.frequency_response(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((3, 0)), D, dt, omega)
    np.testing.assert_array_equal(static, np.broadcast_to(D, (len(omega), 3, 2)))  # a static gain
    with pytest.raises(ValueError) as info:
        vibration.frequency_response(a_block, B, C, D, dt, omega, blocks=3)
    assert str(info.value) == "blocks must divide the number of states 8, got 3"
    with pytest.raises(ValueError) as info:
        vibration.frequency_response(a_full, np.ones((6, 1)), np.ones((1, 6)), 0.0, dt, omega, blocks=2)
    assert str(info.value) == "A must be block-diagonal in 2 by 2 blocks for blocks=2"
