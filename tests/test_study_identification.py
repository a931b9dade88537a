"""Notebook 09's study: models that simulate the FD arm, a cache that gives the same study back,
and an exported entry that reproduces its model's free run."""

import control
import numpy as np
import pytest

from flexarm import files, ident
from flexarm.studies import identification as ident_study
from flexarm.validation import fit_percent

SMALL = ident_study.StudySettings(
    estimation=("prbs", 6.0, 0), validation=(("chirp", 3.0, 1), ("bang_bang", 3.0, 2)),
    orders=(8, 12), arx_orders=(2, 4), oe_max_nfev=5, narx_epochs=3, narx_parallel_epochs=4,
)


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cache")
    cold = ident_study.payload_study(0.05, SMALL, cache_folder=folder, progress=False)
    warm = ident_study.payload_study(0.05, SMALL, cache_folder=folder, progress=False)
    return cold, warm, folder


def test_the_study_shows_a_bar_over_its_steps_while_it_computes_only(tmp_path, capsys, progress_bar):
    tiny = ident_study.StudySettings(
        estimation=("prbs", 2.0, 0), validation=(("chirp", 1.0, 1),), orders=(8,),
        arx_orders=(2,), oe_max_nfev=2, narx_epochs=2, narx_parallel_epochs=2)
    ident_study.payload_study(0.02, tiny, cache_folder=tmp_path)
    progress_bar(capsys.readouterr().err, "identification at 20 g", 5, 5)  # by default
    ident_study.payload_study(0.02, tiny, cache_folder=tmp_path)
    assert capsys.readouterr().err == ""  # read from the cache: nothing to show
    with pytest.raises(TypeError, match="progress must be True or False, got 1"):
        ident_study.payload_study(0.02, tiny, cache_folder=tmp_path, progress=1)


def test_the_state_space_models_simulate_the_arm_and_find_its_resonances(studies):
    st, _, _ = studies
    assert set(st.models) == set(ident_study.MODELS)
    for name in ("n4sid", "oe"):
        for vname in ("chirp", "bang_bang"):
            assert st.fit[name][vname] > 95.0, (name, vname, st.fit[name][vname])
        np.testing.assert_allclose(st.resonances[name], st.fd_resonances, rtol=0.01)
    # the one-step verdict flatters ARX: high one step ahead, far lower in free run
    assert st.one_step_fit["arx"]["chirp"] > st.fit["arx"]["chirp"] + 20
    assert st.orders["n4sid"] in SMALL.orders and st.orders["arx"] in SMALL.arx_orders
    assert list(st.n4sid_selection.index) == list(SMALL.orders)


def test_the_noise_free_fit_scores_the_same_run_against_the_clean_output(studies):
    """The same run as ``fit`` (estimated start for the linear models, from rest for the
    networks), against ``y_clean``: higher than against the measured output for the good
    models, whose error the 40 dB noise dominates."""
    st, warm, _ = studies
    for vname, rec in st.validation.items():
        for name in ("n4sid", "oe"):
            y_sim = ident.compare(st.models[name], rec.u, rec.y).y_sim  # independent of the study
            assert st.fit_noise_free[name][vname] == pytest.approx(fit_percent(rec.y_clean, y_sim), abs=1e-9)
            assert st.fit_noise_free[name][vname] > st.fit[name][vname], (name, vname)
        net = st.models["narx"]
        assert st.fit_noise_free["narx"][vname] == pytest.approx(
            fit_percent(rec.y_clean, net.simulate(rec.u)), abs=1e-9)
    assert warm.fit_noise_free == st.fit_noise_free  # the cached study gives the same


def test_the_narx_network_works_in_si_units(studies):
    st, _, _ = studies
    net, rec = st.models["narx"], st.validation["chirp"]
    # trained on the record normalised to [-1, 1], it predicts the deflection in metres
    assert net.y_range.abs().max().item() < 0.1  # metres, not the normalised [-1, 1]
    assert st.one_step_fit["narx"]["chirp"] == fit_percent(rec.y, net.predict(rec.u, rec.y)) > 80.0


def test_parallel_mode_lowers_the_free_run_error_it_is_trained_on(studies):
    st, _, _ = studies
    sp, par = st.models["narx"], st.models["narx_parallel"]
    # trained on from the series-parallel weights, in the same SI scaling
    assert not np.array_equal(sp.get_flat(), par.get_flat())
    np.testing.assert_array_equal(sp.y_range, par.y_range)
    # LM on the free-run error: the free run on the estimation record improves (its training
    # block is 85 % of it); the held-out fits are reported, not promised
    assert st.estimation_fit["narx_parallel"] > st.estimation_fit["narx"] + 1.0
    assert set(st.fit["narx_parallel"]) == {"chirp", "bang_bang"}
    assert st.seconds["narx_parallel"] > 0 and st.orders["narx_parallel"] == SMALL.narx_delays


