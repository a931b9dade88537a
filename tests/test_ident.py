"""Identification that simulates: N4SID, OE, ARX on a known two-mode system at 100 Hz and 10 kHz."""

import control
import numpy as np
import pytest

from flexarm import ident
from flexarm.arx import ARXModel
from flexarm.errors import DivergenceError
from flexarm.validation import fit_percent

F_HZ, ZETA, GAIN = (5.0, 20.0), (0.02, 0.03), (2.0, 0.5)


def _plant():
    s = control.tf("s")
    g = 0
    for f, z, k in zip(F_HZ, ZETA, GAIN, strict=True):
        w = 2 * np.pi * f
        g = g + k * w**2 / (s**2 + 2 * z * w * s + w**2)
    return control.ss(g)


def _record(dt, duration, seed, kind):
    """A noisy record (40 dB) of the two-mode plant, sampled with a ZOH at dt."""
    n = round(duration / dt)
    u = ident.excitation(kind, n, dt, amplitude=1.0, band_hz=40.0, seed=seed)
    y = control.forced_response(control.c2d(_plant(), dt), U=u).outputs
    rng = np.random.default_rng(seed + 100)
    return u, y + 0.01 * np.std(y) * rng.standard_normal(n)


@pytest.fixture(scope="module", params=[1e-2, 1e-4], ids=["100Hz", "10kHz"])
def data(request):
    dt = request.param
    duration = 120.0 if dt == 1e-2 else 12.0
    est = _record(dt, duration, 0, "prbs")
    val = _record(dt, duration / 2, 1, "multisine")
    return dt, est, val


def test_n4sid_finds_the_resonances_at_any_sampling_rate(data):
    dt, (u, y), _ = data
    sys = ident.n4sid(u, y, dt, 4)
    assert isinstance(sys, control.StateSpace) and sys.dt == dt and sys.nstates == 4
    fn, zeta = ident.resonances(sys)
    np.testing.assert_allclose(fn, F_HZ, rtol=0.01)
    np.testing.assert_allclose(zeta, ZETA, rtol=0.2)


def test_output_error_model_simulates_held_out_data(data):
    dt, (u, y), (uv, yv) = data
    sys = ident.oe(u, y, dt, 4)
    fn, zeta = ident.resonances(sys)
    np.testing.assert_allclose(fn, F_HZ, rtol=0.01)
    fit = fit_percent(yv, ident.free_run(sys, uv))
    assert fit > 95.0
    # no better fit is possible than the noise allows: 40 dB is a 99 % fit
    assert fit < 99.1
    start = fit_percent(yv, ident.free_run(ident.n4sid(u, y, dt, 4), uv))
    assert fit >= start - 1e-9  # the optimiser never returns worse than its start


def test_oe_from_an_arx_start_and_arx_for_comparison():
    u, y = _record(1e-2, 120.0, 0, "prbs")
    uv, yv = _record(1e-2, 60.0, 1, "multisine")
    a = ident.arx_lstsq(u, y, 1e-2, 4)
    assert isinstance(a, ARXModel) and a.dt == 1e-2
    sys = ident.oe(u, y, 1e-2, init=a)
    assert fit_percent(yv, ident.free_run(sys, uv)) > 95.0
    # ARX, biased by the output noise, simulates worse than the OE model it started
    assert fit_percent(yv, ident.free_run(a, uv)) < fit_percent(yv, ident.free_run(sys, uv)) - 5


def test_thin_svd_step_is_nfoursid_system_identification():
    import pandas as pd
    from nfoursid.nfoursid import NFourSID

    u, y = _record(1e-2, 8.0, 0, "prbs")
    frame = pd.DataFrame({"u": u / np.std(u), "y": y / np.std(y)})
    sid = NFourSID(frame, output_columns=["y"], input_columns=["u"], num_block_rows=10)
    sid.subspace_identification()
    ref, _ = sid.system_identification(rank=4)
    ours = ident.n4sid(u, y, 1e-2, 4, decimation=1)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(ours.A)),
                               np.sort_complex(np.linalg.eigvals(ref.a)), rtol=1e-8)
    refsys = control.ss(ref.a, ref.b / np.std(u), ref.c * np.std(y), ref.d * np.std(y) / np.std(u), 1e-2)
    np.testing.assert_allclose(ident.free_run(ours, u), ident.free_run(refsys, u), rtol=1e-7,
                               atol=1e-9 * np.max(np.abs(y)))


