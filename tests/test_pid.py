"""Tests of flexarm.pid: the controller against its transfer function, the tuner's margins by
python-control, the closed loops against control.feedback, step metrics against step_info."""

import math

import control
import numpy as np
import pytest

from flexarm import fd, pid
from flexarm.params import ArmParameters

DT = 4e-5
#: The paper's Eq. (16), built here independently of flexarm.arx.
EQ16 = control.tf([0, -2.0733e-6, -2.091e-6], [1, -0.5, -0.5], DT)
#: A stable, well-scaled second-order plant for loop tests.
LAG = control.tf([0, 0.05, 0.03], [1, -1.6, 0.64], 0.01)


@pytest.fixture(scope="module")
def eq16_tuning():
    return pid.tune_pid(EQ16)


def _forced(sys_, u):
    return control.forced_response(sys_, np.arange(len(u)) * sys_.dt, u).outputs


# --- DiscretePID ------------------------------------------------------------------------


#: (kp, ki, kd, tf) of each controller form, and a negative-gain one.
_FORMS = {
    "PID": (2.0, 30.0, 0.05, 0.03),
    "PD": (1.5, 0.0, 0.02, 0.011),
    "PI": (0.7, 12.0, 0.0, None),
    "P": (3.0, 0.0, 0.0, None),
    "negative": (-4.0, -50.0, -0.1, 0.01),
}


@pytest.mark.parametrize("gains", _FORMS.values(), ids=_FORMS.keys())
def test_step_equals_transfer_function(gains):
    kp, ki, kd, tf = gains
    c = pid.DiscretePID(kp, ki, kd, dt=0.01, tf=tf)
    e = np.random.default_rng(0).standard_normal(500)
    stepped = np.array([c.step(v) for v in e])
    np.testing.assert_allclose(stepped, _forced(c.to_tf(), e), rtol=0, atol=1e-12)


def test_transfer_function_is_matlab_parallel_form():
    kp, ki, kd, tf, ts = 2.0, 30.0, 0.05, 0.03, 0.01
    c = pid.DiscretePID(kp, ki, kd, dt=ts, tf=tf)
    z = np.exp(1j * np.linspace(0.1, 3.0, 50))
    expected = kp + ki * ts / (z - 1) + kd / (tf + ts / (z - 1))
    np.testing.assert_allclose(c.to_tf()(z), expected, rtol=1e-12)
    assert c.to_tf().dt == ts


@pytest.mark.parametrize("gains", _FORMS.values(), ids=_FORMS.keys())
def test_frequency_response_and_state_space_match_python_control(gains):
    from scipy import signal

    kp, ki, kd, tf = gains
    c = pid.DiscretePID(kp, ki, kd, dt=0.01, tf=tf)
    omega = np.logspace(-3, math.log10(math.pi / 0.01), 200)
    expected = c.to_tf()(np.exp(1j * omega * 0.01))
    np.testing.assert_allclose(c.frequency_response(omega), expected, rtol=1e-10)
    A, B, C, D = c.state_space()
    # a realisation of C(z) ...
    np.testing.assert_allclose(control.ss(A, B, C, D, 0.01)(np.exp(1j * omega * 0.01)), expected, rtol=1e-9)
    # ... and element for element scipy's controllable canonical form, which python-control
    # builds without slycot: the tuner's closed-loop poles are the ones it always had (a P is
    # a static gain: no state, where scipy pads one)
    if A.size == 0:
        assert (A.shape, B.shape, C.shape, D.tolist()) == ((0, 0), (0, 1), (1, 0), [[kp]])
        return
    for ours, theirs in zip((A, B, C, D), signal.tf2ss(*c.tf_coefficients()), strict=True):
        assert np.array_equal(ours, theirs)


@pytest.mark.parametrize("gains", _FORMS.values(), ids=_FORMS.keys())
def test_frequency_response_at_zero_frequency(gains):
    """At z = 1 the integral term is infinite; without one C(1) = Kp (the derivative vanishes)."""
    kp, ki, kd, tf = gains
    c = pid.DiscretePID(kp, ki, kd, dt=0.01, tf=tf)
    at_zero = c.frequency_response([0.0, 1.0])
    assert at_zero[0] == kp if ki == 0.0 else np.isinf(at_zero[0])
    assert np.isfinite(at_zero[1])
    assert c.frequency_response(0.0).shape == ()


def test_default_filter_is_backward_difference():
    c = pid.DiscretePID(0.0, 0.0, 0.2, dt=0.01)
    out = [c.step(v) for v in (1.0, 3.0, 2.0)]
    np.testing.assert_allclose(out, [20.0, 40.0, -20.0])


def test_reset_and_copy():
    c = pid.DiscretePID(1.0, 5.0, 0.01, dt=0.01)
    first = [c.step(1.0) for _ in range(5)]
    twin = c.copy()
    assert twin.step(1.0) == c.step(1.0)
    c.reset()
    assert [c.step(1.0) for _ in range(5)] == first


