"""The hybrid model (OE plus a network on its states and input, trained in free run), and the
free-run fit against the measured and the noise-free output."""

import math

import numpy as np
import pytest
import torch

from flexarm import ident
from flexarm.params import LAB_DRIVE, ArmParameters
from flexarm.studies.intelligent import drive_record
from flexarm.validation import fit_percent

DT = 1e-3
ORDER = 10
LINEAR = ArmParameters(damping_ratio=0.01)
NONLINEAR = ArmParameters(**LAB_DRIVE, damping_ratio=0.01)
#: the settings of the nonlinear test (notebook 11's): measured margins in the test's docstring
NL_SETTINGS = dict(hidden=16, rounds=4, max_iter=40)


@pytest.fixture(scope="module")
def small():
    """A short PRBS record of the linear arm, for the cheap tests."""
    rec = drive_record(LINEAR, "prbs", 2.0, seed=0)
    sys = ident.oe(rec.u, rec.y, DT, 4, max_nfev=10)
    return rec, sys


def _fits(model, rec):
    return ident.free_run_fits(model, rec.u, rec.y, rec.y_clean)


@pytest.mark.slow
def test_on_the_linear_arm_the_hybrid_is_the_oe_model_it_starts_from():
    """Nothing to win: held out, the hybrid's fits are OE's within 0.05 points, and what the
    network adds to the free run is below the sensor's noise (0.1 mm, about 1 % of the
    output's spread)."""
    est = drive_record(LINEAR, "prbs", 10.0, seed=0)
    val = [drive_record(LINEAR, "chirp", 5.0, seed=1), drive_record(LINEAR, "bang_bang", 5.0, seed=2)]
    oe = ident.oe(est.u, est.y, DT, ORDER, max_nfev=30)
    hyb = ident.hybrid(est.u, est.y, DT, init=oe, hidden=8, rounds=2, max_iter=20)
    assert hyb.linear is oe
    for rec in val:
        f_oe, f_hyb = _fits(oe, rec), _fits(hyb, rec)
        for kind in ("measured", "noise_free"):
            assert abs(f_hyb[kind] - f_oe[kind]) <= 0.05, (rec.excitation, kind, f_oe, f_hyb)
        assert np.std(hyb.correction(rec.u)) < 1e-4  # m: the sensor's noise


@pytest.mark.slow
def test_on_the_nonlinear_arm_the_hybrid_beats_oe_of_its_order_on_held_out_small_motions():
    """The drive of LAB_DRIVE (friction, backlash, dead zone); 30 s to estimate on, half a
    full-torque PRBS and half a multisine of lower RMS (notebook 11's record).

    Measured (OMP_NUM_THREADS=1, OE of order 10), noise-free free-run fits: on a held-out
    multisine OE 56.5 %, hybrid 77.5 %; on the last 20 % of the estimation record (never
    trained on) OE 44.5 %, hybrid 73.7 %. On a held-out bang-bang the hybrid is within about
    a point of OE, on either side with the CPU's arithmetic (the training's path depends on
    rounding): OE 90.25 %, hybrid 91.02 % here, 90.26 % and 89.26 % with
    OPENBLAS_CORETYPE=Sandybridge. (On a held-out chirp it loses 1-2 points: notebook 11.)
    """
    est = drive_record(NONLINEAR, ("prbs", "multisine"), 30.0, seed=0)
    multisine = drive_record(NONLINEAR, "multisine", 5.0, seed=4)
    bang = drive_record(NONLINEAR, "bang_bang", 5.0, seed=2)
    oe = ident.oe(est.u, est.y, DT, ORDER, max_nfev=30)
    hyb = ident.hybrid(est.u, est.y, DT, init=oe, **NL_SETTINGS)
    assert hyb.rounds_kept >= 1
    fit_oe, fit_hyb = hyb.validation_fit
    assert fit_hyb > fit_oe + 10.0
    for kind in ("measured", "noise_free"):
        f_oe, f_hyb = _fits(oe, multisine)[kind], _fits(hyb, multisine)[kind]
        assert f_hyb > f_oe + 10.0, (kind, f_oe, f_hyb)
        f_oe, f_hyb = _fits(oe, bang)[kind], _fits(hyb, bang)[kind]
        assert abs(f_hyb - f_oe) < 1.5, (kind, f_oe, f_hyb)


