"""Identification beyond the paper: lab records of the FD arm, and linear models judged by their free run.

The paper scores its ARX model one step ahead, which at 25 kHz measures the sampling rate
rather than the model. This package makes the records a laboratory would take and the
estimators that are judged by their *free run* (simulation from the input alone) on held-out
data, with :func:`flexarm.validation.fit_percent`:

* ``_experiment``: :func:`identification_record`, a laboratory experiment on the FD arm
  (excitation, weak stabilising PD, anti-alias filters, sensor noise);
* ``_estimators``: :func:`n4sid` (subspace, the pinned ``nfoursid`` package), :func:`oe`
  (output error, :func:`scipy.optimize.least_squares`, started from N4SID), :func:`arx_lstsq`
  (the least-squares ARX model of :mod:`flexarm.arx`, kept for comparison), their free run
  :func:`free_run`, poles and resonances;
* ``_order``: :func:`select_order`, the order by free-run fit on validation data among the
  stable models, with AIC and the one-step verdict beside it (its result type and loop are
  :mod:`flexarm._order_selection`'s, shared with the paper's :func:`flexarm.arx.select_order`);
* ``_multisine``: :func:`multisine_layout`, whether a record's input is a periodic multisine
  (from its spectrum), and its realisations and periods for :func:`robust_bla`;
* ``_compare``: :func:`compare`, the free-run fit as MATLAB's ``compare`` gives it, the
  initial state estimated by least squares (a record cut from an experiment does not start
  at rest);
* ``_hybrid``: :func:`hybrid`, the OE model plus a small network on its states and input,
  trained on its free-run error (:class:`HybridModel`, :func:`compare_hybrid`);
* ``_fits``: :func:`free_run_fits` and :func:`fit_noise_free`, the free-run fit against the
  measured and against the noise-free output;
* ``_uncertainty``: :func:`oe_uncertainty`, the OE model's parameter covariance and its
  intervals on the modes and the frequency response;
* ``_model_io``: :func:`model_entry`, :func:`save_model` and :func:`load_model`, models to JSON
  and back;
* :mod:`flexarm.ident.records`: :func:`load_record`, a user's measured record (CSV, ``.dat``,
  ``.npz``, MATLAB ``.mat``) as a :class:`Record`.

Every estimator takes ``(u, y, dt)`` of any length, scale and sampling period: inputs and
outputs are scaled to unit spread inside, and models are returned in the caller's units.
"""

from __future__ import annotations

from ._bla import BLAResult, odd_multisine, robust_bla
from ._compare import INITIAL_STATES, Comparison, compare
from ._estimators import (
    ESTIMATORS,
    arx_lstsq,
    free_run,
    n4sid,
    n4sid_orders,
    oe,
    poles,
    resonances,
    to_state_space,
)
from ._experiment import (
    EXCITATIONS,
    PD_BANDWIDTH_HZ,
    PD_DAMPING,
    PD_RATE_FILTER_HZ,
    RECORD_OUTPUTS,
    STABILIZERS,
    IdentificationRecord,
    clear_caches,
    closed_loop_matrices,
    excitation,
    identification_record,
    pd_controller,
    weak_pd,
)
from ._fits import fit_noise_free, free_run_fits
from ._hybrid import HybridModel, compare_hybrid, hybrid
from ._model_io import load_model, model_entry, model_from_entry, save_model
from ._multisine import MultisineLayout, multisine_layout
from ._order import OrderSelection, aic, n_parameters, select_order
from ._uncertainty import ModelUncertainty, oe_uncertainty
from .records import Record, load_record, min_samples

__all__ = [
    "EXCITATIONS",
    "ESTIMATORS",
    "INITIAL_STATES",
    "PD_BANDWIDTH_HZ",
    "PD_DAMPING",
    "PD_RATE_FILTER_HZ",
    "RECORD_OUTPUTS",
    "STABILIZERS",
    "BLAResult",
    "Comparison",
    "HybridModel",
    "IdentificationRecord",
    "ModelUncertainty",
    "MultisineLayout",
    "OrderSelection",
    "Record",
    "aic",
    "arx_lstsq",
    "clear_caches",
    "closed_loop_matrices",
    "compare",
    "compare_hybrid",
    "excitation",
    "fit_noise_free",
    "free_run",
    "free_run_fits",
    "hybrid",
    "identification_record",
    "load_model",
    "load_record",
    "min_samples",
    "multisine_layout",
    "model_entry",
    "model_from_entry",
    "n4sid",
    "n4sid_orders",
    "n_parameters",
    "odd_multisine",
    "oe",
    "oe_uncertainty",
    "pd_controller",
    "weak_pd",
    "poles",
    "resonances",
    "robust_bla",
    "save_model",
    "select_order",
    "to_state_space",
]
