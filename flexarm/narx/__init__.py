"""The paper's NARX neural network (Section 3.2), trained by Levenberg-Marquardt as MATLAB's trainlm.

The package, floor by floor (each module imports only the ones above it in this list):

* ``_torch``: the network's forward pass and Jacobian in torch, on flat weights;
* ``_lm``: the Levenberg-Marquardt iteration (mu schedule, stopping rules), model-free;
* ``_model``: :class:`NARXModel` (one tanh hidden layer, mapminmax scaling), its file
  format and the record of a training, :class:`LMHistory`;
* ``_parallel``: forward sensitivities of the free run, for training in parallel mode;
* ``_training``: :func:`train_lm` and its :class:`LMOptions` (series-parallel and parallel);
* ``_grid``: Table 1's :func:`grid_search` and the cached paper network, :func:`trained_model`.

The inference-time arithmetic (free run, PID loop, Jacobian w.r.t. the regressors) is
torch-free, in :mod:`flexarm.narx_kernel`, one floor below this package: the PID loops of
:mod:`flexarm.pid` run a trained network through it without importing torch.
"""

from __future__ import annotations

from ..errors import DivergenceError
from ..narx_kernel import regressors
from ._grid import GridResult, grid_search, trained_model
from ._model import (
    CODE_VERSION,
    PAPER_BEST,
    PAPER_TABLE1,
    TRAINED_SEED,
    LMHistory,
    NARXModel,
    deterministic_torch,
    torch_threads,
    weights_sha256,
)
from ._parallel import chunked_free_run
from ._training import LMOptions, train_lm

__all__ = [
    "CODE_VERSION",
    "PAPER_BEST",
    "PAPER_TABLE1",
    "TRAINED_SEED",
    "DivergenceError",
    "GridResult",
    "LMHistory",
    "LMOptions",
    "NARXModel",
    "chunked_free_run",
    "deterministic_torch",
    "grid_search",
    "regressors",
    "torch_threads",
    "train_lm",
    "trained_model",
    "weights_sha256",
]
