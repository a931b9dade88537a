"""The fixed robust designs: H-infinity mixed sensitivity through the w-plane, and LQG with LTR."""

import control
import numpy as np
import pytest
import slycot  # noqa: F401 - hinfsyn and balred need it (pinned in requirements.txt): missing, this fails

import flexarm as fa

V = fa.vibration


@pytest.fixture(scope="module")
def models():
    return [V.identified_models(payload=g / 1000) for g in (0, 50, 100)]


@pytest.fixture(scope="module")
def hinf(models):
    return V.hinf_design(models)


def test_w_plane_is_the_bilinear_map_exactly(models):
    g = models[1].hub_angle
    gw = V.w_plane(g, g.dt)
    w = 2 * np.pi * np.array([0.3, 5.0, 12.0, 45.0, 300.0])
    ww = 2 / g.dt * np.tan(w * g.dt / 2)
    np.testing.assert_allclose(gw(1j * ww), g(np.exp(1j * w * g.dt)), rtol=1e-10)


def test_hinfsyn_gamma_is_the_peak_of_the_weighted_loop(hinf):
    # independent of hinfsyn: (r, d) -> (W1 e, W2 u) of its K on its plant, by frequency response
    G, K = hinf.plant_w, hinf.design_controller
    W1, W2, wd = hinf.weights
    w = np.logspace(-4, 5, 8000)
    g, k, w1, w2 = G(1j * w), K(1j * w), W1(1j * w), W2(1j * w)
    S = 1 / (1 + g * k)
    m = np.array([[w1 * S, -w1 * S * g * wd], [w2 * k * S, -w2 * k * S * g * wd]])  # (2, 2, n)
    peak = max(np.linalg.svd(m[:, :, i], compute_uv=False)[0] for i in range(len(w)))
    assert hinf.nominal_stable
    # slycot's SB10AD bisects gamma to a tolerance and reports the bracket's low end, and its
    # central controller near the optimum is ill-conditioned: on identified models that differ
    # only at rounding level (their cache computed with one BLAS thread or two) it reached
    # 1.006 gamma (0.7247 vs 0.7205) and 1.114 gamma (0.7980 vs 0.7166). The bound holds to 15 %.
    assert peak <= hinf.gamma * 1.15
    assert peak >= 0.9 * hinf.gamma  # the bound is nearly attained, not loose
    cl = control.feedback(control.ss(G) * control.ss(K), 1)
    assert np.all(cl.poles().real < 0)


def test_hinf_is_stable_on_the_fd_arm_at_its_nominal_payload(hinf):
    p = fa.ArmParameters(payload=0.05, damping_ratio=0.01)
    rho = V.closed_loop_spectral_radius(hinf.controller, ("reference", "hub_angle"), params=p)
    assert rho < 1 - V.STABILITY_MARGIN


def test_hinf_has_integral_action(hinf, models):
    # an exact integrator at z = 1: S from the hub reference to the hub error has DC gain 0 on the model
    poles = hinf.controller.poles()
    assert np.min(np.abs(poles - 1.0)) < 1e-9
    m = models[1]
    A, B = np.asarray(m.hub_angle.A), np.asarray(m.hub_angle.B)
    C, D = np.asarray(m.hub_angle.C), np.asarray(m.hub_angle.D)
    kc = hinf.controller
    w = 2 * np.pi * np.array([1e-5, 1e-4])
    g = V.frequency_response(A, B, C, D, m.dt, w)[:, 0, 0]
    k = V.frequency_response(kc.A, kc.B[:, :1], kc.C, kc.D[:, :1], m.dt, w)[:, 0, 0]
    s_low = np.abs(1 / (1 + g * k))
    assert s_low[0] < s_low[1] < 1e-3  # falls towards 0 at DC


def test_balanced_truncation_keeps_the_integrator_and_the_order(models, hinf):
    red = V.hinf_design(models, reduced_order=hinf.full_order - 2)
    assert red.order == hinf.full_order - 2 and red.full_order == hinf.full_order
    assert np.min(np.abs(red.controller.poles() - 1.0)) < 1e-9


def test_ltr_raises_the_phase_margin_towards_the_lqr(models):
    pms = []
    for q in (0.0025, 0.1, 1.0, 10.0):
        _, _, gains = V.lqg_ltr_design(models[0], q)
        pms.append(gains["margins"][1])
    target = gains["lqr_margins"][1]
    assert np.all(np.diff(pms) > 0), pms
    assert pms[-1] <= target + 1e-6
    assert target - pms[-1] < 0.5 * (target - pms[0])  # more than half the gap recovered


def test_multiplicative_uncertainty_is_zero_against_itself_and_the_inertia_ratio_at_low_frequency(models):
    g0, g1 = models[1].hub_angle, models[0].hub_angle
    w = 2 * np.pi * np.array([0.05, 0.1])
    assert np.max(V.multiplicative_uncertainty(g0, [g0], g0.dt, w)) < 1e-12
    low = V.multiplicative_uncertainty(g0, [g1], g0.dt, w)
    # at low frequency both are rigid bodies, 1 / (J s^2): the ratio of the inertias
    np.testing.assert_allclose(low, models[1].inertia / models[0].inertia - 1, rtol=0.05)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"nominal": 5}, "nominal"),
        ({"max_sensitivity": 1.0}, "max_sensitivity"),
        ({"bandwidth_hz": -1.0}, "bandwidth_hz"),
        ({"reduced_order": 0}, "reduced_order"),
        ({"low_frequency_gain": 1.5}, "low_frequency_gain"),
    ],
)
def test_hinf_bad_inputs_name_the_argument(models, kwargs, name):
    with pytest.raises(ValueError, match=name):
        V.hinf_design(models, **kwargs)


def test_bad_inputs_name_the_argument(models):
    with pytest.raises(ValueError, match="models"):
        V.hinf_design([])
    with pytest.raises(ValueError, match="q"):
        V.lqg_ltr_design(models[0], -1.0)
    with pytest.raises(ValueError, match="disturbance_std"):
        V.lqg_ltr_design(models[0], 1.0, disturbance_std=0.1)
    with pytest.raises(ValueError, match="dt"):
        V.w_plane(models[0].hub_angle, 0.0)
    with pytest.raises(ValueError, match="z = -1"):
        V.w_plane(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], 1e-3), 1e-3)


def test_robust_designs_are_registered_like_the_others(models):
    designs = V.robust_designs(models)
    assert set(designs) == {"hinf", "lqg_ltr"}
    for name, d in designs.items():
        assert isinstance(d, V.ControllerDesign) and d.name == name
        assert d.reference.shape == d.feedforward.shape
    assert designs["hinf"].inputs == ("reference", "hub_angle")
    assert designs["hinf"].parameters["gamma"] > 0
    # lqg_ltr is the notebook's LQG with the LTR noise: its inputs and controller order
    assert designs["lqg_ltr"].inputs == ("reference", "hub_angle", "tip_deflection")
    assert designs["lqg_ltr"].controller.nstates == models[1].plant.nstates + 1


def test_robust_designs_bad_inputs_name_the_argument(models):
    with pytest.raises(ValueError, match="nominal"):
        V.robust_designs(models, nominal=3)
    with pytest.raises(ValueError, match="models"):
        V.robust_designs("models")
    with pytest.raises(ValueError, match="q"):
        V.robust_designs(models, q=0.0)
