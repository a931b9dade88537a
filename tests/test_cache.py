"""flexarm.cache: a result is reused only for the same inputs and the same code, and a file
that is not exactly what was written is named, refused and recomputed."""

from __future__ import annotations

import json
import os
import re
import sys

import numpy as np
import pytest

from flexarm import cache


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A throw-away package ``cachedep``: ``top`` imports ``mid`` in a function, ``mid``
    imports ``leaf``; ``other`` is imported by nobody."""
    root = tmp_path / "src" / "cachedep"
    root.mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "top.py").write_text("def f():\n    from . import mid\n    return mid.g()\n")
    (root / "mid.py").write_text("from .leaf import VALUE\n\ndef g():\n    return VALUE\n")
    (root / "leaf.py").write_text("VALUE = 1\n")
    (root / "other.py").write_text("X = 0\n")
    monkeypatch.syspath_prepend(str(tmp_path / "src"))
    yield root
    for name in [m for m in sys.modules if m.startswith("cachedep")]:
        del sys.modules[name]


def _counting(arrays):
    calls = []

    def compute():
        calls.append(1)
        return {k: np.array(v) for k, v in arrays.items()}

    return compute, calls


def _edit(path, text):
    """Rewrite a source file so that its size or mtime changes (the parse memo's stamp)."""
    path.write_text(text)
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))


def test_the_closure_follows_imports_transitively_and_in_functions(package):
    closure = cache.source_closure(["cachedep.top"])
    assert set(closure) == {"cachedep.top", "cachedep.mid", "cachedep.leaf"}
    import hashlib

    assert closure["cachedep.leaf"] == hashlib.sha256(b"VALUE = 1\n").hexdigest()


def test_the_closure_of_the_study_holds_the_fd_solver_and_the_estimators():
    closure = cache.source_closure(["flexarm.studies.identification"])
    assert {"flexarm.fd", "flexarm.arm_loop._kernel", "flexarm.ident._estimators",
            "flexarm.narx._training"} <= set(closure)
    assert not any(m.startswith("flexarm.widgets") for m in closure)  # nothing it does not import


def test_a_result_is_computed_once_then_read(tmp_path, package):
    compute, calls = _counting({"x": [1.0, 2.0], "label": "ok"})
    a, cached_a = cache.load_or_compute("demo", {"n": 3}, compute, ["cachedep.top"], folder=tmp_path)
    b, cached_b = cache.load_or_compute("demo", {"n": 3}, compute, ["cachedep.top"], folder=tmp_path)
    assert calls == [1] and (cached_a, cached_b) == (False, True)
    assert set(b) == {"x", "label"} and str(b["label"]) == "ok"
    np.testing.assert_array_equal(a["x"], b["x"])
    cache.load_or_compute("demo", {"n": 4}, compute, ["cachedep.top"], folder=tmp_path)
    assert calls == [1, 1]  # other inputs, other key


@pytest.mark.parametrize("module", ["leaf", "mid", "top"])
def test_editing_a_dependency_anywhere_in_the_closure_recomputes(tmp_path, package, module):
    compute, calls = _counting({"x": [1.0]})
    run = lambda: cache.load_or_compute("demo", {}, compute, ["cachedep.top"], folder=tmp_path)  # noqa: E731
    run()
    _edit(package / "other.py", "X = 1  # not a dependency\n")
    run()
    assert calls == [1]
    path = package / f"{module}.py"
    _edit(path, path.read_text() + "# edited\n")
    run()
    assert calls == [1, 1]
    run()
    assert calls == [1, 1]


def test_a_changed_library_version_recomputes(tmp_path, monkeypatch):
    compute, calls = _counting({"x": [1.0]})
    cache.load_or_compute("demo", {}, compute, folder=tmp_path)
    real = cache.importlib.metadata.version
    monkeypatch.setattr(cache.importlib.metadata, "version",
                        lambda lib: "0.0" if lib == "numpy" else real(lib))
    cache.load_or_compute("demo", {}, compute, folder=tmp_path)
    assert calls == [1, 1]


