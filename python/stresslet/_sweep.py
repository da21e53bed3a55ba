"""Parameter sweeps from Python, on this machine or on any ``concurrent.futures.Executor``."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional

import numpy as np

from . import _stresslet as _native

__all__ = ["sweep", "SweepResult"]

_TEXT = ("class", "status")
_INT = ("id", "repeat")


def _point(text: str, point_id: int) -> Dict[str, Any]:
    """One point (runs in a worker: a process pool, Dask, Ray...)."""
    return _native.sweep_points(text, [int(point_id)])[0]


def _text(spec: Any) -> str:
    if isinstance(spec, dict):
        return _native.json_to_toml(json.dumps(spec))
    if isinstance(spec, (str, os.PathLike)):
        path = os.fspath(spec)
        if os.path.exists(path):
            with open(path, encoding="utf-8") as f:
                return f.read()
        if "\n" in path or "=" in path:
            return path  # sweep text itself
        raise ValueError(f"{path}: no such sweep file")
    raise TypeError(f"sweep must be a path, TOML text or a dict, not {type(spec).__name__}")


class SweepResult(dict):
    """Per-point results by column (numpy arrays, in point order): ``id``, one column per
    axis key, ``repeat``, ``class``, the numbers behind the class, ``status``,
    ``wall_seconds``. ``.frame`` is the same as a pandas DataFrame when pandas is installed."""

    axes: List[str]
    kind: str

    @property
    def frame(self):
        try:
            import pandas as pd
        except ImportError:  # pragma: no cover - optional
            return None
        return pd.DataFrame({k: v for k, v in self.items()})


def sweep(spec: Any, executor: Optional[Any] = None) -> SweepResult:
    """Runs every point of a sweep (a sweep file path, its TOML text, or a dict shaped like
    it: ``{"scene": "s3", "kind": "nonlinear", "axis": [{"key": "params.B", "values": [...]}]}``).

    Without ``executor`` the points run here, in parallel threads, without the GIL. With one
    (any ``concurrent.futures.Executor``: ``dask.distributed.Client(...).get_executor()``,
    Ray's, a ``ProcessPoolExecutor``), each point is submitted to it: that is how a sweep
    leaves one machine. The workers need ``stresslet`` installed. Results equal the command
    line's ``points.csv`` row for row.
    """
    text = _text(spec)
    n, axes, kind, columns = _native.sweep_info(text)
    ids = list(range(n))
    if executor is None:
        rows = _native.sweep_points(text, ids)
    else:
        if not hasattr(executor, "submit"):
            raise TypeError("executor must be a concurrent.futures.Executor (it has no submit)")
        futures = [executor.submit(_point, text, i) for i in ids]
        rows = [f.result() for f in futures]
    out = SweepResult()
    out.axes = list(axes)
    out.kind = kind
    for col in columns:
        values = [r[col] for r in rows]
        if col in _TEXT:
            out[col] = np.array(values, dtype=str)
        elif col in _INT:
            out[col] = np.array(values, dtype=np.int64)
        else:
            out[col] = np.array([np.nan if v is None else v for v in values], dtype=float)
    return out
