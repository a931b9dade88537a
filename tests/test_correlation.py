"""Billings-Voon correlation tests (flexarm.validation.correlation_tests)."""

import re

import numpy as np
import pytest

from flexarm.validation import CORRELATION_TESTS, correlation_tests


def _brute(a, b, tau):
    """sum_t a'(t - tau) b'(t) / sqrt(sum a'^2 sum b'^2), by a loop over t."""
    a = a - a.mean()
    b = b - b.mean()
    n = len(a)
    s = sum(a[t - tau] * b[t] for t in range(n) if 0 <= t - tau < n)
    return s / np.sqrt(np.dot(a, a) * np.dot(b, b))


def _white(n=5000, seed=0):
    rng = np.random.default_rng(seed)
    return rng.standard_normal(n), rng.standard_normal(n)


def test_agrees_with_brute_force():
    rng = np.random.default_rng(1)
    u = rng.uniform(-1, 2, 300)  # not zero-mean: the means must be removed
    e = rng.standard_normal(300) + 0.3
    c = correlation_tests(u, e, max_lag=7)
    np.testing.assert_array_equal(c.lags, np.arange(-7, 8))
    for k, tau in enumerate(c.lags):
        tau = int(tau)
        assert c.phi_ee[k] == pytest.approx(_brute(e, e, tau), abs=1e-12)
        assert c.phi_ue[k] == pytest.approx(_brute(u, e, tau), abs=1e-12)
        # E[e(t) e(t-1-tau) u(t-1-tau)]: the product e u, lagged by 1 + tau
        assert c.phi_e_eu[k] == pytest.approx(_brute(e * u, e, tau + 1), abs=1e-12)
        assert c.phi_u2_e[k] == pytest.approx(_brute(u**2, e, tau), abs=1e-12)
        assert c.phi_u2_e2[k] == pytest.approx(_brute(u**2, e**2, tau), abs=1e-12)


def test_normalised_and_band():
    u, e = _white(2500)
    c = correlation_tests(u, e, max_lag=30)
    assert c.phi_ee[c.lags == 0][0] == pytest.approx(1.0)
    for name in CORRELATION_TESTS:
        assert np.all(np.abs(getattr(c, name)) <= 1.0)
    assert c.band == pytest.approx(1.96 / 50)
    assert c.tested == {"phi_ee": 30, "phi_ue": 61, "phi_e_eu": 31, "phi_u2_e": 61, "phi_u2_e2": 61}


def test_white_residual_independent_of_input_passes_all_five():
    u, e = _white()
    c = correlation_tests(u, e, max_lag=20)
    assert c.passed == dict.fromkeys(CORRELATION_TESTS, True)
    assert c.table()["passed"].all()


def test_unmodelled_square_term_fails_phi_u2_e():
    u, w = _white()
    e = w + 0.5 * (np.r_[0.0, u[:-1]] ** 2 - 1.0)  # a missed u(t-1)^2 term
    c = correlation_tests(u, e, max_lag=20)
    assert not c.passed["phi_u2_e"]
    assert c.phi_u2_e[c.lags == 1][0] > 0.5
    assert c.passed["phi_ue"]  # the linear test is blind to it (E[u^3] = 0)


def test_unmodelled_linear_term_fails_phi_ue():
    u, w = _white()
    e = w + 0.3 * np.r_[0.0, 0.0, u[:-2]]
    c = correlation_tests(u, e, max_lag=20)
    assert not c.passed["phi_ue"] and c.table().loc["phi_ue", "at_lag"] == 2


def test_coloured_residual_fails_phi_ee():
    _, w = _white()
    e = w + 0.6 * np.r_[0.0, w[:-1]]
    assert not correlation_tests(np.sin(np.arange(5000.0)), e).passed["phi_ee"]


def test_unmodelled_cross_term_fails_phi_e_eu():
    u, w = _white()
    e = w + 0.5 * np.r_[0.0, w[:-1] * u[:-1]]  # e(t) depends on e(t-1) u(t-1)
    c = correlation_tests(u, e, max_lag=20)
    assert not c.passed["phi_e_eu"]
    assert c.table().loc["phi_e_eu", "at_lag"] == 0


def test_short_records_are_refused_because_the_band_means_nothing():
    # at n = 8 or 12 the pass limit z(1 - 0.0025 / m) / sqrt(n) exceeds 1: u against itself
    # (perfectly correlated) used to pass all five tests
    for n in (8, 12, 99):
        u = np.random.default_rng(n).standard_normal(n)
        with pytest.raises(ValueError, match=rf"u and e must hold at least 100 samples, got {n}: "
                           rf"the 95 % band 1.96 / sqrt\(n\) = {1.96 / np.sqrt(n):.2f} is too wide"):
            correlation_tests(u, u, max_lag=3)
    u = np.random.default_rng(0).standard_normal(100)
    c = correlation_tests(u, u, max_lag=3)  # 100 samples: accepted, and e = u fails phi_ue
    assert c.band < 0.2 and max(c.limit.values()) < 0.5
    assert not c.passed["phi_ue"] and c.table().loc["phi_ue", "at_lag"] == 0  # phi_ue(0) = 1


def test_u2_tests_are_not_applicable_to_a_binary_input():
    rng = np.random.default_rng(4)
    u = rng.choice([-1.0, 1.0], 3000)  # u^2 = 1: the two u^2 tests say nothing
    e = rng.standard_normal(3000)
    c = correlation_tests(u, e, max_lag=10)
    assert c.applicable == {"phi_ee": True, "phi_ue": True, "phi_e_eu": True,
                            "phi_u2_e": False, "phi_u2_e2": False}
    assert c.passed["phi_u2_e"] is None and c.passed["phi_u2_e2"] is None
    assert c.verdict("phi_u2_e") == "not applicable" and c.verdict("phi_ue") == "passed"
    table = c.table()
    assert list(table["verdict"]) == ["passed"] * 3 + ["not applicable"] * 2
    assert not np.any(c.phi_u2_e) and not np.any(c.phi_u2_e2)
    # a +-1 input with zeros (the paper's bang-bang torque) has a u^2 that varies: they apply
    c0 = correlation_tests(np.r_[np.zeros(1000), u[:2000]], e, max_lag=10)
    assert all(c0.applicable.values()) and c0.verdict("phi_u2_e") in ("passed", "failed")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((np.zeros(200), np.arange(200.0), 3), "u must not be constant"),
        ((np.arange(200.0), np.ones(200), 3), "e must not be constant"),
        ((np.arange(200.0), np.arange(199.0)), "u and e must have the same length: u has 200, e has 199"),
        ((np.arange(200.0), np.arange(200.0), 199), "max_lag must be an integer in [1, 198], got 199"),
        ((np.arange(10.0), np.r_[np.arange(9.0), np.inf]), "e must be finite, got inf at index 9"),
        ((np.arange(10.0), np.arange(10.0), 3), "u and e must hold at least 100 samples, got 10"),
    ],
)
def test_bad_input(args, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        correlation_tests(*args)
