"""NARX network and Levenberg-Marquardt training (flexarm.narx)."""

import json
import math
import pickle
import re

import numpy as np
import pytest
import torch

import flexarm as fa
from flexarm.narx import DivergenceError, LMOptions, NARXModel, regressors, train_lm


def _random_input(n, seed=0):
    return np.random.default_rng(seed).uniform(-1.0, 1.0, n)


@pytest.fixture(scope="module")
def teacher_data():
    """A record generated exactly by a known network (identity mapminmax settings)."""
    u = _random_input(1500)
    teacher = NARXModel(3, 2, seed=5)
    teacher.configure(u, np.array([-1.0, 1.0]))
    y = teacher.simulate(u)
    return teacher, u, y


@pytest.fixture(scope="module")
def small_trained():
    u = _random_input(800, seed=3)
    y = np.convolve(u, [0.0, 0.6, 0.25], mode="full")[: len(u)] + 0.2 * np.tanh(2 * np.roll(u, 1))
    m = NARXModel(4, 3, seed=2)
    train_lm(m, u, y, epochs=15)
    return m, u, y


# --- structure -------------------------------------------------------------------------------


def test_regressor_order_is_narxnet():
    u = np.arange(10.0)
    y = 100 + np.arange(10.0)
    X, T = regressors(u, y, 3)
    assert X.shape == (7, 6)
    # row for t = 3: y(2), y(1), y(0), u(2), u(1), u(0)
    np.testing.assert_array_equal(X[0], [102, 101, 100, 2, 1, 0])
    np.testing.assert_array_equal(T, y[3:])


def test_parameter_count_and_numpy_weights_shapes():
    m = NARXModel(8, 6, seed=0)
    assert m.n_parameters == 8 * 12 + 8 + 8 + 1 == m.get_flat().numel()
    w = m.numpy_weights()
    assert set(w) == {"W1", "b1", "W2", "b2"}
    assert w["W1"].shape == (8, 12) and w["b1"].shape == (8,) and w["W2"].shape == (8,)
    assert isinstance(w["b2"], float)
    assert m.W1.dtype == torch.float64


def test_nguyen_widrow_initialisation():
    m = NARXModel(8, 6, seed=0)
    mag = 0.7 * 8 ** (1 / 12)
    np.testing.assert_allclose(torch.linalg.norm(m.W1.detach(), dim=1).numpy(), 2 * mag, rtol=1e-12)
    np.testing.assert_allclose(np.abs(m.b1.detach().numpy()), 2 * mag * np.abs(np.linspace(-1, 1, 8)))
    assert np.all(np.abs(m.W2.detach().numpy()) <= 1)


def test_analytic_jacobian_equals_autograd():
    rng = np.random.default_rng(4)
    m = NARXModel(3, 2, seed=1)
    u, y = rng.uniform(-2, 1, 50), rng.uniform(0.3, 0.9, 50)
    m.configure(u, y)
    X, _ = regressors(u, y, 2)
    theta0 = m.get_flat().clone()

    def f(theta):  # the documented layout [W1.ravel(), b1, W2, b2]
        params = {"W1": theta[:12].reshape(3, 4), "b1": theta[12:15], "W2": theta[15:18],
                  "b2": theta[18]}
        return torch.func.functional_call(m, params, (torch.from_numpy(X),))

    J_auto = torch.autograd.functional.jacobian(f, theta0).numpy()
    np.testing.assert_allclose(m.jacobian(X), J_auto, rtol=1e-12, atol=1e-14)


def test_predict_equals_numpy_forward(small_trained):
    m, u, y = small_trained
    w = m.numpy_weights()
    d = m.delays
    X, _ = regressors(np.r_[np.zeros(d), u], np.r_[np.zeros(d), y], d)
    y_np = np.tanh(X @ w["W1"].T + w["b1"]) @ w["W2"] + w["b2"]
    np.testing.assert_allclose(m.predict(u, y), y_np, rtol=0, atol=1e-13)


def test_simulate_and_predict_reproduce_the_generating_network(teacher_data):
    teacher, u, y = teacher_data
    # the first d samples of the free run are its initial conditions y0
    np.testing.assert_allclose(teacher.predict(u, y)[2:], y[2:], atol=1e-13)
    np.testing.assert_allclose(teacher.simulate(u, y[:2]), y, atol=1e-13)


