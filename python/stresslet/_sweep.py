"""Parameter sweeps from Python, on this machine or on any ``concurrent.futures.Executor``."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional

import numpy as np

from . import _stresslet as _native
from ._progress import Progress, Reporter

__all__ = ["sweep", "SweepResult"]

_TEXT = ("class", "status")
_INT = ("id", "repeat")


def _points(text: str, point_ids: List[int]) -> List[Dict[str, Any]]:
    """A batch of points (runs in a worker: a process pool, Dask, Ray...)."""
    return _native.sweep_points(text, [int(i) for i in point_ids])


def _text(spec: Any) -> str:
    if isinstance(spec, dict):
        return _native.json_to_toml(json.dumps(spec))
    if isinstance(spec, (str, os.PathLike)):
        path = os.fspath(spec)
        if os.path.exists(path):
            # read by the engine: a FIFO or a device is refused instead of blocking forever
            return _native.read_text(path)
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


def sweep(
    spec: Any,
    executor: Optional[Any] = None,
    batch: Optional[int] = None,
    progress: Progress = None,
    out: Optional[Any] = None,
    resume: bool = False,
    threads: int = 0,
) -> SweepResult:
    """Runs every point of a sweep (a sweep file path, its TOML text, or a dict shaped like
    it: ``{"scene": "s3", "kind": "nonlinear", "axis": [{"key": "params.B", "values": [...]}]}``).

    Without ``executor`` the points run here, in parallel threads, without the GIL. With one
    (any ``concurrent.futures.Executor``: ``dask.distributed.Client(...).get_executor()``,
    Ray's, a ``ProcessPoolExecutor``), the points are submitted to it in batches of ``batch``
    (default: 32 batches; each batch runs its points in parallel on its worker):
    that is how a sweep leaves one machine. The workers need ``stresslet`` installed. Results
    equal the command line's ``points.csv`` row for row.

    ``progress``: ``None`` shows a tqdm bar (a widget in a notebook) when tqdm is installed and
    stderr is a terminal or a notebook runs; ``True`` always, ``False`` never; a callable is
    called with ``(points done, points)`` after each batch.

    ``out=DIR`` runs the sweep into a directory exactly as ``stresslet sweep --out DIR`` does
    (``points.csv`` appended as each point finishes, ``sweep.h5``, ``phase_diagram.png``, the
    same refusals of another sweep's directory), on ``threads`` threads (0: one per core), and
    returns its rows. Ctrl-C finishes the points in flight and raises ``KeyboardInterrupt``;
    ``resume=True`` continues an interrupted directory, skipping the points it holds.
    """
    text = _text(spec)
    n, axes, kind, columns = _native.sweep_info(text)
    if out is not None:
        if executor is not None:
            raise ValueError("out= runs the sweep here: give it or an executor, not both")
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 0:
            raise ValueError(f"threads = {threads!r}: must be an integer >= 0")
        report = Reporter(progress, n, desc="sweep", unit="points")
        try:
            _native.sweep_dir(text, os.fspath(out), bool(resume), int(threads),
                              (lambda d, t: report(d)) if report.active else None)
        finally:
            report.close()
        return _read_points(os.path.join(os.fspath(out), "points.csv"), axes, kind, columns)
    if resume:
        raise ValueError("resume=True continues a sweep directory: pass out=DIR")
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, (int, np.integer)) or batch < 1):
        raise ValueError(f"batch = {batch!r}: must be an integer >= 1")
    if executor is not None and not hasattr(executor, "submit"):
        raise TypeError("executor must be a concurrent.futures.Executor (it has no submit)")
    report = Reporter(progress, n, desc="sweep", unit="points")
    if batch is None:
        if executor is not None:
            # 32 batches: the executor's per-task overhead does not dominate
            batch = -(-n // 32)
        elif report.active:
            # about 50 batches move the bar; each keeps every core busy
            batch = max(-(-n // 50), 2 * (os.cpu_count() or 1))
        else:
            # one call: no batch waits for its slowest point
            batch = n
    batch = max(int(batch), 1)
    batches = [list(range(i, min(i + batch, n))) for i in range(0, n, batch)]
    rows: List[Dict[str, Any]] = []
    try:
        if executor is None:
            for b in batches:
                rows.extend(_native.sweep_points(text, b))
                report(len(rows))
        else:
            futures = [executor.submit(_points, text, b) for b in batches]
            for f in futures:
                rows.extend(f.result())
                report(len(rows))
    finally:
        report.close()
    return _result(rows, axes, kind, columns)


def _read_points(path: str, axes, kind, columns) -> SweepResult:
    """A sweep directory's points.csv as a SweepResult, in point order."""
    import csv

    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        rows = []
        for r in reader:
            row: Dict[str, Any] = {}
            for col in columns:
                v = r.get(col, "")
                if col in _TEXT:
                    row[col] = v
                elif col in _INT:
                    row[col] = int(v)
                else:
                    row[col] = None if v in ("", "NaN") else float(v)
            rows.append(row)
    rows.sort(key=lambda r: r["id"])
    return _result(rows, axes, kind, columns)


def _result(rows, axes, kind, columns) -> SweepResult:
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