def test_clamping_anti_windup():
    lim = pid.DiscretePID(1.0, 10.0, 0.0, dt=0.01, u_limits=(-2.0, 2.0))
    free = pid.DiscretePID(1.0, 10.0, 0.0, dt=0.01)
    e = np.r_[np.full(300, 5.0), np.full(50, -1.0)]
    u_lim = np.array([lim.step(v) for v in e])
    u_free = np.array([free.step(v) for v in e])
    assert u_lim.max() <= 2.0 and u_lim.min() >= -2.0
    # the integrator stopped while saturated: it holds what it had when the output first hit
    # the limit (0: at the first sample), so the output leaves saturation at once when the
    # error reverses; with kd = 0 the integral term is u - kp e there
    assert u_lim[300] - lim.kp * e[300] == 0.0
    assert u_lim[300] < 2.0
    assert u_free[300] > 100.0  # the unclamped integral has wound up to ~150


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (
            dict(kp=1.0, kd=1.0, dt=0.01, tf=0.005),
            "tf must be > dt/2 = 0.005 s (the forward-Euler derivative filter has its pole at 1 - dt/tf), "
            "got 0.005",
        ),
        (dict(kp=math.nan, dt=0.01), "kp must be in [-inf, inf], got nan"),
        (dict(kp=1.0, dt=0.0), "dt must be finite and in (0, inf), got 0.0"),
        (
            dict(kp=1.0, dt=0.01, u_limits=(1.0, -1.0)),
            "u_limits must be (u_min, u_max) with u_min < u_max, got (1.0, -1.0)",
        ),
    ],
)
def test_controller_errors(kwargs, message):
    with pytest.raises(ValueError) as info:
        pid.DiscretePID(**kwargs)
    assert str(info.value) == message


# --- tune_pid ---------------------------------------------------------------------------


def _check_design(res, plant, target=60.0):
    L = res.controller.to_tf() * plant
    gm, pm, _, _, wgc, _ = control.stability_margins(L)
    assert abs(pm - target) <= 1.0
    assert abs(res.phase_margin - pm) < 1e-6
    assert abs(abs(L(np.exp(1j * res.crossover * plant.dt))) - 1.0) < 1e-9
    cl = control.feedback(L, 1)
    assert np.all(np.abs(cl.poles()) < 1.0)
    np.testing.assert_allclose(
        np.sort_complex(cl.poles()), np.sort_complex(res.closed_loop_poles), rtol=1e-6, atol=1e-9
    )


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # stability_margins at the poles z = 1
def test_tune_eq16_negative_integrating_plant(eq16_tuning):
    res = eq16_tuning
    c = res.controller
    assert res.loop_sign == -1
    assert c.kp < 0 and c.ki < 0 and c.kd <= 0  # Eq. 16 has a negative gain
    _check_design(res, EQ16)
    assert res.max_sensitivity <= 1.7
    assert 0 < res.crossover < math.pi / DT


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # stability_margins at the poles z = 1
@pytest.mark.parametrize("form", ["PI", "PID"])
def test_tune_given_crossover(form):
    res = pid.tune_pid(EQ16, phase_margin=50.0, crossover=8000.0, form=form)
    assert res.crossover == 8000.0
    _check_design(res, EQ16, target=50.0)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("form", pid.FORMS)
def test_tune_stable_lag_plant_every_form(form):
    res = pid.tune_pid(LAG, form=form)
    _check_design(res, LAG)
    assert res.loop_sign == 1
    assert (res.controller.ki != 0) == ("I" in form)
    assert (res.controller.kd != 0) == ("D" in form)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("plant", [EQ16, LAG], ids=["Eq16", "lag"])
def test_the_tuner_picks_the_fastest_crossover_of_the_whole_scan(plant):
    """The tuner stops at the first crossover (from the fastest down) that passes; tuning at
    each crossover of its scan in turn, and keeping the fastest with Ms <= 1.7, must agree."""
    w_nyq = math.pi / plant.dt
    passing = []
    for w in np.logspace(math.log10(w_nyq) - 5, math.log10(0.9 * w_nyq), 160):
        try:
            res = pid.tune_pid(plant, crossover=w)
        except ValueError:
            continue
        if res.max_sensitivity <= 1.7:
            passing.append(res)
    best = max(passing, key=lambda r: r.crossover)
    res = pid.tune_pid(plant)
    assert res.crossover == best.crossover
    c, b = res.controller, best.controller
    assert (c.kp, c.ki, c.kd, c.tf) == (b.kp, b.ki, b.kd, b.tf)


#: A double integrator with a lightly damped zero pair below a pole pair (a collocated-like
#: flexible plant, sampled at 500 Hz): no PD meets 60 deg, for several reasons.
_FLEXIBLE = control.sample_system(
    control.tf([1, 5.0, 2500.0], [1, 0, 0]) * control.tf([6400 / 2500], [1, 8.0, 6400.0]), 0.002, "zoh"
)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.filterwarnings("ignore:stability_margins.*frd:UserWarning")  # its own accuracy fallback
def test_a_failed_tuning_names_the_reasons_met_on_its_scan():
    """The scan runs from the fastest crossover down and stops early only on success; a failure
    names every reason met at some crossover, and quotes the phase margin at the slowest
    crossover where another gain crossover fell short: what tuning at each crossover says."""
    dt = _FLEXIBLE.dt
    parts, slowest = [], None
    for w in np.logspace(math.log10(math.pi / dt) - 5, math.log10(0.9 * math.pi / dt), 160):
        with pytest.raises(ValueError) as info:
            pid.tune_pid(_FLEXIBLE, crossover=w, form="PD")
        parts += str(info.value).split(": ", 1)[1].split("; ")
        if slowest is None and "another gain crossover" in str(info.value):
            slowest = w
    other = [p for p in parts if p.startswith("another gain crossover")]
    assert other, "the plant should meet every kind of failure"
    # the margin quoted is the smallest of the design's loop there, by python-control
    designs = []
    for s in (1, -1):
        try:
            designs.append(pid.design_at_crossover(_FLEXIBLE, slowest, 60.0, "PD", loop_sign=s))
        except ValueError:  # this sign asks for a phase a PD cannot supply
            pass
    margins = [np.mod(control.stability_margins(c.to_tf() * _FLEXIBLE, returnall=True)[1], 360).min()
               for c in designs]
    assert other[0] == f"another gain crossover has a phase margin of {min(margins):.3g} deg"
    kinds = ("a PD cannot supply the phase needed", "the closed loop is unstable")
    expected = [p for p in kinds if p in parts]
    with pytest.raises(ValueError) as info:
        pid.tune_pid(_FLEXIBLE, form="PD")
    assert str(info.value).split(": ", 1)[1] == "; ".join([*expected, other[0]])