# --- Levenberg-Marquardt ---------------------------------------------------------------------


def test_lm_recovers_a_network_from_its_own_data(teacher_data):
    _, u, y = teacher_data
    student = NARXModel(3, 2, seed=3)
    hist = train_lm(student, u, y, val_fraction=0.0, min_grad=0.0, epochs=300)
    assert hist.best_perf < 1e-20
    np.testing.assert_allclose(student.simulate(u, y[:2]), y, atol=1e-9)


def test_lm_training_mse_never_rises(small_trained):
    hist = small_trained[0].history
    assert np.all(np.diff(hist.perf) <= 0)
    assert hist.perf[-1] < hist.perf[0] * 1e-2


def test_mu_schedule_is_trainlm(small_trained):
    hist = small_trained[0].history
    assert hist.mu[0] == 1e-3
    # each epoch: some failed steps (x10 each), then one success (x0.1)
    k = np.log10(hist.mu[1:] / hist.mu[:-1])
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    assert np.all(np.round(k) >= -1)


def test_mu_max_stops_training_at_a_minimum(teacher_data):
    teacher, u, y = teacher_data
    m = NARXModel(3, 2, seed=5)
    m.load_state_dict(teacher.state_dict())  # configured: train_lm keeps its settings
    hist = train_lm(m, u, y, val_fraction=0.0, min_grad=0.0)
    assert hist.stop == "maximum mu reached"
    assert hist.mu[-1] > 1e10 and hist.epochs <= 5
    assert hist.best_perf < 1e-30


def test_min_grad_and_epochs_stop():
    u = _random_input(300, seed=1)
    y = 0.5 * np.roll(u, 1)
    hist = train_lm(NARXModel(2, 1, seed=0), u, y, epochs=3, val_fraction=0.0)
    assert hist.stop == "maximum epoch reached" and hist.epochs == 3
    hist = train_lm(NARXModel(2, 1, seed=0), u, y, min_grad=1.0)
    assert hist.stop == "minimum gradient reached" and hist.epochs == 0


def test_early_stopping_restores_the_best_validation_weights():
    rng = np.random.default_rng(0)
    u = rng.uniform(-1, 1, 400)
    y = np.convolve(u, [0, 0.5, 0.3], mode="full")[:400] + 0.1 * rng.standard_normal(400)
    m = NARXModel(10, 4, seed=0)
    hist = train_lm(m, u, y, val_fraction=0.3)
    assert hist.stop == "validation stop"
    assert hist.val_fail[-1] == 6 and hist.best_epoch == hist.epochs - 6
    assert hist.vperf[hist.best_epoch] == hist.vperf.min()
    # the model holds the best-validation weights, not the last ones
    X, T = regressors(u, y, 4)
    e = T[-hist.n_val :] - m(torch.from_numpy(X[-hist.n_val :])).detach().numpy()
    assert math.isclose(float(np.mean(e**2)), hist.best_vperf, rel_tol=1e-10)
    assert hist.n_val == round(0.3 * 396) and hist.n_train == 396 - hist.n_val


def test_training_is_deterministic():
    u = _random_input(500, seed=2)
    y = np.tanh(np.convolve(u, [0, 0.7, 0.2], mode="full")[:500])
    a, b, c = NARXModel(4, 2, seed=7), NARXModel(4, 2, seed=7), NARXModel(4, 2, seed=8)
    for m in (a, b, c):
        train_lm(m, u, y, epochs=20)
    assert torch.equal(a.get_flat(), b.get_flat())
    assert not torch.equal(a.get_flat(), c.get_flat())


# --- free run ------------------------------------------------------------------------------


def test_simulate_reports_divergence():
    m = NARXModel(1, 1, seed=0)
    with torch.no_grad():
        m.W1.copy_(torch.tensor([[1.0, 0.0]]))
        m.b1.zero_()
        m.W2.fill_(50.0)
        m.b2.fill_(0.5)
    # y(1) = 0.5, y(2) = 50 tanh(0.5) + 0.5 = 23.6 > 10 = the default bound
    with pytest.raises(DivergenceError, match=r"left the bound \|y\| <= 10 at sample 2 of 100") as exc:
        m.simulate(np.zeros(100))
    assert exc.value.sample == 2 and exc.value.partial.tolist() == [0.0, 0.5]
    assert isinstance(exc.value, OverflowError)
    back = pickle.loads(pickle.dumps(exc.value))  # crosses a joblib worker boundary intact
    assert (back.sample, str(back)) == (2, str(exc.value))
    assert np.all(np.isfinite(m.simulate(np.zeros(100), bound=100.0)))


