"""Runs on disk: ``stresslet.open(DIR or run.h5)`` reads what ``stresslet run`` (or
``Simulation.save``) wrote, without h5py."""

from __future__ import annotations

import builtins
import json
import os
import stat
import warnings
from typing import Any, Dict, Optional

import numpy as np

from . import _stresslet as _native

__all__ = ["open", "Run"]


class Run:
    """A run read from its ``run.h5`` (and ``summary.json`` beside it, when there is one).

    ``times`` are the snapshot times, ``x`` (``y`` on a plane, ``y`` and ``z`` in a box) the
    axes (on a moving mesh ``x`` is the nodes' computational coordinate and ``mesh`` holds
    every snapshot's node positions, ``(nt, n)``: snapshot k's values are at ``mesh[k]``), ``snapshots(name)`` a field's snapshots shaped ``(nt, nx)``, ``(nt, ny, nx)`` or
    ``(nt, nz, ny, nx)``, ``snapshot(name, k)`` one of them, ``diagnostics`` the per-step
    columns, ``status`` and ``summary`` how it ended, ``scene`` the scene it ran (a
    :class:`stresslet.Scene`). ``to_xarray()`` gives an ``xarray.Dataset`` with real coordinates.
    Arrays are copies.

    Opening reads the axes, times and diagnostics only. A field's snapshots are read when they
    are first asked for (``snapshots`` keeps them; ``snapshot`` and ``fields`` read one each),
    so a box run whose series does not fit in memory can be opened and read a snapshot at a time.
    """

    def __init__(self, path: str) -> None:
        self.path = path
        x, y, t, fields, diagnostics, scene_toml, status, z = _native.read_run(path, snapshots=False)
        self._x, self._y, self._z, self._t = x, y, z, t
        shape = None if y is None else (len(y), len(x))
        if z is not None:
            shape = (len(z),) + shape
        self._shape = (len(x),) if shape is None else shape
        self._names = [name for name, _ in fields]
        # a moving mesh: every snapshot's nodes (None on a fixed grid)
        self._mesh: Optional[np.ndarray] = _native.read_nodes(path)
        if self._mesh is not None and len(self._mesh) < len(self._t):
            self._t = self._t[: len(self._mesh)]
        self._fields: Dict[str, np.ndarray] = {}  # the fields whose snapshots were read
        self._diagnostics = dict(diagnostics)
        self._scene_toml = scene_toml
        self.status: str = status
        summary_path = os.path.join(os.path.dirname(os.path.abspath(path)), "summary.json")
        self.summary: Optional[Dict[str, Any]] = None
        if os.path.isfile(summary_path):
            # a damaged summary.json does not hide a readable run.h5: the run opens, with a
            # warning naming the file
            try:
                with builtins.open(summary_path, encoding="utf-8") as f:
                    self.summary = json.load(f)
            except (OSError, ValueError) as e:
                warnings.warn(
                    f"{summary_path}: not readable as JSON ({e}); the run is opened without its summary",
                    stacklevel=3,
                )

    def _check(self, name: str) -> None:
        if name not in self._names:
            raise KeyError(f"{name!r}: the run has fields {', '.join(self._names)}")

    def _series(self, name: str) -> np.ndarray:
        """Every snapshot of a field, read once."""
        self._check(name)
        if name not in self._fields:
            a = _native.read_frames(self.path, name)
            self._fields[name] = a.reshape((a.shape[0],) + self._shape)
        return self._fields[name]

    @property
    def x(self) -> np.ndarray:
        """The x axis (a copy)."""
        return self._x.copy()

    @property
    def mesh(self) -> Optional[np.ndarray]:
        """On a moving mesh, every snapshot's node positions ``(nt, n)`` (a copy): the values
        of snapshot k are at ``mesh[k]``. ``None`` for a run on a fixed grid."""
        return None if self._mesh is None else self._mesh.copy()

    @property
    def moving(self) -> bool:
        """Whether the run is on a moving mesh (``space.method = "moving"``)."""
        return self._mesh is not None

    @property
    def y(self) -> Optional[np.ndarray]:
        """The y axis of a run on a plane (a copy); ``None`` on a line."""
        return None if self._y is None else self._y.copy()

    @property
    def z(self) -> Optional[np.ndarray]:
        """The z axis of a run in a box (a copy); ``None`` on a line or a plane."""
        return None if self._z is None else self._z.copy()

    @property
    def times(self) -> np.ndarray:
        """Snapshot times (a copy)."""
        return self._t.copy()

    @property
    def names(self) -> list:
        """Field names."""
        return list(self._names)

    def snapshots(self, name: str) -> np.ndarray:
        """A field's snapshots, ``(nt, nx)``, ``(nt, ny, nx)`` or ``(nt, nz, ny, nx)`` (a copy)."""
        return self._series(name).copy()

    def snapshot(self, name: str, k: int = -1) -> np.ndarray:
        """Snapshot ``k`` of a field (negative counts from the last), shaped as one of
        ``snapshots(name)``; read alone unless the field's series was read."""
        self._check(name)
        nt = len(self._t)
        if not -nt <= k < nt:
            raise IndexError(f"snapshot {k}: the run has {nt} snapshots")
        k %= nt
        if name in self._fields:
            return self._fields[name][k].copy()
        return _native.read_frames(self.path, name, [k]).reshape(self._shape)

    @property
    def fields(self) -> Dict[str, np.ndarray]:
        """The last snapshot of every field (copies)."""
        return {n: self.snapshot(n) for n in self._names} if len(self._t) else {}

    @property
    def diagnostics(self) -> Dict[str, np.ndarray]:
        """Per-step diagnostics (t, dt, <field>_max/min, mass_<field>, ...), copies."""
        return {k: v.copy() for k, v in self._diagnostics.items()}

    @property
    def scene(self):
        """The scene the run was started with (its stored TOML)."""
        from . import Scene

        return Scene(_native.Scene.from_text(self._scene_toml, "run"))

    def to_xarray(self):
        """An ``xarray.Dataset``: each field on ``(t, x)`` or ``(t, y, x)`` with the snapshot
        times and axes as coordinates (on a moving mesh on ``(t, node)``, with ``x`` a
        coordinate on ``(t, node)``: every snapshot's node positions); the per-step diagnostics on their own ``step``
        dimension; the status and scene TOML as attributes. Needs xarray."""
        try:
            import xarray as xr
        except ImportError:
            raise ImportError("to_xarray() needs xarray (pip install xarray)") from None
        if self._mesh is not None:
            # a moving mesh: each snapshot on its own nodes, x a coordinate on (t, node)
            data = {name: (("t", "node"), self._series(name)) for name in self._names}
            for k, v in self._diagnostics.items():
                data[f"diagnostics_{k}"] = (("step",), v)
            coords = {"t": self._t, "node": np.arange(len(self._x)), "x": (("t", "node"), self._mesh)}
            return xr.Dataset(data, coords=coords, attrs={"status": self.status, "scene": self._scene_toml, "mesh": "moving"})
        dims = ("t", "x") if self._y is None else ("t", "y", "x")
        if self._z is not None:
            dims = ("t", "z", "y", "x")
        coords = {"t": self._t, "x": self._x}
        if self._y is not None:
            coords["y"] = self._y
        if self._z is not None:
            coords["z"] = self._z
        data = {name: (dims, self._series(name)) for name in self._names}
        for k, v in self._diagnostics.items():
            data[f"diagnostics_{k}"] = (("step",), v)
        return xr.Dataset(data, coords=coords, attrs={"status": self.status, "scene": self._scene_toml})

    def __repr__(self) -> str:
        grid = f"nx = {len(self._x)}" if self._y is None else f"nx = {len(self._x)}, ny = {len(self._y)}"
        if self._mesh is not None:
            grid = f"moving mesh of {len(self._x)} nodes"
        if self._z is not None:
            grid += f", nz = {len(self._z)}"
        return f"<stresslet.Run {self.path!r}: {self.status}, {len(self._t)} snapshots, {grid}>"


def open(path: Any) -> Run:
    """Opens a run: its directory (``out/s1``) or its ``run.h5``."""
    p = os.fspath(path)
    if os.path.isdir(p):
        p = os.path.join(p, "run.h5")
    if not os.path.exists(p):
        raise FileNotFoundError(f"{os.fspath(path)}: no run.h5 there")
    if not os.path.isfile(p):
        mode = os.stat(p).st_mode
        what = "a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode) else "a device" if (stat.S_ISCHR(mode) or stat.S_ISBLK(mode)) else "not a regular file"
        raise ValueError(f"{p}: is {what}, not a run file")
    return Run(p)
