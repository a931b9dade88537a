"""The torch-free NARX kernel (flexarm.narx_kernel): compiled loops against the numpy ones."""

import math
import re
import subprocess
import sys

import numpy as np
import pytest
import torch

from flexarm import narx_kernel as K
from flexarm.errors import DivergenceError
from flexarm.narx import NARXModel, regressors


def _weights(seed, neurons=5, delays=3, scale=0.4):
    """A seeded nonlinear network whose free run and PID loop stay bounded."""
    rng = np.random.default_rng(seed)
    return K.NARXWeights(
        W1=scale * rng.standard_normal((neurons, 2 * delays)),
        b1=0.3 * rng.standard_normal(neurons),
        W2=0.5 * rng.standard_normal(neurons),
        b2=0.05,
        delays=delays,
    )


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_compiled_free_run_agrees_with_the_numpy_loop():
    w = _weights(0)
    u = np.random.default_rng(1).uniform(-1.0, 1.0, 5000)
    y0 = [0.1, -0.2, 0.05]
    y_nb = K.free_run(w, u, y0)
    y_np = K.free_run(w, u, y0, compiled=False)
    assert np.std(y_np) > 1e-2  # the network is not idle
    assert _rel(y_nb, y_np) <= 1e-12
    np.testing.assert_array_equal(y_nb[:3], y0)


@pytest.mark.parametrize("u_limits", [None, (-0.3, 0.3)])
def test_compiled_closed_loop_agrees_with_the_numpy_loop(u_limits):
    w = _weights(2)
    n = 4000
    t = np.arange(n) * 1e-3
    r = np.where(t > 0.2, 0.5, 0.0)
    d_out = 0.1 * np.sin(40.0 * t)
    d_in = np.where(t > 2.0, 0.2, 0.0)
    pid = dict(kp=0.6, ki=8.0, kd=0.002, dt=1e-3, tf=4e-3, u_limits=u_limits)
    y_nb, u_nb = K.closed_loop(w, r, d_out, d_in, **pid)
    y_np, u_np = K.closed_loop(w, r, d_out, d_in, **pid, compiled=False)
    assert _rel(y_nb, y_np) <= 1e-12 and _rel(u_nb, u_np) <= 1e-12
    if u_limits is not None:
        assert np.max(np.abs(u_np)) == pytest.approx(0.3)  # the saturation was reached


def test_compiled_jacobian_agrees_with_numpy_and_with_finite_differences():
    w = _weights(3)
    rng = np.random.default_rng(4)
    yp, up = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
    g_np = K.jacobian(w, yp, up)
    g_nb = K.jacobian(w, yp, up, compiled=True)
    assert _rel(g_nb, g_np) <= 1e-12

    def f(phi):
        return float(K.output(w, w.W1 @ phi + w.b1))

    phi = np.r_[yp, up]
    h = 1e-6
    fd = [(f(phi + h * e) - f(phi - h * e)) / (2 * h) for e in np.eye(6)]
    np.testing.assert_allclose(g_np, fd, rtol=1e-7, atol=1e-10)


def test_one_step_equals_the_torch_forward():
    rng = np.random.default_rng(5)
    m = NARXModel(4, 3, seed=2)
    u, y = rng.uniform(-2.0, 1.0, 300), rng.uniform(0.3, 0.9, 300)
    m.configure(u, y)  # a scaling that is not the identity
    X, _ = regressors(u, y, 3)
    w = K.NARXWeights.of(m)
    with torch.no_grad():
        y_torch = m(torch.from_numpy(X)).numpy()
    y_kernel = K.output(w, X @ w.W1.T + w.b1)
    assert _rel(y_kernel, y_torch) <= 1e-12
    np.testing.assert_allclose(m.predict(u, y)[3:], y_kernel, rtol=1e-12, atol=0)


def test_compiled_loop_sums_in_the_neurons_order():
    """The compiled free run is the plain sequential sum, bit for bit, in the order the
    weights are given: a permuted network rounds as its own order says."""
    w = _weights(6, neurons=4, delays=2)
    u = np.random.default_rng(7).uniform(-1.0, 1.0, 60)
    for weights in (w, w.permuted([3, 1, 0, 2])):
        y = [0.0, 0.0]
        for t in range(2, len(u)):
            phi = [y[t - 1], y[t - 2], u[t - 1], u[t - 2]]
            acc = weights.b2
            for j in range(4):
                z = weights.b1[j]
                for i in range(4):
                    z += weights.W1[j, i] * phi[i]
                acc += weights.W2[j] * math.tanh(z)
            y.append(acc)
        np.testing.assert_array_equal(K.free_run(weights, u), y)