def test_a_p_controller_that_no_crossover_allows_says_why():
    # a lightly damped mode: its phase falls by about 100 deg within one step of the grid at the
    # resonance, which the scan takes for a jump, not a crossing of -120 deg
    mode = control.sample_system(control.tf([100.0], [1, 0.02, 100.0]), 0.01, "zoh")
    with pytest.raises(ValueError) as info:
        pid.tune_pid(mode, form="P")
    assert str(info.value) == (
        "no P design with phase_margin=60.0 deg at any crossover scanned: a P adds no phase, and the scan's "
        "grid shows the plant's phase crossing -180 + phase_margin (for either sign of the gain) nowhere"
    )


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_tune_unstable_plant():
    plant = control.tf([0, 0.02], [1, -1.05], 0.01)  # an unstable first-order pole
    res = pid.tune_pid(plant, form="PI")
    _check_design(res, plant)


def test_tune_errors():
    cont = control.tf([1], [1, 1])
    with pytest.raises(ValueError) as info:
        pid.tune_pid(cont)
    assert str(info.value) == (
        "plant must be discrete-time with a numeric sampling time, got dt=0 "
        "(discretise a continuous plant first, e.g. with control.sample_system)"
    )
    with pytest.raises(ValueError, match=r"phase_margin must be in \(0.0, 90.0\), got 95.0"):
        pid.tune_pid(EQ16, phase_margin=95.0)
    with pytest.raises(ValueError, match=r"form must be one of \('P', 'PI', 'PD', 'PID'\), got 'PIDF'"):
        pid.tune_pid(EQ16, form="PIDF")
    with pytest.raises(ValueError, match="crossover must be in"):
        pid.tune_pid(EQ16, crossover=1e6)
    with pytest.raises(ValueError) as info:
        pid.tune_pid(EQ16, crossover=1000.0, form="P")
    assert str(info.value) == (
        "a P controller cannot give phase_margin=60.0 deg at crossover=1000.0 rad/s: the plant's "
        "phase there is not -180 + phase_margin"
    )
    with pytest.raises(ValueError) as info:
        pid.tune_pid(EQ16, crossover=0.99 * math.pi / DT, form="PD")
    assert str(info.value).startswith("no PD design with phase_margin=60.0 deg at crossover=")


# --- closed_loop ------------------------------------------------------------------------


def _loop_signals(n, dt):
    t = np.arange(n) * dt
    r = np.where(t >= 5 * dt, 1.0, 0.0)
    d = 0.3 * np.sin(2 * np.pi * t / (40 * dt)) + np.where(t >= n * dt / 2, 0.5, 0.0)
    return r, d


@pytest.mark.parametrize("where", ["output", "input"])
def test_lti_loop_equals_feedback_forced_response(where):
    c = pid.DiscretePID(2.0, 8.0, 0.03, dt=0.01, tf=0.02)
    r, d = _loop_signals(600, 0.01)
    res = pid.closed_loop(LAG, c, r, d, disturbance_at=where)
    C = c.to_tf()
    y_r = _forced(control.feedback(LAG * C, 1), r)
    u_r = _forced(control.feedback(C, LAG), r)
    if where == "output":
        y_d = _forced(control.feedback(1, LAG * C), d)
        u_d = _forced(-control.feedback(C, LAG), d)
    else:
        y_d = _forced(control.feedback(LAG, C), d)
        u_d = _forced(-control.feedback(C * LAG, 1), d)
    np.testing.assert_allclose(res.y, y_r + y_d, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.u, u_r + u_d, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.e, r - res.y, rtol=0, atol=0)
    np.testing.assert_allclose(res.t, np.arange(600) * 0.01)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_eq16_loop_equals_feedback(eq16_tuning):
    c = eq16_tuning.controller
    r = np.ones(3000)
    res = pid.closed_loop(EQ16, c, r)
    np.testing.assert_allclose(res.y, _forced(control.feedback(EQ16 * c.to_tf(), 1), r), atol=1e-9)


def test_loop_does_not_touch_the_callers_controller():
    """After the loop, the caller's controller continues exactly as an untouched copy of it:
    its integrator and derivative filter states were neither advanced nor reset."""
    c = pid.DiscretePID(2.0, 8.0, 0.03, dt=0.01, tf=0.02)
    c.step(3.0)
    twin = c.copy()
    pid.closed_loop(LAG, c, np.ones(50))
    e = [1.0, -2.0, 0.5]
    assert [c.step(v) for v in e] == [twin.step(v) for v in e]


class _Narx:
    """A stand-in with the NARXModel contract: delays, numpy_weights()."""

    def __init__(self, W1, b1, W2, b2):
        self.delays = W1.shape[1] // 2
        self.neurons = W1.shape[0]
        self._w = dict(W1=W1, b1=b1, W2=W2, b2=b2)

    def numpy_weights(self):
        return dict(self._w)


def _random_narx_weights(seed):
    """Weights of a small nonlinear NARX network (4 tanh neurons, 2 delays), seeded."""
    rng = np.random.default_rng(seed)
    return dict(
        W1=0.5 * rng.standard_normal((4, 4)),
        b1=0.2 * rng.standard_normal(4),
        W2=0.3 * rng.standard_normal(4),
        b2=0.1,
    )


def _linear_narx(eps=1e-6):
    """A NARX that is LAG to O(eps^2): one neuron in tanh's linear region."""
    W1 = eps * np.array([[1.6, -0.64, 0.05, 0.03]])
    return _Narx(W1, np.zeros(1), np.array([1.0 / eps]), 0.0)