def test_n4sid_orders_shares_one_decomposition_and_matches_n4sid_order_by_order():
    u, y = _record(1e-2, 60.0, 0, "prbs")
    many = ident.n4sid_orders(u, y, 1e-2, [4, 2, 6])
    assert list(many) == [4, 2, 6]
    for n, sys in many.items():
        one = ident.n4sid(u, y, 1e-2, n)
        assert sys.nstates == n
        np.testing.assert_allclose(ident.free_run(sys, u), ident.free_run(one, u), rtol=1e-10,
                                   atol=1e-12 * np.max(np.abs(y)))
    with pytest.raises(ValueError, match=r"^orders must hold at least one integer, got none"):
        ident.n4sid_orders(u, y, 1e-2, [])


def test_simulate_agrees_with_python_control():
    rng = np.random.default_rng(5)
    sys = control.c2d(_plant(), 1e-2)
    u = rng.standard_normal(3000)
    np.testing.assert_allclose(ident.free_run(sys, u), control.forced_response(sys, U=u).outputs,
                               rtol=1e-9, atol=1e-12)
    # a defective A (double integrator) takes the state recursion
    dbl = control.c2d(control.ss(control.tf([1.0], [1.0, 0.0, 0.0])), 0.1)
    u = rng.standard_normal(200)
    np.testing.assert_allclose(ident.free_run(dbl, u), control.forced_response(dbl, U=u).outputs,
                               rtol=1e-9, atol=1e-12)
    arxm = ARXModel([-1.5, 0.7], [0.1, 0.05], dt=1e-2)
    np.testing.assert_allclose(ident.free_run(ident.to_state_space(arxm), u), arxm.simulate(u),
                               rtol=1e-9, atol=1e-12)
    with pytest.raises(DivergenceError, match="diverged at sample"):
        ident.free_run(control.ss([[1e3]], [[1.0]], [[1.0]], [[0.0]], 1.0), np.ones(200))


def test_resonances_of_a_known_discrete_system():
    fn, zeta = ident.resonances(control.c2d(_plant(), 1e-3))
    np.testing.assert_allclose(fn, F_HZ, rtol=1e-9)
    np.testing.assert_allclose(zeta, ZETA, rtol=1e-8)
    fn, _ = ident.resonances(control.c2d(_plant(), 1e-3), max_hz=10.0)
    np.testing.assert_allclose(fn, [5.0])


def test_units_do_not_matter():
    u, y = _record(1e-2, 60.0, 0, "prbs")
    a = ident.oe(u, y, 1e-2, 4)
    b = ident.oe(1e3 * u, 1e-6 * y, 1e-2, 4)
    np.testing.assert_allclose(ident.resonances(b)[0], ident.resonances(a)[0], rtol=1e-6)
    np.testing.assert_allclose(ident.free_run(b, 1e3 * u), 1e-6 * ident.free_run(a, u),
                               rtol=1e-5, atol=1e-6 * 1e-6 * np.max(np.abs(y)))


def test_order_selection_by_free_run_fit_and_aic():
    u, y = _record(1e-2, 120.0, 0, "prbs")
    uv, yv = _record(1e-2, 60.0, 1, "multisine")
    sel = ident.select_order(u, y, uv, yv, 1e-2, orders=[2, 4, 6], method="n4sid")
    t = sel.table
    assert list(t.index) == [2, 4, 6] and sel.method == "n4sid"
    assert sel.best_order in (4, 6) and sel.best_by["aic"] in (4, 6)
    assert t.loc[2, "fit_free_run"] < 80 < 95 < t.loc[4, "fit_free_run"]
    assert t.loc[4, "aic"] < t.loc[2, "aic"]
    assert t["fit_one_step"].isna().all() and "fit_one_step" not in sel.best_by
    # ARX: the one-step verdict flatters every order
    arx_sel = ident.select_order(u, y, uv, yv, 1e-2, orders=[2, 4], method="arx")
    at = arx_sel.table
    assert (at["fit_one_step"] > at["fit_free_run"] + 10).all()
    assert list(at.columns) == ["n_params", "fit_free_run", "fit_zero_start", "fit_one_step", "aic",
                                "max_pole_modulus", "free_run"]
    # these records start at rest: the estimated start can only gain, and gains little
    assert (t["fit_free_run"] >= t["fit_zero_start"] - 1e-9).all()
    assert (t["fit_free_run"] - t["fit_zero_start"]).max() < 1.0