def test_free_run_is_the_torch_forward_fed_back(small_trained):
    """The free run equals a recurrence built from the torch forward alone: each output is
    the network of the regressor row made of the previous outputs."""
    m, u, y = small_trained
    d = m.delays
    n = 400
    ys = list(y[:d])
    with torch.no_grad():
        for t in range(d, n):
            row = [ys[t - i] for i in range(1, d + 1)] + [u[t - i] for i in range(1, d + 1)]
            ys.append(float(m(torch.tensor([row], dtype=torch.float64))[0]))
    np.testing.assert_allclose(m.simulate(u[:n], y[:d]), ys, rtol=1e-12, atol=1e-14)
    assert np.std(ys) > 0.1  # a trained network that moves, not a constant


def test_permute_neurons_is_the_same_function(small_trained):
    m, u, y = small_trained
    order = [2, 0, 3, 1]
    r = m.permute_neurons(order)
    assert (r.neurons, r.delays, r.seed) == (m.neurons, m.delays, m.seed)
    np.testing.assert_array_equal(r.W1.detach().numpy(), m.W1.detach().numpy()[order])
    np.testing.assert_array_equal(r.u_range.numpy(), m.u_range.numpy())
    np.testing.assert_allclose(r.predict(u, y), m.predict(u, y), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r.simulate(u, y[:3]), m.simulate(u, y[:3]), rtol=1e-12, atol=1e-14)
    back = r.permute_neurons(np.argsort(order))
    for k, v in m.state_dict().items():
        assert torch.equal(v, back.state_dict()[k]), k
    assert torch.equal(m.W1, m.permute_neurons(order).permute_neurons(np.argsort(order)).W1)
    with pytest.raises(ValueError, match=re.escape("order must be a permutation of range(4)")):
        m.permute_neurons([0, 1, 2, 2])


def test_save_load_round_trip_is_bit_exact(tmp_path, small_trained):
    m, u, y = small_trained
    path = m.save(tmp_path / "net.pt")
    raw = torch.load(path, weights_only=True)
    assert set(raw) == {"header", "state_dict", "history"}
    back = NARXModel.load(path)
    assert (back.neurons, back.delays, back.seed) == (m.neurons, m.delays, m.seed)
    for k, v in m.state_dict().items():
        assert torch.equal(v, back.state_dict()[k]), k
    np.testing.assert_array_equal(back.predict(u, y), m.predict(u, y))
    np.testing.assert_array_equal(back.history.perf, m.history.perf)
    assert back.history.stop == m.history.stop


def test_trained_model_is_cached(tmp_path, monkeypatch):
    monkeypatch.setattr(fa.paths, "CACHE", tmp_path)
    rec = fa.datasets.paper_record(n_samples=8000)
    a = fa.narx.trained_model(2, 2, seed=1, record=rec, epochs=5, val_fraction=0.0, progress=False)
    files = list(tmp_path.glob("narx_2x2_seed1_*.npz"))
    assert len(files) == 1

    def boom(*args, **kwargs):
        raise AssertionError("retrained although cached")

    monkeypatch.setattr(fa.narx._grid, "train_lm", boom)
    b = fa.narx.trained_model(2, 2, seed=1, record=rec, epochs=5, val_fraction=0.0, progress=False)
    assert torch.equal(a.get_flat(), b.get_flat())
    assert b.history.epochs == 5
    with pytest.raises(AssertionError, match="retrained"):
        fa.narx.trained_model(2, 2, seed=1, record=rec, epochs=6, progress=False)  # other key


# --- a network file that cannot lie: damaged or forged files are refused, naming why ------


def _corrupt(path, how):
    """Rewrite a saved network file the way a damaged or forged cache file would look."""
    if how == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
        return
    if how == "list":
        torch.save([1, 2, 3], path)
        return
    raw = torch.load(path, weights_only=True)
    state = raw["state_dict"]
    if how == "bit_flip":  # one bit of one weight (the lowest of W1[0, 0]'s mantissa)
        w = state["W1"].numpy().copy()
        w.view(np.int64)[0, 0] ^= 1
        state["W1"] = torch.from_numpy(w)
    elif how == "nan":
        state["W2"] = torch.full_like(state["W2"], math.nan)
    elif how == "zeros":
        for k in ("W1", "b1", "W2", "b2"):
            state[k] = torch.zeros_like(state[k])
    elif how == "header_list":
        raw["header"] = "[1, 2]"
    elif how == "header_text":
        raw["header"] = "not json"
    torch.save(raw, path)