def _reference_narx_loop(model, c, r, d_out, d_in):
    """The NARX loop written the plain way, with explicit regressor vectors."""
    w = model.numpy_weights()
    dly = model.delays
    ys, us = [0.0] * dly, [0.0] * dly  # most recent first
    out_y, out_u = [], []
    c = c.copy()
    c.reset()
    for k in range(len(r)):
        phi = np.array(ys + us)
        yk = float(w["W2"] @ np.tanh(w["W1"] @ phi + w["b1"]) + w["b2"])
        ym = yk + d_out[k]
        uk = c.step(r[k] - ym)
        ys = [yk] + ys[:-1]
        us = [uk + d_in[k]] + us[:-1]
        out_y.append(ym)
        out_u.append(uk)
    return np.array(out_y), np.array(out_u)


@pytest.mark.parametrize("where", ["output", "input"])
def test_narx_loop_matches_plain_reference(where):
    rng = np.random.default_rng(1)
    model = _Narx(
        0.4 * rng.standard_normal((5, 6)), 0.1 * rng.standard_normal(5), 0.3 * rng.standard_normal(5), 0.02
    )
    c = pid.DiscretePID(0.5, 2.0, 0.01, dt=0.01, tf=0.02)
    r, d = _loop_signals(400, 0.01)
    res = pid.closed_loop(model, c, r, d, disturbance_at=where)
    zeros = np.zeros_like(d)
    y, u = _reference_narx_loop(model, c, r, *((d, zeros) if where == "output" else (zeros, d)))
    np.testing.assert_allclose(res.y, y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.u, u, rtol=0, atol=1e-12)


def test_linear_narx_loop_equals_arx_loop():
    c = pid.DiscretePID(2.0, 8.0, 0.03, dt=0.01, tf=0.02)
    r, d = _loop_signals(600, 0.01)
    narx = pid.closed_loop(_linear_narx(), c, r, d)
    lti = pid.closed_loop(LAG, c, r, d)
    np.testing.assert_allclose(narx.y, lti.y, rtol=0, atol=1e-9)


def test_linearize_narx():
    lin = pid.linearize_narx(_linear_narx(), dt=0.01)
    np.testing.assert_allclose(np.trim_zeros(lin.num[0][0], "f"), [0.05, 0.03], atol=1e-12)
    np.testing.assert_allclose(lin.den[0][0], [1, -1.6, 0.64], atol=1e-12)
    # a nonlinear network: the linearisation is the Jacobian at the equilibrium
    w = _random_narx_weights(seed=2)
    model = _Narx(**w)
    lin = pid.linearize_narx(model, dt=0.01, u0=0.2)

    def f(phi):
        return w["W2"] @ np.tanh(w["W1"] @ phi + w["b1"]) + w["b2"]

    ys = 0.0
    for _ in range(200):  # the equilibrium by fixed-point iteration (a contraction here)
        ys = f(np.array([ys, ys, 0.2, 0.2]))
    phi0 = np.array([ys, ys, 0.2, 0.2])
    h = 1e-6
    jac = [(f(phi0 + h * e) - f(phi0 - h * e)) / (2 * h) for e in np.eye(4)]
    np.testing.assert_allclose(-np.asarray(lin.den[0][0])[1:], jac[:2], atol=1e-8)
    np.testing.assert_allclose(np.trim_zeros(lin.num[0][0], "f"), jac[2:], atol=1e-8)


def test_closed_loop_errors():
    c = pid.DiscretePID(1.0, 1.0, 0.0, dt=0.01)
    with pytest.raises(ValueError) as info:
        pid.closed_loop(LAG, c, [0.0, np.nan, 1.0])
    assert str(info.value) == "reference must be finite, got nan at index 1 (1 non-finite samples)"
    with pytest.raises(ValueError) as info:
        pid.closed_loop(LAG, pid.DiscretePID(1.0, dt=0.02), np.ones(5))
    assert str(info.value) == "sampling times differ: plant.dt = 0.01 s, controller dt = 0.02 s"
    with pytest.raises(ValueError, match="plant must be discrete-time with a numeric sampling time"):
        pid.closed_loop(control.tf([1], [1, 1]), c, np.ones(5))
    with pytest.raises(ValueError) as info:
        pid.closed_loop(LAG, c, np.ones(5), np.ones(4))
    assert str(info.value) == (
        "reference and disturbance must have the same length: reference has 5, disturbance has 4"
    )
    with pytest.raises(ValueError) as info:
        pid.closed_loop(LAG, c, np.ones(5), disturbance_at="sensor")
    assert str(info.value) == "disturbance_at must be one of ('output', 'input'), got 'sensor'"
    with pytest.raises(ValueError, match=r"plant must be strictly proper \(no direct feed-through, D = 0\)"):
        pid.closed_loop(control.tf([0.5, 0.1], [1, -0.5], 0.01), c, np.ones(5))
    with pytest.raises(ValueError, match="plant must be a control LTI system or a NARXModel"):
        pid.closed_loop("G(z)", c, np.ones(5))
    with pytest.raises(ValueError, match="controller must be a DiscretePID, got TransferFunction"):
        pid.closed_loop(LAG, c.to_tf(), np.ones(5))
    no_delays = _Narx(np.zeros((2, 0)), np.zeros(2), np.zeros(2), 0.0)
    with pytest.raises(ValueError) as info:
        pid.closed_loop(no_delays, c, np.ones(5))
    assert str(info.value) == "plant.delays must be an integer >= 1, got 0"


# --- step_metrics -----------------------------------------------------------------------


