"""Test signals: bang-bang, step, Simulink's Repeating Sequence, normalisation."""

import numpy as np
import pytest

from flexarm import signals


def test_bang_bang_pulses_and_zero_net_impulse():
    t = signals.time_vector(1000, 1e-3)
    tau = signals.bang_bang(t, 0.3, 0.1, 0.4, 0.7)
    assert np.all(tau[(t >= 0.1) & (t < 0.4)] == 0.3)
    assert np.all(tau[(t >= 0.4) & (t < 0.7)] == -0.3)
    assert np.all(tau[(t < 0.1) | (t >= 0.7)] == 0.0)
    assert tau.sum() == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"t_switch": 0.05}, r"t_switch must be >= t_start = 0.1 .*lasts? -0.05"),
        ({"t_stop": 0.3}, r"t_stop must be >= t_switch = 0.4 .*lasts? -0.1"),
        ({"amplitude": np.inf}, r"amplitude must be finite, got inf"),
        ({"t_start": np.nan}, r"t_start must be"),
    ],
)
def test_bang_bang_bad_arguments(kwargs, message):
    args = {"amplitude": 0.3, "t_start": 0.1, "t_switch": 0.4, "t_stop": 0.7} | kwargs
    with pytest.raises(ValueError, match=message):
        signals.bang_bang(np.linspace(0, 1, 11), **args)


def test_step_is_inclusive_at_the_step_time():
    out = signals.step([0.0, 0.5, 1.0], amplitude=2.0, t_step=0.5, initial=-1.0)
    np.testing.assert_array_equal(out, [-1.0, 2.0, 2.0])


def test_repeating_sequence_matches_simulinks_default_sawtooth():
    t = np.array([0.0, 0.5, 1.0, 1.999, 2.0, 2.5, 5.0])
    np.testing.assert_allclose(signals.repeating_sequence(t, [0, 2], [0, 2]), [0, 0.5, 1, 1.999, 0, 0.5, 1])


def test_repeating_sequence_is_periodic_and_interpolates():
    times, values = [1.0, 1.5, 3.0], [0.0, 1.0, -2.0]
    t = np.linspace(-3, 7, 1001)
    out = signals.repeating_sequence(t, times, values)
    np.testing.assert_allclose(signals.repeating_sequence(t + 2.0, times, values), out, atol=1e-12)
    np.testing.assert_allclose(signals.repeating_sequence([1.25, 2.25], times, values), [0.5, -0.5])


@pytest.mark.parametrize(
    ("times", "values", "message"),
    [
        ([], [], r"times must hold at least 2 samples, got 0"),
        ([0.0], [1.0], r"times must hold at least 2 samples, got 1"),
        ([0, 1, 2], [0, 1], r"times and values must pair up: times has 3, values has 2"),
        ([0, 2, 1], [0, 1, 2], r"times must be non-decreasing, got times\[1\]=2.0 > times\[2\]=1.0"),
        ([1, 1], [0, 1], r"times must span a positive period, got times\[-1\] - times\[0\] = 0.0"),
    ],
)
def test_repeating_sequence_bad_pairs(times, values, message):
    with pytest.raises(ValueError, match=message):
        signals.repeating_sequence([0.0], times, values)


def test_normalize_round_trip_and_range():
    x = np.array([0.0, -3.0, 1.5, 2.0])
    xn, scale = signals.normalize(x)
    assert scale == 3.0
    assert np.max(np.abs(xn)) == 1.0
    np.testing.assert_array_equal(xn * scale, x)


def test_normalize_refuses_a_zero_signal():
    with pytest.raises(ValueError, match=r"x must not be identically zero"):
        signals.normalize(np.zeros(5))


def test_time_vector():
    np.testing.assert_allclose(signals.time_vector(3, 0.5), [0.0, 0.5, 1.0])
    with pytest.raises(ValueError, match=r"n_samples must be an integer in \[1, inf\], got 0"):
        signals.time_vector(0, 0.5)


def test_disturbance_set_a_step_and_a_sequence_switched_on():
    t = signals.time_vector(2000, 1e-3)
    times, values = [0.0, 0.025, 0.075, 0.1], [0.0, 0.2, -0.2, 0.0]
    d = signals.disturbance_set(
        t, step_amplitude=0.2, step_time=1.0, sequence_times=times, sequence_values=values, sequence_start=1.0
    )
    assert list(d) == ["step disturbance", "repeating sequence"]
    np.testing.assert_array_equal(d["step disturbance"], np.where(t >= 1.0, 0.2, 0.0))
    seq = d["repeating sequence"]
    assert np.all(seq[t < 1.0] == 0.0)
    np.testing.assert_array_equal(seq[t >= 1.0], signals.repeating_sequence(t, times, values)[t >= 1.0])
    assert seq.max() == pytest.approx(0.2) and seq.min() == pytest.approx(-0.2)  # the triangle's peaks


def test_disturbance_set_bad_start():
    with pytest.raises(ValueError, match=r"sequence_start must be in \[-inf, inf\], got nan"):
        signals.disturbance_set(
            [0.0, 1.0], step_amplitude=0.2, step_time=1.0, sequence_times=[0, 1], sequence_values=[0, 1],
            sequence_start=np.nan,
        )