CORRUPTIONS = {
    "bit_flip": "sha256 differs",
    "nan": "sha256 differs",
    "zeros": "sha256 differs",
    "header_list": "header is not a JSON object",
    "header_text": "header is not JSON",
    "list": "expected a dict with a JSON header, got list",
    "truncated": "torch cannot read it",
}


@pytest.mark.parametrize("how", CORRUPTIONS)
def test_load_refuses_a_damaged_file_naming_it_and_why(tmp_path, small_trained, how):
    m, _, _ = small_trained
    path = m.save(tmp_path / "net.pt")
    NARXModel.load(path)  # intact: loads
    _corrupt(path, how)
    with pytest.raises(ValueError, match=re.escape(f"{path} is not a valid flexarm NARX file")) as info:
        NARXModel.load(path)
    assert CORRUPTIONS[how] in str(info.value)


def test_load_refuses_nan_or_zero_weights_even_with_a_matching_hash(tmp_path, small_trained):
    m, _, _ = small_trained
    for fill, why in ((math.nan, "not all finite"), (0.0, "every weight is zero")):
        path = tmp_path / f"net_{fill}.pt"
        m.save(path)
        raw = torch.load(path, weights_only=True)
        for k in ("W1", "b1", "W2", "b2") if fill == 0.0 else ("b1",):
            raw["state_dict"][k] = torch.full_like(raw["state_dict"][k], fill)
        header = json.loads(raw["header"])
        header["weights_sha256"] = fa.narx.weights_sha256(raw["state_dict"])  # a forged hash
        raw["header"] = json.dumps(header)
        torch.save(raw, path)
        with pytest.raises(ValueError, match=why):
            NARXModel.load(path)


def test_load_refuses_weights_of_another_architecture_than_the_header(tmp_path, small_trained):
    m, _, _ = small_trained
    small = NARXModel(2, 2, seed=0)
    path = small.save(tmp_path / "net.pt")
    raw = torch.load(path, weights_only=True)
    header = json.loads(raw["header"])
    header["neurons"], header["delays"] = m.neurons, m.delays  # 2 x 2 weights, header of m
    raw["header"] = json.dumps(header)
    torch.save(raw, path)
    with pytest.raises(ValueError, match=f"not those of a {m.neurons} x {m.delays} network"):
        NARXModel.load(path)
    with pytest.raises(ValueError, match=r"header field 'neurons' is 2, expected 8"):
        NARXModel.load(small.save(tmp_path / "small.pt"), expect={"neurons": 8})


@pytest.mark.parametrize("how", ["truncated", "bit_flip", "other_net", "other_record"])
def test_trained_model_retrains_over_a_damaged_or_wrong_cache_file(tmp_path, monkeypatch, how):
    monkeypatch.setattr(fa.paths, "CACHE", tmp_path)
    rec = fa.datasets.paper_record(n_samples=8000)
    kw = dict(seed=1, record=rec, epochs=5, val_fraction=0.0, progress=False)
    a = fa.narx.trained_model(2, 3, **kw)
    (path,) = tmp_path.glob("narx_2x3_seed1_*.npz")
    if how == "other_net":  # a valid 2 x 2 network stored under the 2 x 3 name
        fa.narx.trained_model(2, 2, **kw)
        (other,) = tmp_path.glob("narx_2x2_seed1_*.npz")
        other.replace(path)
    elif how == "other_record":  # a valid 2 x 3 network trained on another record, same name
        rec2 = fa.datasets.paper_record(n_samples=6000)
        fa.narx.trained_model(2, 3, seed=1, record=rec2, epochs=5, val_fraction=0.0, progress=False)
        (other,) = (p for p in tmp_path.glob("narx_2x3_seed1_*.npz") if p != path)
        other.replace(path)
    elif how == "truncated":
        path.write_bytes(path.read_bytes()[:-100])
    else:  # one bit of the first weight's stored bytes (np.savez stores them uncompressed)
        w = a.state_dict()["W1"].numpy().tobytes()
        data = bytearray(path.read_bytes())
        data[data.find(w)] ^= 1
        path.write_bytes(bytes(data))
    calls = []
    real = fa.narx.train_lm

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(fa.narx._grid, "train_lm", counting)
    with pytest.warns(fa.cache.CacheWarning, match=re.escape(str(path))):
        b = fa.narx.trained_model(2, 3, **kw)
    assert calls == [1]  # retrained
    assert torch.equal(a.get_flat(), b.get_flat())
    fa.narx.trained_model(2, 3, **kw)
    assert calls == [1]  # the file is whole again: now read from the cache