@pytest.mark.parametrize("zeta", [0.3, 0.6, 1.2])
def test_step_metrics_match_step_info(zeta):
    wn, dt = 4.0, 0.005
    plant = control.sample_system(control.tf([wn**2], [1, 2 * zeta * wn, wn**2]), dt)
    t = np.arange(3000) * dt
    y = control.step_response(plant, t).outputs
    info = control.step_info(y, t)
    m = pid.step_metrics(t, y, 1.0)
    assert m.settled
    # against the reference 1; step_info measures against y[-1], 1 to within 2e-8 here
    assert m.overshoot == pytest.approx(max(0.0, 100 * (y.max() - 1.0)), abs=1e-12)
    assert m.overshoot == pytest.approx(info["Overshoot"], abs=1e-5)
    assert m.rise_time == pytest.approx(info["RiseTime"], abs=1e-12)
    assert m.settling_time == pytest.approx(info["SettlingTime"], abs=1e-12)
    assert m.steady_state_error == pytest.approx(abs(1.0 - y[-1]), abs=1e-15)


def test_overshoot_is_measured_against_the_reference():
    # a loop settled 5 % above the reference, without ever passing its own final value: step_info
    # (and this function before) said 0 % overshoot
    t = np.arange(2000) * 0.001
    y = 1.05 * (1 - np.exp(-t / 0.1))
    m = pid.step_metrics(t, y, 1.0)
    assert m.settled and control.step_info(y, t)["Overshoot"] == 0.0
    assert m.overshoot == pytest.approx(100 * (y.max() - 1.0), rel=1e-12) and m.overshoot > 4.99
    assert m.steady_state_error == pytest.approx(0.05, rel=1e-6)
    under = pid.step_metrics(t, 0.9 * (1 - np.exp(-t / 0.1)), 1.0)  # settled below: none
    assert under.settled and under.overshoot == 0.0
    neg = pid.step_metrics(t, -y, -1.0)  # a negative step: the same, mirrored
    assert neg.overshoot == pytest.approx(m.overshoot, rel=1e-12)


@pytest.mark.parametrize("kind", ["nyquist", "growing", "drifting"])
def test_a_loop_that_does_not_settle_is_flagged_without_an_overshoot(kind):
    t = np.arange(1000) * 1e-3
    k = np.arange(1000)
    y = {"nyquist": 1.0 + 18.0 * (-1.0) ** k,  # oscillating at the sampling limit (1887 % once)
         "growing": 1.0 + 0.01 * np.exp(k / 100.0),
         "drifting": 0.5 + 2.0 * t}[kind]
    m = pid.step_metrics(t, y, 1.0)
    assert not m.settled
    assert math.isnan(m.overshoot) and math.isnan(m.settling_time)
    assert math.isnan(m.rise_time) and math.isnan(m.steady_state_error)
    assert m.final_value == y[-1] and m.peak == y[np.argmax(np.abs(y))]


def test_settled_needs_the_last_tenth_of_the_window_in_the_band():
    t = np.arange(1000) * 1e-3
    for k_in, settled in ((850, True), (950, False)):
        y = np.where(np.arange(1000) >= k_in, 1.0, 0.5)  # in the band from sample k_in on
        m = pid.step_metrics(t, y, 1.0)
        assert m.settled is settled
        if settled:
            assert m.settling_time == pytest.approx(t[k_in])


def test_step_metrics_with_delayed_reference_signal():
    dt = 0.01
    t = np.arange(400) * dt
    r = np.where(t >= 1.0, 2.0, 0.0)
    y = np.where(t >= 1.0, 1.9 * (1 - np.exp(-(t - 1.0) / 0.2)), 0.0)
    m = pid.step_metrics(t, y, r)
    k = t >= 1.0
    info = control.step_info(y[k], t[k] - 1.0)
    assert m.rise_time == pytest.approx(info["RiseTime"])
    assert m.settling_time == pytest.approx(info["SettlingTime"])
    assert m.overshoot == 0.0
    assert m.steady_state_error == pytest.approx(2.0 - y[-1])


def test_step_metrics_errors():
    t = np.arange(5.0)
    with pytest.raises(ValueError) as info:
        pid.step_metrics(t, np.zeros(5), 1.0)
    assert str(info.value) == "the final value y[-1] is 0: overshoot and settling are undefined"
    with pytest.raises(ValueError) as info:
        pid.step_metrics(t, np.ones(4), 1.0)
    assert str(info.value) == "t and y must have the same length: t has 5, y has 4"
    with pytest.raises(ValueError) as info:
        pid.step_metrics(t, np.ones(5), 1.0, t_step=9.0)
    assert str(info.value) == "t_step must be within t = [0.0, 4.0] s, got 9.0"


# --- the arm as a plant -----------------------------------------------------------------


def test_attenuation_db():
    f = np.linspace(0, 100, 201)
    hu = 1.0 / (1e-3 + np.abs(f - 12.0))
    hc = np.full_like(f, 10.0)
    att = pid.attenuation_db(f, hu, hc, [12.0, 50.0], half_width=1.0)
    assert att[0] == pytest.approx(20 * np.log10(1000.0 / 10.0))
    assert att[1] == pytest.approx(20 * np.log10(1.0 / (1e-3 + 37.0) / 10.0))  # max at f = 49
    with pytest.raises(ValueError) as info:
        pid.attenuation_db(f, hu, hc, [200.0], half_width=1.0)
    assert str(info.value) == "the band 200.0 +- 1.0 Hz holds no frequency of f"


def test_linearize_narx_at_a_held_output():
    w = _random_narx_weights(seed=3)
    lin = pid.linearize_narx(_Narx(**w), dt=0.01, u0=None, y0=0.3)
    assert lin.y_star == pytest.approx(0.3, abs=1e-12)
    phi = np.array([0.3, 0.3, lin.u_star, lin.u_star])
    assert w["W2"] @ np.tanh(w["W1"] @ phi + w["b1"]) + w["b2"] == pytest.approx(0.3, abs=1e-12)
    with pytest.raises(ValueError) as info:
        pid.linearize_narx(_Narx(**w), dt=0.01, u0=None, y0=50.0)
    assert str(info.value) == "no input in [-10, 10] holds the NARX model at the equilibrium y0=50.0"