def test_compiled_free_run_reports_divergence_as_the_numpy_loop():
    w = K.NARXWeights(W1=[[1.0, 0.0]], b1=[0.0], W2=[50.0], b2=0.5, delays=1)
    msgs = []
    for compiled in (True, False):
        with pytest.raises(DivergenceError) as info:
            K.free_run(w, np.zeros(100), bound=10.0, compiled=compiled)
        assert info.value.sample == 2 and info.value.partial.tolist() == [0.0, 0.5]
        msgs.append(str(info.value))
    assert msgs[0] == msgs[1]
    assert "left the bound |y| <= 10 at sample 2 of 100" in msgs[0]


def test_weights_are_read_only_copies_and_permute():
    W1 = np.arange(8.0).reshape(2, 4)
    w = K.NARXWeights(W1, [0.0, 1.0], [2.0, 3.0], 0.5, 2)
    W1[0, 0] = 99.0
    assert w.W1[0, 0] == 0.0 and not w.W1.flags.writeable
    p = w.permuted([1, 0])
    np.testing.assert_array_equal(p.W1, w.W1[::-1])
    np.testing.assert_array_equal(p.b1, [1.0, 0.0])
    np.testing.assert_array_equal(p.W2, [3.0, 2.0])
    assert (p.b2, p.delays) == (0.5, 2)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: K.NARXWeights(np.zeros((2, 4)), np.zeros(2), np.zeros(2), 0.0, 0),
         "delays must be an integer >= 1, got 0"),
        (lambda: K.NARXWeights(np.zeros((2, 4)), np.zeros(2), np.zeros(3), 0.0, 2),
         "NARX weights do not fit delays=2: W1 (2, 4), b1 (2,), W2 (3,)"),
        (lambda: _weights(0).permuted([0, 1, 2, 3, 3]), "order must be a permutation of range(5)"),
        (lambda: K.NARXWeights.of("net"), "model must have delays and numpy_weights()"),
        (lambda: K.free_run(_weights(0), np.zeros(9), y0=[0.0]), "y0 must hold delays = 3 samples"),
        (lambda: K.free_run(_weights(0), np.zeros(9), bound=0.0), "bound must be in (0.0, inf]"),
        (lambda: K.jacobian(_weights(0), [0.0], [0.0, 0.0, 0.0]), "y_past must hold delays = 3"),
        (lambda: K.closed_loop(_weights(0), np.zeros(5), np.zeros(4), kp=1.0, dt=0.1),
         "reference and d_out and d_in must have the same length: reference has 5, d_out has 4"),
        (lambda: K.regressors(np.zeros(5), np.zeros(5), 5),
         "delays must be an integer in [1, 4] for a record of 5 samples"),
    ],
)
def test_bad_input_raises_value_error(call, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        call()


def test_the_kernel_does_not_import_torch():
    code = ("import sys, numpy as np; import flexarm.narx_kernel as K; "
            "w = K.NARXWeights([[0.1, 0.2]], [0.0], [1.0], 0.0, 1); K.free_run(w, np.ones(5)); "
            "assert 'torch' not in sys.modules, 'torch imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("u_limits", [None, (-0.3, 0.3)])
def test_compiled_closed_loop_is_discrete_pid_step_bit_for_bit(u_limits):
    """The loop's PID is DiscretePID.step, operation for operation (saturation included)."""
    from flexarm.pid import DiscretePID

    w = _weights(8, neurons=3, delays=2)
    n = 300
    r = np.where(np.arange(n) > 20, 0.5, 0.0)
    d_out = 0.05 * np.sin(0.3 * np.arange(n))
    d_in = np.where(np.arange(n) > 150, 0.2, 0.0)
    c = DiscretePID(0.6, 8.0, 0.002, dt=1e-3, tf=4e-3, u_limits=u_limits)
    ys, vs, y_ref, u_ref = [0.0, 0.0], [0.0, 0.0], [], []
    for k in range(n):
        phi = [ys[-1], ys[-2], vs[-1], vs[-2]]
        acc = w.b2
        for j in range(3):
            z = w.b1[j]
            for i in range(4):
                z += w.W1[j, i] * phi[i]
            acc += w.W2[j] * math.tanh(z)
        uk = c.step(r[k] - (acc + d_out[k]))
        ys.append(acc)
        vs.append(uk + d_in[k])
        y_ref.append(acc + d_out[k])
        u_ref.append(uk)
    y, u = K.closed_loop(w, r, d_out, d_in, kp=c.kp, ki=c.ki, kd=c.kd, dt=c.dt, tf=c.tf,
                         u_limits=u_limits)
    np.testing.assert_array_equal(y, y_ref)
    np.testing.assert_array_equal(u, u_ref)
    if u_limits is not None:
        assert np.max(np.abs(u)) == 0.3