def _two_modes(n=20000, seed=0):
    """A made-up record of two modes at 4 and 17 Hz (damping 0.02, 0.03), 40 dB, 1 ms."""
    s = []
    for f, z in ((4.0, 0.02), (17.0, 0.03)):
        w = 2 * np.pi * f
        s += [complex(-z * w, w * np.sqrt(1 - z * z))]
    sysc = control.ss(control.zpk([], s + [np.conj(x) for x in s], 1.0))
    sysc = sysc / abs(control.evalfr(sysc, 0))
    sysd = control.c2d(control.ss(sysc.A, sysc.B, sysc.C, sysc.D), 1e-3)
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    y0 = ident.free_run(sysd, u)
    y = y0 + np.std(y0) * 0.01 * rng.standard_normal(n)
    return u[: n // 2], y[: n // 2], u[n // 2 :], y[n // 2 :]


def test_order_selection_survives_a_users_record():
    ue, ye, uv, yv = _two_modes()
    # the automatic decimation (18) put order 8's poles on the negative real axis: now halved
    sel = ident.select_order(ue, ye, uv, yv, 1e-3, [2, 4, 6, 8], method="n4sid")
    assert list(sel.table["free_run"]) == ["ok"] * 4
    assert sel.best_at_top_end and "highest order tried (8)" in sel.notes[0]
    # options reach the estimator; an order it refuses is a row with the reason
    sel = ident.select_order(ue, ye, uv, yv, 1e-3, [2, 4, 12], method="n4sid", block_rows=10)
    assert sel.table.loc[12, "free_run"] == "failed: order must be at most block_rows = 10, got 12"
    assert np.isnan(sel.table.loc[12, "fit_free_run"]) and 12 not in sel.models
    assert sel.best_order == 4 and "orders [12] failed" in sel.notes[-1]
    with pytest.raises(ValueError, match=r"options \['max_nfev'\] are not options of n4sid"):
        ident.select_order(ue, ye, uv, yv, 1e-3, [2], method="n4sid", max_nfev=3)
    with pytest.raises(ValueError, match="no order gave a n4sid model of this record .order 12: failed"):
        ident.select_order(ue, ye, uv, yv, 1e-3, [12], method="n4sid", block_rows=10)
    oe_sel = ident.select_order(ue, ye, uv, yv, 1e-3, [2, 4, 6], method="oe", max_nfev=50)
    assert oe_sel.best_order in (4, 6) and oe_sel.table.loc[4, "fit_free_run"] > 98.5  # the ceiling: 99
    fn, zeta = ident.resonances(oe_sel.models[4])
    np.testing.assert_allclose(fn, [4.0, 17.0], rtol=1e-3)
    np.testing.assert_allclose(zeta, [0.02, 0.03], rtol=0.05)


def test_order_selection_estimates_the_start_of_a_record_cut_from_an_experiment():
    ue, ye, uv, yv = _two_modes()
    est = ident.select_order(ue, ye, uv, yv, 1e-3, [4], method="oe", max_nfev=50)
    zero = ident.select_order(ue, ye, uv, yv, 1e-3, [4], method="oe", max_nfev=50, initial_state="zero")
    assert est.initial_state == "estimate" and zero.initial_state == "zero"
    assert est.table.loc[4, "fit_free_run"] > zero.table.loc[4, "fit_free_run"] + 1.0
    assert zero.table.loc[4, "fit_free_run"] == zero.table.loc[4, "fit_zero_start"]
    with pytest.raises(ValueError, match="initial_state must be one of"):
        ident.select_order(ue, ye, uv, yv, 1e-3, [4], initial_state=np.zeros(4))


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda u, y: ident.n4sid(u, y, 0.0, 2), r"^dt must be finite and in \(0, inf\), got 0.0"),
        (lambda u, y: ident.n4sid(u[:-1], y, 0.01, 2), r"^u and y must have the same length"),
        (lambda u, y: ident.n4sid(u, np.zeros_like(y), 0.01, 2), r"^y must not be constant"),
        (lambda u, y: ident.n4sid(u, y, 0.01, 0), r"^order must be an integer in \[1, inf\], got 0"),
        (lambda u, y: ident.n4sid(u, y, 0.01, 12, block_rows=10), r"^order must be at most block_rows = 10"),
        (lambda u, y: ident.n4sid(u[:30], y[:30], 0.01, 2), r"^order=2 needs u and y of at least 42 samples"),
        (lambda u, y: ident.oe(u, y, 0.01), r"^order must be given when init is not"),
        (lambda u, y: ident.oe(u, y, 0.01, init="model"), r"^init must be a control.StateSpace or an ARX"),
        (lambda u, y: ident.select_order(u, y, u, y, 0.01, method="pem"), r"^method must be one of"),
        (lambda u, y: ident.select_order(u, y, u, y, 0.01, orders=[]), r"^orders must hold at least one"),
    ],
)
def test_bad_input_is_refused(call, message):
    u, y = _record(1e-2, 2.0, 0, "prbs")
    with pytest.raises(ValueError, match=message):
        call(u, y)