def _rewrite(path, edit):
    """Rewrite a cache file's arrays and header through ``edit(arrays, header)``."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(str(arrays.pop("__header__")))
    edit(arrays, header)
    with open(path, "wb") as fh:
        np.savez(fh, __header__=np.array(json.dumps(header)), **arrays)


def _forge_sha(arrays, header):
    header["sha256"] = cache._content_sha256(header, arrays)


def _attack(how, path, tmp_path, other):
    if how == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif how == "bit_flip":  # one bit in the stored bytes of the array (a CRC or sha256 error)
        with np.load(path, allow_pickle=False) as z:
            stored = z["x"].tobytes()
        data = bytearray(path.read_bytes())
        data[data.find(stored) + len(stored) // 2] ^= 1  # savez stores the bytes uncompressed
        path.write_bytes(bytes(data))
    elif how == "other_payload":  # another sound file (the 0 g study) copied under this name
        path.write_bytes(other.read_bytes())
    elif how == "symlink":  # a link under the name, to a sound file of another result
        path.unlink()
        path.symlink_to(other)
    elif how == "planted":  # a model of 2 states, hand-written
        path.unlink()
        with open(path, "wb") as fh:
            np.savez(fh, x=np.zeros(2))
    elif how == "nan":  # NaN weights, with a sha256 recomputed to match
        _rewrite(path, lambda a, h: (a.__setitem__("x", np.full_like(a["x"], np.nan)), _forge_sha(a, h)))
    elif how == "header":  # the header edited (a field outside the arrays), sha256 kept
        _rewrite(path, lambda a, h: h["key"]["inputs"].__setitem__("dt", 2e-3))
    elif how == "folder":
        path.unlink()
        path.mkdir()


ATTACKS = {
    "truncated": "numpy cannot read it",
    "bit_flip": "(numpy cannot read it|sha256 differs)",
    "other_payload": "holds another result: its inputs differ",
    "symlink": "is a symbolic link",
    "planted": "holds no header",
    "nan": "array 'x' is not all finite",
    "header": "sha256 differs from its content",
    "folder": "not a regular file",
}


@pytest.mark.parametrize("how", ATTACKS)
def test_a_damaged_or_foreign_file_is_named_refused_and_recomputed(tmp_path, how):
    folder = tmp_path / "cache"
    key = {"payload": 0.05, "dt": 1e-3}
    x = np.linspace(0.0, 1.0, 400)
    compute, calls = _counting({"x": x})
    cache.load_or_compute("study", key, compute, folder=folder)
    (path,) = folder.glob("study_*.npz")
    cache.load_or_compute("study", {**key, "payload": 0.0}, lambda: {"x": -x}, folder=folder)
    (other,) = (p for p in folder.glob("study_*.npz") if p != path)
    target = other.read_bytes()
    _attack(how, path, tmp_path, other)
    with pytest.warns(cache.CacheWarning, match=re.escape(str(path)) + ".*" + ATTACKS[how]):
        out, cached = cache.load_or_compute("study", key, compute, folder=folder)
    assert not cached and calls == [1, 1]
    np.testing.assert_array_equal(out["x"], x)
    assert other.read_bytes() == target  # a link's target is never written
    if how != "folder":  # a folder under the name is left alone; anything else is replaced
        assert path.is_file() and not path.is_symlink()
        assert cache.load_or_compute("study", key, compute, folder=folder)[1]
        assert calls == [1, 1]


@pytest.mark.parametrize("how", ["truncated", "symlink", "planted", "nan", "header"])
def test_load_of_a_users_file_raises_naming_it(tmp_path, how):
    folder = tmp_path / "cache"
    cache.load_or_compute("study", {"a": 1}, lambda: {"x": np.ones(300)}, folder=folder)
    cache.load_or_compute("study", {"a": 2}, lambda: {"x": np.ones(300)}, folder=folder)
    path, other = sorted(folder.glob("study_*.npz"))
    assert set(cache.load(path)) == {"x"}  # a sound file loads
    _attack(how, path, tmp_path, other)
    with pytest.raises(ValueError, match=re.escape(f"path {path} is not a valid flexarm cache file")):
        cache.load(path)


def test_nonfinite_arrays_are_allowed_only_where_named(tmp_path):
    diverged = {"fit": np.array([90.0, -np.inf])}
    out, _ = cache.load_or_compute("fits", {}, lambda: diverged, nonfinite=["fit"], folder=tmp_path)
    assert cache.load_or_compute("fits", {}, lambda: diverged, nonfinite=["fit"], folder=tmp_path)[1]
    with pytest.warns(cache.CacheWarning, match="not all finite; the result is not cached"):
        cache.load_or_compute("fits2", {}, lambda: diverged, folder=tmp_path)
    assert not list(tmp_path.glob("fits2_*"))


def test_disabled_writes_nothing(tmp_path):
    out, cached = cache.load_or_compute("demo", {}, lambda: {"x": np.ones(2)}, folder=tmp_path,
                                        enabled=False)
    assert not cached and not list(tmp_path.iterdir())


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(name="../up"), "name must be a file name"),
    (dict(key={"f": object()}), "key values must be JSON values or numpy arrays, got object"),
    (dict(depends_on=["flexarm.no_such_module"]), "depends_on must name Python source modules"),
    (dict(compute=lambda: [1, 2]), "compute must return a dict of arrays, got list"),
    (dict(compute=lambda: {"x": np.array([object()])}), "array 'x' must be numeric, bool or str"),
    (dict(enabled="no"), "enabled must be"),
])
def test_bad_arguments_are_named(tmp_path, kwargs, match):
    args = {**dict(name="demo", key={}, compute=lambda: {"x": np.ones(2)}, folder=tmp_path), **kwargs}
    with pytest.raises(TypeError if "enabled" in kwargs else ValueError, match=match):
        cache.load_or_compute(**args)


# --- the in-memory caches ------------------------------------------------------------------


def _functools_caches():
    """Every functools cache wrapper defined in flexarm, found by the garbage collector (not
    by the walk clear_caches does): module functions, nested ones and methods alike."""
    import functools
    import gc

    return {f"{w.__module__}.{w.__qualname__}": w for w in gc.get_objects()
            if type(w) is functools._lru_cache_wrapper
            and (w.__module__ or "").split(".")[0] == "flexarm"}


def test_clear_caches_empties_every_functools_cache_of_the_package():
    import importlib
    import pkgutil

    import flexarm
    from flexarm import arm_loop, datasets, fd, ident

    for info in pkgutil.walk_packages(flexarm.__path__, "flexarm."):
        importlib.import_module(info.name)
    fd.assemble()
    datasets.paper_record(n_samples=6000)
    ident.identification_record("prbs", 0.5, seed=0)
    arm_loop.arm_state_space()
    caches = _functools_caches()
    # the scan sees the caches the package is known to keep
    assert {"flexarm.fd._assemble_cached", "flexarm.datasets._record", "flexarm.ident._experiment._record",
            "flexarm.arm_loop._plant.arm_maps", "flexarm.vibration._models._identified",
            "flexarm.widgets._lab._designs"} <= set(caches)
    full = {name for name, w in caches.items() if w.cache_info().currsize}
    assert {"flexarm.fd._assemble_cached", "flexarm.ident._experiment._record"} <= full
    cache.source_closure(["flexarm.fd"])
    flexarm.clear_caches()
    assert {name for name, w in _functools_caches().items() if w.cache_info().currsize} == set()
    assert not cache._SOURCES


def test_identified_narx_refuses_nan_weights_and_an_edited_header(tmp_path, monkeypatch):
    from flexarm import paths, vibration

    monkeypatch.setattr(paths, "CACHE", tmp_path)
    kw = dict(neurons=2, delays=2, epochs=2, parallel_epochs=2, chunk=100)
    a = vibration.identified_narx(**kw)
    (path,) = tmp_path.glob("vibration_narx_*.npz")
    for how, why in (("nan", "array 'parallel' is not all finite"), ("header", "sha256 differs")):
        if how == "nan":  # NaN weights, the sha256 forged to match
            _rewrite(path, lambda a, h: (a.__setitem__("parallel", np.full_like(a["parallel"], np.nan)),
                                         _forge_sha(a, h)))
        else:  # the sample time in the header edited
            _rewrite(path, lambda a, h: h["key"]["inputs"].__setitem__("dt", 2e-3))
        with pytest.warns(cache.CacheWarning, match=re.escape(str(path)) + ".*" + why):
            b = vibration.identified_narx(**kw)
        assert np.isfinite(b.network.get_flat().numpy()).all()
        np.testing.assert_array_equal(a.network.get_flat(), b.network.get_flat())