def test_the_parallel_network_is_deterministic(tmp_path):
    settings = ident_study.StudySettings(
        estimation=("prbs", 2.0, 0), validation=(("chirp", 1.0, 1),), orders=(8,),
        arx_orders=(2,), oe_max_nfev=2, narx_epochs=2, narx_parallel_epochs=2,
        narx_parallel_chunk=500)
    a = ident_study.payload_study(0, settings, cache_folder=tmp_path / "a", progress=False)
    b = ident_study.payload_study(0, settings, cache_folder=tmp_path / "b", progress=False)
    assert not a.cached and not b.cached
    np.testing.assert_array_equal(a.models["narx_parallel"].get_flat(),
                                  b.models["narx_parallel"].get_flat())
    assert a.fit == b.fit
    # the chunk is a setting: it keys the cache
    assert settings.key(0) != ident_study.StudySettings(
        **{**settings.__dict__, "narx_parallel_chunk": None}).key(0)


def test_the_cache_gives_the_same_study_back_without_pickle(studies):
    cold, warm, folder = studies
    assert not cold.cached and warm.cached
    assert warm.fit == cold.fit and warm.orders == cold.orders
    for name in ("n4sid", "oe"):
        np.testing.assert_array_equal(warm.models[name].A, cold.models[name].A)
    for name in ("narx", "narx_parallel"):
        np.testing.assert_array_equal(warm.models[name].get_flat(), cold.models[name].get_flat())
    (path,) = folder.glob("ident_study_*.npz")
    with np.load(path, allow_pickle=False) as f:
        assert "oe_A" in f.files
    # another setting, another key
    assert SMALL.key(0.05) != SMALL.key(0)


def test_a_0_g_study_copied_under_the_50_g_name_is_refused_and_recomputed(tmp_path):
    from flexarm.cache import CacheWarning

    tiny = ident_study.StudySettings(
        estimation=("prbs", 2.0, 0), validation=(("chirp", 1.0, 1),), orders=(8,),
        arx_orders=(2,), oe_max_nfev=2, narx_epochs=2, narx_parallel_epochs=2)
    heavy = ident_study.payload_study(0.05, tiny, cache_folder=tmp_path, progress=False)
    (path,) = tmp_path.glob("ident_study_*.npz")
    ident_study.payload_study(0.0, tiny, cache_folder=tmp_path, progress=False)
    (light,) = (p for p in tmp_path.glob("ident_study_*.npz") if p != path)
    path.write_bytes(light.read_bytes())
    with pytest.warns(CacheWarning, match=f"{path}.*holds another result: its inputs differ"):
        again = ident_study.payload_study(0.05, tiny, cache_folder=tmp_path, progress=False)
    assert not again.cached and again.fit == heavy.fit
    np.testing.assert_array_equal(again.models["oe"].A, heavy.models["oe"].A)


def test_an_exported_entry_reproduces_the_model_free_run(studies, tmp_path):
    st, _, _ = studies
    model = st.models["oe"]
    entry = ident.model_entry("oe", model, payload=st.payload, output=st.settings.output)
    files.save_results("entries", {"linear_models": [entry]}, folder=tmp_path)
    (back,) = files.load_results("entries", folder=tmp_path)["linear_models"]
    sys = control.ss(back["A"], back["B"], back["C"], back["D"], back["dt"])
    rec = st.validation["chirp"]
    y = control.forced_response(sys, U=rec.u).outputs
    # the file keeps 6 significant digits: the free run agrees to far better than the noise
    assert fit_percent(ident.free_run(model, rec.u), y) > 99.9
    assert back["payload"] == 0.05 and back["output"] == "tip_deflection"


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match=r"^payload must be finite and in \[0, inf\)"):
        ident_study.payload_study(-1.0, SMALL)
    with pytest.raises(ValueError, match=r"^estimation excitation must be one of"):
        ident_study.StudySettings(estimation=("noise", 1.0, 0)).validated()
    with pytest.raises(ValueError, match=r"^settings must be a StudySettings, got dict"):
        ident_study.payload_study(0.0, {})
    with pytest.raises(ValueError, match=r"^narx_parallel_chunk must be"):
        ident_study.StudySettings(narx_parallel_chunk=0).validated()
    with pytest.raises(ValueError, match=r"^narx_parallel_epochs must be"):
        ident_study.StudySettings(narx_parallel_epochs=0).validated()
