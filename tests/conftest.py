"""Test set-up: the Agg backend; after each test, every figure closed, torch's thread count
restored and the package's in-memory caches cleared, so that no test depends on another."""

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
