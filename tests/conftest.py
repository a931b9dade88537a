"""Test set-up: the Agg backend; after each test, every figure closed, torch's thread count
restored and the package's in-memory caches cleared, so that no test depends on another; and
:func:`progress_bar`, the check of a tqdm bar's text that the tests of each bar share."""

import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402  (a dependency of flexarm.narx; imported here to read its thread count)

import flexarm  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(autouse=True)
def _restore_torch_threads():
    threads = torch.get_num_threads()
    yield
    if torch.get_num_threads() != threads:
        torch.set_num_threads(threads)


@pytest.fixture(autouse=True)
def _clear_caches():
    yield
    flexarm.clear_caches()


@pytest.fixture
def progress_bar():
    """``check(err, desc, done, total)``: ``err`` (stderr, as captured) is one tqdm bar named
    ``desc`` that ended at ``done`` of ``total`` steps, and nothing else; and the runner strips
    it from a committed notebook (:func:`flexarm.workbook.strip_volatile`: its timings differ
    every run), as the stderr stream a kernel gives it."""
    from flexarm import workbook

    def check(err, desc, done, total):
        lines = [ln for ln in re.split(r"[\r\n]+", err) if ln.strip()]
        assert lines, "no bar was shown"
        assert all(ln.startswith(f"{desc}: ") for ln in lines), lines
        assert re.search(rf"\| {done}/{total} \[", lines[-1]), lines[-1]
        nb = {"cells": [{"cell_type": "code", "metadata": {},
                         "outputs": [{"output_type": "stream", "name": "stderr", "text": err}]}]}
        assert workbook.strip_volatile(nb)["cells"][0]["outputs"] == [], lines

    return check