@pytest.mark.parametrize("where", ["output", "input"])
@pytest.mark.parametrize("case", ["lag", "Eq16"])
def test_transfer_function_path_equals_the_stepwise_loop(case, where, eq16_tuning):
    """The unsaturated LTI loop runs through lfilter; it must equal stepping the state space."""
    plant, c = {
        "lag": (LAG, pid.DiscretePID(2.0, 8.0, 0.03, dt=0.01, tf=0.02)),
        "Eq16": (EQ16, eq16_tuning.controller),
    }[case]
    r, d = _loop_signals(4000, plant.dt)
    fast = pid.closed_loop(plant, c, r, d, disturbance_at=where)
    # the default is the transfer-function path for these small plants
    assert np.array_equal(fast.y, pid.closed_loop(plant, c, r, d, where, method="filter").y)
    stepped = pid.closed_loop(plant, c, r, d, where, method="stepwise")
    np.testing.assert_allclose(fast.y, stepped.y, rtol=0, atol=1e-9 * np.max(np.abs(stepped.y)))
    np.testing.assert_allclose(fast.u, stepped.u, rtol=0, atol=1e-9 * np.max(np.abs(stepped.u)))


@pytest.mark.parametrize("u_limits", [None, (-1e300, 1e300)])  # lfilter path, stepwise path
def test_an_unstable_loop_reports_where_it_diverged(u_limits):
    """Positive feedback on an integrator (the wrong gain sign) diverges; both paths say where,
    once |y| passes 1e6 (max|r| + max|d|), not after values of 1e95."""
    integrator = control.tf([0.01], [1, -1], 0.01)
    c = pid.DiscretePID(5.0, 0.0, 0.0, dt=0.01, u_limits=u_limits)
    with pytest.raises(
        pid.DivergenceError, match=r"the closed loop diverged: \|y\| left 1e\+06 at sample (\d+)"
    ) as info:
        pid.closed_loop(integrator * -1, c, np.ones(50_000))
    k = info.value.sample
    assert info.value.bound == pid.DIVERGENCE_FACTOR * 1.0 == 1e6
    assert np.all(np.abs(info.value.partial) <= 1e6) and len(info.value.partial) == k
    assert k == pytest.approx(np.log(1e6) / np.log(1.05), abs=3)  # |y| grows as 1.05^k
    # the bound scales with the reference and the disturbance
    with pytest.raises(pid.DivergenceError) as scaled:
        pid.closed_loop(integrator * -1, c, 1e-3 * np.ones(5000), 2e-3 * np.ones(5000))
    assert scaled.value.bound == pytest.approx(1e6 * 3e-3)
    with pytest.raises(pid.DivergenceError, match=r"left 10 at sample"):
        pid.closed_loop(integrator * -1, c, np.ones(5000), bound=10.0)


def test_a_stable_loop_with_a_large_transient_is_not_called_divergent():
    # a gain of 1e3 on an integrator with P control: y settles on r = 1e-3, far below its bound
    integrator = control.tf([0.01], [1, -1], 0.01)
    res = pid.closed_loop(integrator, pid.DiscretePID(5.0, dt=0.01), 1e-3 * np.ones(2000))
    assert res.y[-1] == pytest.approx(1e-3)


def test_an_unstable_narx_loop_diverges_relative_to_the_reference():
    """A network whose output saturates only near 1e12 (tanh of a tiny argument times 1e12):
    y_k = 1.05 y_k-1 + u_k-1 in its linear range; with P = 0.01 the loop is unstable
    (y_k = 1.04 y_k-1 + 0.01) and used to saturate near 1e12 without a word."""
    eps = 1e-12

    class Plant:  # what closed_loop asks of a NARX plant: delays and numpy_weights()
        delays = 1

        def numpy_weights(self):
            return {"W1": np.array([[1.05 * eps, eps]]), "b1": np.zeros(1), "W2": np.array([1 / eps]),
                    "b2": 0.0}

    plant = Plant()
    c = pid.DiscretePID(0.01, dt=0.01)
    with pytest.raises(pid.DivergenceError, match=r"\|y\| left 1e\+06 at sample") as info:
        pid.closed_loop(plant, c, np.ones(2000))
    k = info.value.sample
    # y_k = (1.04^k - 1) / 4 passes 1e6 at k = ln(4e6 + 1) / ln(1.04) = 387.1
    assert k == 388 and np.all(np.abs(info.value.partial) <= 1e6)
    stable = pid.closed_loop(plant, pid.DiscretePID(0.5, dt=0.01), np.ones(2000))  # y_k = 0.55 y + 0.5
    assert stable.y[-1] == pytest.approx(0.5 / 0.45, rel=1e-6)


def test_closed_loop_poles_decide_stability_like_the_simulation():
    integrator = control.tf([0.01], [1, -1], 0.01)
    stable = pid.closed_loop_poles(integrator, pid.DiscretePID(5.0, dt=0.01))
    np.testing.assert_allclose(stable, [1 - 0.05])  # z = 1 - kp * 0.01
    unstable = pid.closed_loop_poles(-integrator, pid.DiscretePID(5.0, dt=0.01))
    np.testing.assert_allclose(unstable, [1 + 0.05])
    y = pid.closed_loop(integrator, pid.DiscretePID(5.0, dt=0.01), np.ones(400)).y
    assert abs(y[-1] - 1.0) < 1e-6
    with pytest.raises(ValueError, match="controller must be a DiscretePID"):
        pid.closed_loop_poles(integrator, None)