def test_training_is_deterministic_and_restores_torch(small):
    rec, sys = small
    threads, det = torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()
    warn = torch.is_deterministic_algorithms_warn_only_enabled()
    a = ident.hybrid(rec.u, rec.y, DT, init=sys, hidden=4, chunk=100, rounds=2, max_iter=5, seed=3)
    torch.use_deterministic_algorithms(True, warn_only=True)  # a caller's own setting, restored as it was
    try:
        b = ident.hybrid(rec.u, rec.y, DT, init=sys, hidden=4, chunk=100, rounds=2, max_iter=5, seed=3)
        assert torch.are_deterministic_algorithms_enabled()
        assert torch.is_deterministic_algorithms_warn_only_enabled()
    finally:
        torch.use_deterministic_algorithms(det, warn_only=warn)
    assert torch.get_num_threads() == threads
    assert torch.are_deterministic_algorithms_enabled() == det
    for name in ("w1", "b1", "w2", "b2", "state_scale"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(a.simulate(rec.u), b.simulate(rec.u))
    c = ident.hybrid(rec.u, rec.y, DT, init=sys, hidden=4, chunk=100, rounds=2, max_iter=5, seed=4)
    assert not np.array_equal(a.w1, c.w1)  # the seed is used


def test_the_untrained_hybrid_is_its_linear_model(small):
    rec, sys = small
    hyb = ident.hybrid(rec.u, rec.y, DT, init=sys, hidden=4, chunk=100, rounds=1, max_iter=1)
    zero = type(hyb)(**{**hyb.__dict__, "w2": np.zeros_like(hyb.w2), "b2": np.zeros_like(hyb.b2)})
    np.testing.assert_allclose(zero.simulate(rec.u), ident.free_run(sys, rec.u), rtol=0,
                               atol=1e-12 * np.ptp(rec.y))
    network = 4 * (4 + 1) + 4 + 2 * 4 + 2  # w1 (hidden, states + 1), b1, w2 (2, hidden), b2
    assert zero.n_parameters == 2 * 4 + network  # the OE model's poles and residues
    full = type(hyb)(**{**zero.__dict__, "linear_trained": True})
    assert full.n_parameters == 4 * 4 + 4 + 4 + network  # A, B and C all trained
    np.testing.assert_array_equal(np.sort_complex(zero.poles()), np.sort_complex(ident.poles(sys)))


def test_the_order_must_be_inits_and_its_dt_the_records(small):
    rec, sys = small
    with pytest.raises(ValueError) as info:
        ident.hybrid(rec.u, rec.y, DT, 6, init=sys, hidden=4, chunk=100, rounds=1, max_iter=1)
    assert str(info.value) == "order must be init's state dimension 4 (or None), got 6"
    same = ident.hybrid(rec.u, rec.y, DT, 4, init=sys, hidden=4, chunk=100, rounds=1, max_iter=1)
    near = ident.hybrid(rec.u, rec.y, DT * (1 + 1e-12), init=sys, hidden=4, chunk=100, rounds=1,
                        max_iter=1)
    assert np.array_equal(same.w1, near.w1)  # a dt from np.diff(t), equal to rounding, is the same dt
    with pytest.raises(ValueError, match=r"init's dt must be the record's dt"):
        ident.hybrid(rec.u, rec.y, 2 * DT, init=sys, hidden=4, chunk=100, rounds=1, max_iter=1)


def test_select_order_takes_the_hybrid(small):
    rec, _ = small
    val = drive_record(LINEAR, "chirp", 2.0, seed=1)
    sel = ident.select_order(rec.u, rec.y, val.u, val.y, DT, orders=[4], method="hybrid",
                             initial_state="zero", hidden=4, chunk=100, rounds=1, max_iter=3, oe_max_nfev=5)
    model = sel.models[4]
    assert isinstance(model, ident.HybridModel)
    row = sel.table.loc[4]
    assert row["free_run"] == "ok" and row["n_params"] == model.n_parameters
    expected = fit_percent(val.y, model.simulate(val.u))
    assert math.isclose(row["fit_free_run"], expected, rel_tol=0, abs_tol=1e-9)
    with pytest.raises(ValueError, match=r"options \['feedthrough'\] are not options of hybrid"):
        ident.select_order(rec.u, rec.y, val.u, val.y, DT, orders=[4], method="hybrid", feedthrough=True)


def test_compare_hybrid_estimates_the_start_of_its_linear_part(small):
    rec, sys = small
    hyb = ident.hybrid(rec.u, rec.y, DT, init=sys, hidden=4, chunk=100, rounds=1, max_iter=1)
    zero = ident.compare_hybrid(hyb, rec.u, rec.y, initial_state="zero")
    assert zero.initial_state == "zero" and np.array_equal(zero.x0, np.zeros(4))
    est = ident.compare_hybrid(hyb, rec.u, rec.y)
    lin = ident.compare(sys, rec.u, rec.y)
    np.testing.assert_allclose(est.x0, lin.x0)
    given = ident.compare_hybrid(hyb, rec.u, rec.y, initial_state=est.x0)
    assert given.initial_state == "given" and given.fit == est.fit


def test_fit_both_ways_is_fit_percent_of_the_free_run(small):
    rec, sys = small
    y_sim = ident.free_run(sys, rec.u)
    fits = ident.free_run_fits(sys, rec.u, rec.y, rec.y_clean)
    assert fits == {"measured": fit_percent(rec.y, y_sim), "noise_free": fit_percent(rec.y_clean, y_sim)}
    assert ident.fit_noise_free(sys, rec.u, rec.y_clean) == fits["noise_free"]
    # the noise-free fit has no noise ceiling: it is the higher one for a good model
    assert fits["noise_free"] > fits["measured"]


def test_bad_inputs_are_named(small):
    rec, sys = small
    u, y = rec.u, rec.y
    cases = [
        (dict(hidden=0), r"hidden must be an integer in \[1, 256\], got 0"),
        (dict(hidden=1000), r"hidden must be an integer in \[1, 256\], got 1000"),
        (dict(chunk=5), r"chunk must be an integer in \[10, inf\], got 5"),
        (dict(rounds=0), r"rounds must be an integer in \[1, inf\], got 0"),
        (dict(max_iter=0), r"max_iter must be an integer in \[1, inf\], got 0"),
        (dict(validation_fraction=0.7), r"validation_fraction must be in \(0\.0, 0\.5\], got 0\.7"),
        (dict(validation_fraction=0.0), r"validation_fraction must be in \(0\.0, 0\.5\], got 0\.0"),
        (dict(seed=-1), r"seed must be an integer in \[0, inf\], got -1"),
        (dict(chunk=1900), r"chunk=1900 must fit at least once in the 1600 samples"),
    ]
    for kwargs, match in cases:
        with pytest.raises(ValueError, match=match):
            ident.hybrid(u, y, DT, init=sys, **kwargs)
    with pytest.raises(TypeError, match="train_linear must be True or False, got 'yes'"):
        ident.hybrid(u, y, DT, init=sys, train_linear="yes")
    with pytest.raises(ValueError, match="order must be given when init is not"):
        ident.hybrid(u, y, DT)
    with pytest.raises(ValueError, match=r"init's dt must be the record's dt = 0\.002 s, got 0\.001"):
        ident.hybrid(u, y, 2e-3, init=sys)
    with pytest.raises(ValueError, match="y must not be constant"):
        ident.hybrid(u, np.zeros_like(y), DT, init=sys)
    hyb = ident.hybrid(u, y, DT, init=sys, hidden=2, chunk=100, rounds=1, max_iter=1)
    with pytest.raises(ValueError, match="x0 must hold the model's 4 states, got 3"):
        hyb.simulate(u, np.zeros(3))
    with pytest.raises(ValueError, match="initial_state must be one of"):
        ident.compare_hybrid(hyb, u, y, initial_state="rest")
    with pytest.raises(ValueError, match="model must be a HybridModel, got StateSpace"):
        ident.compare_hybrid(sys, u, y)
    with pytest.raises(ValueError, match="sys is a HybridModel: the model files hold linear models only"):
        ident.model_entry("hybrid", hyb, output="tip_deflection")
    with pytest.raises(ValueError, match="model must be a control.StateSpace, an ARXModel, a HybridModel"):
        ident.free_run_fits(object(), u, y, rec.y_clean)
    with pytest.raises(ValueError, match="y_clean"):
        ident.free_run_fits(sys, u, y, rec.y_clean[:-1])