# --- progress bars, and the torch settings of the committed training ----------------------


def test_training_shows_a_bar_over_the_epochs_when_asked_and_is_the_same_with_it(capsys, progress_bar):
    u = np.sin(np.linspace(0.0, 20.0, 400))
    y = np.r_[0.0, 0.5 * u[:-1]]
    quiet, shown = NARXModel(2, 1, seed=0), NARXModel(2, 1, seed=0)
    train_lm(quiet, u, y, epochs=7)
    assert capsys.readouterr().err == ""  # off by default: a training is often one of many
    h = train_lm(shown, u, y, epochs=7, progress=True)
    assert h.epochs == 7
    progress_bar(capsys.readouterr().err, "LM training", 7, 7)
    assert torch.equal(quiet.get_flat(), shown.get_flat())
    # a training its stopping rules end early stops short of the epoch cap
    h = train_lm(NARXModel(2, 1, seed=0), u, y, epochs=50, min_grad=1.0, progress=True)
    assert h.epochs == 0 and h.stop == "minimum gradient reached"
    progress_bar(capsys.readouterr().err, "LM training", 0, 50)
    h = train_lm(shown, u, y, epochs=4, mode="parallel", progress=True)
    progress_bar(capsys.readouterr().err, "LM training (parallel)", h.epochs, 4)
    with pytest.raises(TypeError, match="progress must be True or False, got 'yes'"):
        train_lm(shown, u, y, epochs=1, progress="yes")


def test_trained_model_shows_a_bar_only_while_it_trains(tmp_path, monkeypatch, capsys, progress_bar):
    monkeypatch.setattr(fa.paths, "CACHE", tmp_path)
    rec = fa.datasets.paper_record(n_samples=8000)
    kw = dict(seed=1, record=rec, epochs=5, val_fraction=0.0)
    fa.narx.trained_model(2, 2, **kw)
    progress_bar(capsys.readouterr().err, "LM training", 5, 5)  # on by default
    fa.narx.trained_model(2, 2, **kw)
    assert capsys.readouterr().err == ""  # read from the cache
    fa.narx.trained_model(2, 2, cache=False, progress=False, **kw)
    assert capsys.readouterr().err == ""


def test_trained_model_trains_in_one_thread_deterministically_whatever_the_caller_set(monkeypatch):
    rec = fa.datasets.paper_record(n_samples=8000)
    seen = []
    real = fa.narx.train_lm

    def spy(*args, **kwargs):  # torch's settings while the network trains
        seen.append((torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()))
        return real(*args, **kwargs)

    monkeypatch.setattr(fa.narx._grid, "train_lm", spy)
    before = (torch.get_num_threads(), torch.are_deterministic_algorithms_enabled(),
              torch.is_deterministic_algorithms_warn_only_enabled())
    weights = {}
    try:
        for threads, flags in ((2, (False, False)), (1, (True, True))):
            torch.set_num_threads(threads)
            torch.use_deterministic_algorithms(flags[0], warn_only=flags[1])
            net = fa.narx.trained_model(8, 6, record=rec, epochs=20, cache=False, progress=False)
            weights[threads] = fa.narx.weights_sha256(net.state_dict())
            # the caller's settings are restored
            assert torch.get_num_threads() == threads
            assert (torch.are_deterministic_algorithms_enabled(),
                    torch.is_deterministic_algorithms_warn_only_enabled()) == flags
    finally:
        torch.set_num_threads(before[0])
        torch.use_deterministic_algorithms(before[1], warn_only=before[2])
    assert seen == [(1, True), (1, True)]
    assert weights[2] == weights[1]  # bit for bit