@pytest.mark.parametrize("where", ["output", "input"])
@pytest.mark.parametrize(
    "c, tol",
    [
        # an unstable loop amplifies each method's own rounding (here to 1e26): compare to 1e-6 of
        # the peak there, and to 1e-8 for the P loop, whose undamped modes accumulate rounding (as fd)
        (pid.DiscretePID(8185.0, 9.69e5, 17.1, dt=4e-5, tf=2.09e-4), 1e-6),
        (pid.DiscretePID(50.0, dt=4e-5), 1e-8),
    ],
    ids=["ARX-tuned PID (unstable)", "P"],
)
def test_modal_path_for_a_large_plant_equals_the_stepwise_loop(c, tol, where):
    """The FD arm (42 states) with notebook 05's ARX-tuned PID, which destabilises it, and a P."""
    arm = pid.arm_plant(ArmParameters(), 4e-5, n_segments=20, u_scale=0.3, y_scale=0.544)
    n = 6000
    r = np.where(np.arange(n) >= 50, 1.0, 0.0)
    d = 0.05 * np.sin(np.arange(n) * 2e-3)
    big = 1e300  # the unstable loop is followed to 1e26 on purpose (its default bound is 1.05e6)
    fast = pid.closed_loop(arm, c, r, d, disturbance_at=where, bound=big)
    # the default is the modal path for this plant (an explicit "modal" raises if it cannot run)
    assert np.array_equal(fast.y, pid.closed_loop(arm, c, r, d, where, method="modal", bound=big).y)
    stepped = pid.closed_loop(arm, c, r, d, where, method="stepwise", bound=big)
    np.testing.assert_allclose(fast.y, stepped.y, rtol=0, atol=tol * np.max(np.abs(stepped.y)))
    np.testing.assert_allclose(fast.u, stepped.u, rtol=0, atol=tol * np.max(np.abs(stepped.u)))


_PROPER_NOT = control.tf([1.0, 0.5], [1.0, -0.5], 0.01)  # D = 1


@pytest.mark.parametrize(
    "call",
    [
        lambda: pid.closed_loop(_PROPER_NOT, pid.DiscretePID(1.0, dt=0.01), np.ones(10)),
        lambda: pid.closed_loop_poles(_PROPER_NOT, pid.DiscretePID(1.0, dt=0.01)),
        lambda: pid.tune_pid(_PROPER_NOT),
        lambda: pid.design_at_crossover(_PROPER_NOT, 10.0),
    ],
    ids=["closed_loop", "closed_loop_poles", "tune_pid", "design_at_crossover"],
)
def test_every_entry_point_refuses_direct_feedthrough_with_the_same_message(call):
    message = r"plant must be strictly proper \(no direct feed-through, D = 0\), got D = 1.0: the loop"
    with pytest.raises(ValueError, match=message):
        call()


def test_closed_loop_method_errors():
    c = pid.DiscretePID(1.0, 1.0, 0.0, dt=0.01)
    with pytest.raises(ValueError) as info:
        pid.closed_loop(LAG, c, np.ones(5), method="euler")
    assert str(info.value) == "method must be one of ('auto', 'filter', 'modal', 'stepwise'), got 'euler'"
    saturated = pid.DiscretePID(1.0, 1.0, 0.0, dt=0.01, u_limits=(-1.0, 1.0))
    with pytest.raises(ValueError) as info:
        pid.closed_loop(LAG, saturated, np.ones(5), method="filter")
    assert str(info.value) == (
        "method='filter' runs the loop as a linear system: it needs a controller without u_limits, "
        "got u_limits=(-1.0, 1.0) (use method='stepwise')"
    )
    with pytest.raises(ValueError) as info:
        pid.closed_loop(_linear_narx(), c, np.ones(5), method="modal")
    assert str(info.value) == "method must be 'auto' or 'stepwise' for a NARX plant, got 'modal'"
    # a NARX loop is stepped either way
    r, d = _loop_signals(200, 0.01)
    auto = pid.closed_loop(_linear_narx(), c, r, d)
    assert np.array_equal(auto.y, pid.closed_loop(_linear_narx(), c, r, d, method="stepwise").y)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # stability_margins at the poles z = 1
@pytest.mark.parametrize("form", ["PI", "PID"])
def test_design_at_crossover_is_the_tuners_design_before_its_checks(form):
    res = pid.tune_pid(EQ16, phase_margin=50.0, crossover=8000.0, form=form)
    c = pid.design_at_crossover(EQ16, 8000.0, 50.0, form, loop_sign=res.loop_sign)
    b = res.controller
    assert (c.kp, c.ki, c.kd, c.tf) == (b.kp, b.ki, b.kd, b.tf)
    L = c.to_tf() * EQ16
    z = np.exp(1j * 8000.0 * DT)
    assert abs(abs(L(z)) - 1.0) < 1e-9
    assert np.degrees(np.angle(L(z))) == pytest.approx(-180.0 + 50.0, abs=1e-6)


def test_design_at_crossover_errors():
    with pytest.raises(ValueError) as info:
        pid.design_at_crossover(LAG, 1.0, loop_sign=0)
    assert str(info.value) == "loop_sign must be one of (1, -1), got 0"
    with pytest.raises(ValueError, match=r"crossover must be in \(0.0, 314.159"):
        pid.design_at_crossover(LAG, 400.0)
    with pytest.raises(ValueError) as info:  # a P adds no phase: not -120 deg at an arbitrary crossover
        pid.design_at_crossover(LAG, 1.0, form="P")
    assert str(info.value) == (
        "a P cannot supply the phase needed for phase_margin=60.0 deg at crossover=1.0 rad/s with loop_sign=1"
    )


