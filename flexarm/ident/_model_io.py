"""Identified models to and from JSON, in notebook 09's model format.

A :class:`control.StateSpace` does not pickle, and a pickle would not be read without running
code anyway. A model is stored as the entry :func:`model_entry` makes (``name``, ``output``,
``payload``, the matrices ``A, B, C, D`` as nested lists and ``dt``), with every float
written in full (``json`` writes the shortest repr that reads back to the same bits), so that
a model loads back exactly. :func:`load_model` also reads notebook 09's results file, whose
``"linear_models"`` list holds such entries.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from .._checks import check_finite_positive
from ..files import atomic_path
from ._core import check_ss
from ._hybrid import HybridModel

__all__ = ["load_model", "model_entry", "model_from_entry", "save_model"]

_MATRICES = ("A", "B", "C", "D")


def model_entry(name: str, sys, *, output: str, payload: float | None = None, **extra) -> dict:
    """A JSON-ready description of a model, as ``figures/nb09_identification.json`` lists them.

    Parameters
    ----------
    name : str
        Model name (e.g. ``"oe"``).
    sys : control.StateSpace or ARXModel
        The model, in the record's units (no normalisation).
    output : str
        Which output it maps to (e.g. ``"tip_deflection"``, or a user's column name).
    payload : float, optional
        Tip mass of the arm that made the data (kg), >= 0; ``None`` (stored as ``null``) for a
        record that does not say.
    **extra
        Further JSON-ready fields stored beside (e.g. ``input="torque"``, ``units=["N m",
        "m"]``, ``source="rig.csv"``).

    Returns
    -------
    dict
        ``name, payload, output, A, B, C, D, dt`` and the extra fields.

    Raises
    ------
    ValueError
        For a ``name`` or ``output`` that is not a non-empty str, a ``sys`` of another type, a
        ``payload`` not finite and >= 0, or an extra field that would overwrite one of these.
    """
    for arg, value in (("name", name), ("output", output)):
        if not isinstance(value, str) or not value:
            raise ValueError(f"{arg} must be a non-empty str, got {value!r}")
    if isinstance(sys, HybridModel):
        raise ValueError(
            "sys is a HybridModel: the model files hold linear models only (A, B, C, D); save "
            "sys.linear, its OE part, and train the network again (flexarm.ident.hybrid is seeded)"
        )
    sys = check_ss(sys)
    if payload is not None:
        payload = check_finite_positive("payload", payload, allow_zero=True)
    entry = {
        "name": name,
        "payload": payload,
        "output": output,
        **{k: np.asarray(getattr(sys, k), dtype=float).tolist() for k in _MATRICES},
        "dt": float(sys.dt),
    }
    clash = sorted(set(extra) & set(entry))
    if clash:
        raise ValueError(f"extra fields must not overwrite the model's own, got {clash}")
    return {**entry, **extra}


def model_from_entry(entry: dict):
    """The :class:`control.StateSpace` of an entry of :func:`model_entry`.

    Raises
    ------
    ValueError
        For an entry without the matrices or ``dt``, or with matrices of inconsistent shapes.
    """
    import control

    if not isinstance(entry, dict):
        raise ValueError(f"entry must be a dict of model_entry, got {type(entry).__name__}")
    missing = [k for k in (*_MATRICES, "dt") if k not in entry]
    if missing:
        raise ValueError(f"entry must hold {list(_MATRICES) + ['dt']}; {missing} missing")
    n = len(entry["A"])
    arrays = [np.array(entry[k], dtype=float) for k in _MATRICES]
    try:
        a, b, c, d = (
            x.reshape(shape) for x, shape in zip(arrays, [(n, n), (n, 1), (1, n), (1, 1)], strict=True)
        )
    except ValueError as exc:
        raise ValueError(
            f"entry's matrices must be A (n, n), B (n, 1), C (1, n), D (1, 1) for n = {n}, got "
            f"{[x.shape for x in arrays]}"
        ) from exc
    dt = float(entry["dt"])
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"entry's dt must be finite and > 0, got {entry['dt']!r}")
    return control.ss(a, b, c, d, dt)


def save_model(
    path: str | os.PathLike, sys, *, name: str, output: str, payload: float | None = None, **extra
) -> Path:
    """Write a model to ``path`` as one JSON entry of :func:`model_entry` (atomically: a
    failure leaves no half-written file). Returns the path."""
    entry = model_entry(name, sys, output=output, payload=payload, **extra)
    path = Path(path)
    text = json.dumps(entry, indent=1, allow_nan=False) + "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def load_model(
    path: str | os.PathLike,
    *,
    name: str | None = None,
    output: str | None = None,
    payload: float | None = None,
):
    """Read a model written by :func:`save_model`, or one of notebook 09's results file.

    Parameters
    ----------
    path : str or path-like
        A JSON file holding one entry, a list of entries, or a dict with a ``"linear_models"``
        list (notebook 09's ``nb09_identification.json``).
    name, output, payload : optional
        Which entry, when the file holds several: every given field must match.

    Returns
    -------
    control.StateSpace

    Raises
    ------
    ValueError
        For a file that holds no such entry, or several that the fields do not tell apart.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"path must be an existing JSON file, got {os.fspath(path)!r}")
    data = json.loads(path.read_text())
    entries = data.get("linear_models", [data]) if isinstance(data, dict) else data
    if not isinstance(entries, list):
        raise ValueError(f"{path.name} holds no model entries")
    want = {k: v for k, v in (("name", name), ("output", output), ("payload", payload)) if v is not None}
    hits = [e for e in entries if isinstance(e, dict) and all(e.get(k) == v for k, v in want.items())]
    if len(hits) != 1:
        have = [{k: e.get(k) for k in ("name", "output", "payload")} for e in entries if isinstance(e, dict)]
        what = "no entry" if not hits else f"{len(hits)} entries"
        raise ValueError(f"{path.name} holds {what} matching {want}; it holds {have}")
    return model_from_entry(hits[0])