def test_deterministic_torch_restores_the_callers_settings_on_an_error_and_when_nested():
    before = torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()
    try:
        torch.set_num_threads(2)
        torch.use_deterministic_algorithms(False)
        with pytest.raises(RuntimeError, match="inside"), fa.narx.deterministic_torch(1):
            assert (torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()) == (1, True)
            raise RuntimeError("inside")
        assert (torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()) == (2, False)
        with fa.narx.deterministic_torch(1):
            with fa.narx.deterministic_torch(None):  # None: the thread count as it is
                assert torch.get_num_threads() == 1
            assert torch.are_deterministic_algorithms_enabled()  # the outer block's, still
        assert (torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()) == (2, False)
        with pytest.raises(ValueError, match="threads must be"), fa.narx.deterministic_torch(0):
            pass
    finally:
        torch.set_num_threads(before[0])
        torch.use_deterministic_algorithms(before[1])


# --- grid search ---------------------------------------------------------------------------


def test_grid_search_is_the_same_in_workers_and_in_process():
    rec = fa.datasets.paper_record(n_samples=8000)
    kw = dict(neurons=(1, 2), delays=(1, 3), restarts=2, epochs=8, progress=False)
    g1 = fa.narx.grid_search(rec.u, rec.y, n_jobs=1, **kw)
    g2 = fa.narx.grid_search(rec.u, rec.y, n_jobs=2, **kw)
    assert g1.table.shape == (2, 2) and len(g1.runs) == 8
    np.testing.assert_array_equal(g1.table.to_numpy(), g2.table.to_numpy())
    assert set(g1.seeds.to_numpy().ravel()) <= {0, 1}
    assert g1.best["mse"] == g1.runs["mse"].min()
    # each entry is the best of its restarts
    for (n, d), grp in g1.runs.groupby(["neurons", "delays"]):
        assert g1.table.loc[n, d] == grp["mse"].min()


def test_grid_search_in_process_leaves_torch_threads_alone():
    rec = fa.datasets.paper_record(n_samples=8000)
    before = torch.get_num_threads()
    torch.set_num_threads(3)
    try:
        fa.narx.grid_search(rec.u, rec.y, neurons=(2,), delays=(2,), restarts=1, epochs=2,
                            n_jobs=1, progress=False)
        assert torch.get_num_threads() == 3
    finally:
        torch.set_num_threads(before)