@pytest.mark.parametrize("plant", [EQ16, LAG, control.ss(LAG)], ids=["Eq16", "lag", "lag-ss"])
def test_tf_polynomials_and_zinv_coefficients_filter_like_the_plant(plant):
    """lfilter with the padded coefficients is the plant's own response, delay included."""
    from scipy import signal

    num, den = pid.tf_polynomials(plant)
    assert den[0] == 1.0 and num[0] != 0.0
    u = np.random.default_rng(4).standard_normal(300)
    y = signal.lfilter(*pid.zinv_coefficients(num, den), u)
    expected = _forced(plant, u)
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)))
    assert y[0] == 0.0  # strictly proper: one sample of delay at least


def test_zinv_coefficients_errors():
    with pytest.raises(ValueError) as info:
        pid.zinv_coefficients([1.0, 2.0, 3.0], [1.0, -0.5])
    assert str(info.value) == (
        "num must have at most len(den) = 2 coefficients (a proper transfer function), got 3"
    )


# --- payload_sweep ----------------------------------------------------------------------


def _sweep_inputs(n=12_500, dt=DT):
    """A short step and load record, with a Welch segment fine enough (2 Hz) for the f1 band."""
    t = np.arange(n) * dt
    reference = np.where(t >= 0.01, 1.0, 0.0)
    load = np.where(t < 0.1, 1.0, np.where(t < 0.2, -1.0, 0.0))
    controllers = {  # a P keeps the undamped arm's poles on the unit circle; notebook 05's PID does not
        "P": pid.DiscretePID(50.0, dt=dt),
        "ARX-tuned PID": pid.DiscretePID(8185.0, 9.69e5, 17.1, dt=dt, tf=2.09e-4),
    }
    return t, reference, load, controllers


def test_payload_sweep_equals_the_sweep_written_out():
    """The table is notebook 06's loop over payloads and controllers, written the plain way."""
    import pandas as pd

    from flexarm import modes, validation

    t, reference, load, controllers = _sweep_inputs()
    window = (t >= 0.01) & (t < 0.3)
    kw = dict(u_scale=0.3, y_scale=0.544)
    table = pid.payload_sweep(
        controllers, [0.0, 0.02], reference, load, **kw, step_window=(0.01, 0.3), nperseg=len(t)
    )
    rows = []
    zero = np.zeros_like(load)
    for grams in [0, 20]:
        params = ArmParameters(payload=grams / 1000)
        arm = fd.arm_plant(params, DT, **kw)
        f1 = modes.natural_frequencies(params, 1)[0]
        for name, ctrl in controllers.items():
            poles = pid.closed_loop_poles(arm, ctrl)
            unstable = int(np.sum(np.abs(poles) > 1.0 + 1e-9))
            row = {"payload (g)": grams, "controller designed on": name, "first resonance (Hz)": f1,
                   "unstable closed-loop poles": unstable, "max |closed-loop pole|": np.abs(poles).max(),
                   "overshoot (%)": np.nan, "steady-state error": np.nan, "attenuation at f1 (dB)": np.nan}
            if unstable == 0:
                res = pid.closed_loop(arm, ctrl, reference)
                m = pid.step_metrics(t[window], res.y[window], reference[window])
                free = pid.closed_loop(arm, pid.DiscretePID(0.0, dt=DT), zero, load, "input").y
                controlled = pid.closed_loop(arm, ctrl, zero, load, "input").y
                H = [validation.frf(load, y, 1.0 / DT, nperseg=len(t)) for y in (free, controlled)]
                row |= {"overshoot (%)": m.overshoot, "steady-state error": m.steady_state_error,
                        "attenuation at f1 (dB)": pid.attenuation_db(H[0].f, H[0].H, H[1].H, [f1])[0]}
            rows.append(row)
    expected = pd.DataFrame(rows).set_index(["payload (g)", "controller designed on"])
    pd.testing.assert_frame_equal(table, expected, check_exact=True)
    # both branches ran: the P loop is simulated, the unstable PID is not
    unstable = table["unstable closed-loop poles"].tolist()
    assert unstable[0] == unstable[2] == 0 and unstable[1] > 0 and unstable[3] > 0
    assert table["attenuation at f1 (dB)"].isna().tolist() == [False, True, False, True]
    # the P loop leaves the undamped arm's modes on the unit circle: it never settles, so it has
    # no overshoot (step_metrics' settled is False), like the unstable loop
    assert table["overshoot (%)"].isna().all()
    grams = table.index.get_level_values(0).tolist()
    assert grams == [0, 0, 20, 20] and all(isinstance(g, int) for g in grams)  # whole grams as integers
    odd = pid.payload_sweep({"P": controllers["P"]}, [0.0125], reference, load, **kw, nperseg=len(t))
    assert odd.index.get_level_values(0).tolist() == [12.5]  # part of a gram stays a float


def test_payload_sweep_errors():
    t, reference, load, controllers = _sweep_inputs(n=100)
    with pytest.raises(ValueError) as info:
        pid.payload_sweep(controllers, [-0.005], reference, load)
    assert str(info.value) == "payloads[0] must be finite and in [0, inf), got -0.005"
    with pytest.raises(ValueError) as info:
        pid.payload_sweep({"C(z)": controllers["P"].to_tf()}, [0], reference, load)
    assert str(info.value) == "controllers['C(z)'] must be a DiscretePID, got TransferFunction"
    with pytest.raises(ValueError) as info:
        pid.payload_sweep({}, [0], reference, load)
    assert str(info.value) == "controllers and payloads must not be empty, got 0 controllers and 1 payloads"
    with pytest.raises(ValueError, match="sampling times differ"):
        pid.payload_sweep({"P": pid.DiscretePID(1.0, dt=1e-5)}, [0], reference, load)