def test_the_fd_arm_lab_record_is_identified_to_its_resonances():
    """A lab experiment at 0 g: PRBS to estimate on, chirp to validate on."""
    from flexarm import fd

    est = ident.identification_record("prbs", 20.0, seed=0)
    val = ident.identification_record("chirp", 10.0, seed=1)
    sys = ident.n4sid(est.u, est.y, est.dt, 12)
    f_fd = fd.natural_frequencies(est.params, est.n_segments, 3, fd_step=est.fd_step)
    fn = ident.resonances(sys, max_hz=70.0)[0]
    np.testing.assert_allclose(fn[:3], f_fd, rtol=0.01)
    assert fit_percent(val.y, ident.free_run(sys, val.u)) > 95.0
    # the one-step criterion flatters ARX, whose free run does not simulate the arm
    a = ident.arx_lstsq(est.u, est.y, est.dt, 8)
    assert fit_percent(val.y, a.predict(val.u, val.y)) > 90.0
    assert fit_percent(val.y, ident.free_run(a, val.u)) < 50.0


def test_model_entry_round_trips_through_json():
    import json

    sys = control.c2d(_plant(), 1e-2)
    entry = json.loads(json.dumps(ident.model_entry("oe", sys, payload=0.05, output="tip_deflection")))
    head = (entry["name"], entry["payload"], entry["output"], entry["dt"])
    assert head == ("oe", 0.05, "tip_deflection", 0.01)
    back = control.ss(entry["A"], entry["B"], entry["C"], entry["D"], entry["dt"])
    u = np.random.default_rng(0).standard_normal(500)
    np.testing.assert_array_equal(ident.free_run(back, u), ident.free_run(sys, u))
    arx_entry = ident.model_entry("arx", ARXModel([-1.5, 0.7], [0.1, 0.05], dt=0.01), payload=0.0, output="y")
    assert np.shape(arx_entry["A"]) == (2, 2)
    with pytest.raises(ValueError, match=r"^payload must be finite and in \[0, inf\), got -1.0"):
        ident.model_entry("oe", sys, payload=-1.0, output="y")


def test_simulate_stops_at_a_bound_tied_to_the_data():
    """An unstable model's free run is a divergence once it leaves the bound, at the first
    sample that does, with the run before it; without a bound it runs to the float range."""
    unstable = control.ss([[1.01]], [[1.0]], [[1.0]], [[0.0]], 1.0)  # grows 1 % a sample
    u = np.r_[1.0, np.zeros(999)]
    y = ident.free_run(unstable, u)
    assert np.isfinite(y).all() and y[-1] > 1e4  # 1.01^998: large, finite, not refused
    with pytest.raises(DivergenceError) as info:
        ident.free_run(unstable, u, bound=100.0)
    k = int(np.argmax(np.abs(y) > 100.0))
    assert info.value.sample == k and info.value.bound == 100.0
    np.testing.assert_array_equal(info.value.partial, y[:k])


def test_select_order_marks_unstable_models_and_exploding_runs():
    """select_order's free_run column: a model with a pole outside the unit circle is an
    'unstable model' even when its run stays within the bound, and a run past 100 times the
    record's largest |y| is 'diverged at sample k', with fit -inf."""
    rng = np.random.default_rng(4)
    u = rng.standard_normal(400)
    grow = control.ss([[1.002]], [[1.0]], [[1.0]], [[0.0]], 1.0)  # a slow instability
    y = ident.free_run(grow, u) + 1e-3 * rng.standard_normal(400)
    sel = ident.select_order(u, y, u, y, 1.0, (1,), method="n4sid")
    row = sel.table.loc[1]
    assert row["max_pole_modulus"] > 1.0
    assert row["free_run"] == "unstable model"
    u_long = rng.standard_normal(20_000)
    level = ident.free_run(grow, u_long[:400]).max() * (1.0 + 1e-3 * rng.standard_normal(20_000))
    sel = ident.select_order(u, y, u_long, level, 1.0, (1,), method="n4sid")
    row = sel.table.loc[1]
    assert row["free_run"].startswith("diverged at sample") and row["fit_free_run"] == -np.inf