def test_grid_search_on_a_dask_cluster_equals_the_in_process_run():
    distributed = pytest.importorskip("distributed")
    rec = fa.datasets.paper_record(n_samples=8000)
    kw = dict(neurons=(1, 2), delays=(1, 2), restarts=1, epochs=5, progress=False,
              free_run=(rec.u, rec.y))
    local = fa.narx.grid_search(rec.u, rec.y, n_jobs=1, **kw)
    # threads, two workers; no dashboard (it would warn when its port is taken)
    with distributed.LocalCluster(processes=False, n_workers=2, threads_per_worker=1,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        with distributed.get_task_stream(client) as stream:
            on_dask = fa.narx.grid_search(rec.u, rec.y, backend="dask", **kw)
        assert len(client.scheduler_info()["workers"]) == 2
        assert len(stream.data) >= 1  # the runs went through the cluster
    np.testing.assert_array_equal(on_dask.table.to_numpy(), local.table.to_numpy())
    cols = ["neurons", "delays", "seed", "mse", "perf", "vperf", "epochs", "mse_free_run"]
    np.testing.assert_array_equal(on_dask.runs[cols].to_numpy(), local.runs[cols].to_numpy())


# --- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: NARXModel(0, 2), "neurons must be an integer in [1, inf], got 0"),
        (lambda: NARXModel(2, 0), "delays must be an integer in [1, inf], got 0"),
        (lambda: NARXModel(2, 2.5), "delays must be an integer, got 2.5"),
        (lambda: regressors(np.zeros(5), np.zeros(4), 2),
         "u and y must have the same length: u has 5, y has 4"),
        (lambda: regressors(np.zeros(5), np.r_[0, 0, np.nan, 0, 0], 2),
         "y must be finite, got nan at index 2 (1 non-finite samples)"),
        (lambda: regressors(np.zeros(5), np.zeros(5), 5),
         "delays must be an integer in [1, 4] for a record of 5 samples"),
        (lambda: train_lm(NARXModel(2, 2), np.zeros(50), np.zeros(50), epoch=3),
         "unknown LM option(s) ['epoch']"),
        (lambda: train_lm(NARXModel(2, 2), np.zeros(50), np.zeros(50), mu_inc=0.5),
         "mu_inc must be in (1.0, inf], got 0.5"),
        (lambda: train_lm(NARXModel(2, 2), np.zeros(50), np.zeros(50), val_fraction=1.0),
         "val_fraction must be in [0.0, 1.0), got 1.0"),
        (lambda: NARXModel(2, 3).simulate(np.zeros(10), y0=[0.0, 0.0]),
         "y0 must hold delays = 3 samples, got 2"),
        (lambda: NARXModel(2, 3).simulate(np.zeros(10), bound=-1.0),
         "bound must be in (0.0, inf], got -1.0"),
        (lambda: train_lm("net", np.zeros(50), np.zeros(50)), "model must be a NARXModel, got str"),
        (lambda: fa.narx.grid_search(np.zeros(50), np.zeros(50), n_jobs=0),
         "n_jobs must be an integer >= 1 or -1, got 0"),
        (lambda: fa.narx.grid_search(np.zeros(50), np.zeros(50), backend=2),
         "backend must be a joblib backend name or None, got 2"),
    ],
)
def test_bad_input_raises_value_error(call, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        call()


def test_default_options_are_trainlm():
    o = LMOptions()
    assert (o.epochs, o.goal, o.min_grad, o.max_fail) == (1000, 0.0, 1e-7, 6)
    assert (o.mu, o.mu_dec, o.mu_inc, o.mu_max) == (1e-3, 0.1, 10.0, 1e10)


def test_poles_of_a_linear_network_are_the_ar_roots():
    # a network that is linear in its operating range: y(t) = 1.5 y(t-1) - 0.7 y(t-2) (+ u)
    m = NARXModel(1, 2, seed=0)
    eps = 1e-4
    with torch.no_grad():
        m.W1.copy_(torch.tensor([[1.5 * eps, -0.7 * eps, eps, 0.0]]))
        m.b1.zero_()
        m.W2.fill_(1 / eps)
        m.b2.zero_()
    p = m.poles([0.0, 0.0], [0.0, 0.0])
    np.testing.assert_allclose(np.sort_complex(p), np.sort_complex(np.roots([1, -1.5, 0.7])), rtol=1e-7)



def test_rescaled_network_is_the_same_function_in_other_units():
    rng = np.random.default_rng(3)
    u = rng.uniform(-1.0, 1.0, 300)
    y = np.convolve(u, [0.0, 0.5, 0.2], mode="full")[:300]
    m = NARXModel(3, 2, seed=1, dt=1e-3)
    train_lm(m, u, y, epochs=5, val_fraction=0.0)
    r = m.rescaled(0.25, 4e-3)
    # the ranges, and nothing else, scale: the weights are bit for bit those of m
    assert torch.equal(r.get_flat(), m.get_flat()) and r.dt == m.dt and r.history is None
    np.testing.assert_array_equal(r.u_range.numpy(), 0.25 * m.u_range.numpy())
    np.testing.assert_array_equal(r.y_range.numpy(), 4e-3 * m.y_range.numpy())
    np.testing.assert_allclose(r.simulate(0.25 * u), 4e-3 * m.simulate(u), rtol=1e-11, atol=1e-16)
    np.testing.assert_allclose(r.predict(0.25 * u, 4e-3 * y), 4e-3 * m.predict(u, y), rtol=1e-11, atol=1e-16)
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="^u_scale must be"):
            m.rescaled(bad, 1.0)
        with pytest.raises(ValueError, match="^y_scale must be"):
            m.rescaled(1.0, bad)


def test_set_ranges_is_configure_from_the_ranges():
    u, y = np.linspace(-0.3, 0.7, 40), np.linspace(2.0, 5.0, 40)
    a, b = NARXModel(2, 2, seed=0), NARXModel(2, 2, seed=0)
    a.configure(u, y)
    b.set_ranges((-0.3, 0.7), (2.0, 5.0))
    assert bool(b.configured)
    np.testing.assert_array_equal(a.predict(u, y), b.predict(u, y))
    with pytest.raises(ValueError, match=r"^u_range must be two finite floats with min < max"):
        b.set_ranges((1.0, 1.0), (0.0, 1.0))
    with pytest.raises(ValueError, match=r"^y_range must be two floats"):
        b.set_ranges((0.0, 1.0), (0.0, 1.0, 2.0))
