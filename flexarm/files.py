"""Atomic file writes: a failed run never leaves a half-written figure, table or notebook."""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from . import paths

__all__ = ["atomic_path", "load_results", "save_results", "save_table"]


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success.

    The rename is atomic on POSIX, so readers see the old file or the new one, never a part.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _jsonable(value):
    """Floats rounded to 6 significant digits (stable files); NaN/inf as strings."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if hasattr(value, "item") and getattr(value, "ndim", 1) == 0:
        value = value.item()
    if isinstance(value, bool) or value is None or isinstance(value, int | str):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return float(f"{value:.6g}")
    if hasattr(value, "tolist"):
        return _jsonable(value.tolist())
    raise ValueError(f"value of type {type(value).__name__} cannot be stored in a results file")


def save_results(name: str, results: dict, folder: str | os.PathLike | None = None) -> Path:
    """Write a notebook's headline results to ``figures/<name>.json`` (atomically).

    These small files are what the reproduction report is built from.
    """
    folder = Path(folder) if folder is not None else paths.FIGURES
    path = folder / f"{name}.json"
    text = json.dumps(_jsonable(results), indent=2, sort_keys=True) + "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def load_results(name: str, folder: str | os.PathLike | None = None) -> dict:
    """Read ``figures/<name>.json`` written by :func:`save_results`."""
    folder = Path(folder) if folder is not None else paths.FIGURES
    return json.loads((folder / f"{name}.json").read_text())


def save_table(df, name: str, folder: str | os.PathLike | None = None) -> Path:
    """Write a pandas DataFrame to ``figures/<name>.csv`` (atomically, floats to 6 digits)."""
    folder = Path(folder) if folder is not None else paths.FIGURES
    path = folder / f"{name}.csv"
    with atomic_path(path) as tmp:
        df.to_csv(tmp, float_format="%.6g", lineterminator="\n")
    return path
