"""stresslet: active hydrodynamics of cytoskeletal stresslets, from Python.

The engine is Rust (the same code as the ``stresslet`` command line); this package drives it
with numpy arrays in and out::

    import stresslet
    scene = stresslet.Scene.from_toml("s1", **{"domain.n": 256})
    sim = stresslet.Simulation(scene)
    sim.run()                       # to the scene's t_end; Ctrl-C stops it cleanly
    phi = sim.snapshots("phi")      # nt x nx numpy array (a copy)
    sim.save("s1.h5")               # the CLI's run.h5 format

Every array the API returns is a copy: changing it does not change the simulation.
Errors in scenes and arguments raise ``ValueError``/``TypeError`` with the CLI's messages.
"""

from __future__ import annotations

import json
import warnings
from typing import Any, Callable, Dict, Optional

import numpy as np

from . import _stresslet as _native
from . import linear
from ._progress import Progress, Reporter
from ._run import Run, open
from ._sweep import sweep
from ._continuation import continuation

__all__ = ["Scene", "Simulation", "Run", "open", "linear", "sweep", "continuation", "__version__"]
__version__ = _native.version()

# statuses after which a run does not go on
_FINAL = ("blowup", "diverged", "ill_posed", "unresolved", "stalled")


def _toml_value(value: Any) -> str:
    """A Python value as a TOML literal (numbers, booleans, strings, lists of those)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, np.integer, np.floating)):
        v = float(value)
        if not np.isfinite(v):
            return "nan" if np.isnan(v) else ("inf" if v > 0 else "-inf")
        return json.dumps(value.item() if isinstance(value, np.generic) else value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(
        f"cannot set a scene key to {type(value).__name__} {value!r}: "
        "use a number, a bool, a string, or a list of those"
    )


class Scene:
    """A validated scene: the model, its parameters, the domain, time and output settings.

    Build one with :meth:`from_toml` (a file or a bundled scene name such as ``"s1"``) or
    :meth:`from_dict`; change keys with :meth:`set`. Every change is validated at once, with
    the command line's error messages.
    """

    def __init__(self, native: Any) -> None:
        self._native = native

    @classmethod
    def from_toml(cls, path_or_name: str, **overrides: Any) -> "Scene":
        """A scene file or bundled scene, with overrides: ``from_toml("s1", **{"params.B": 8})``
        (or ``params__B=8``: a double underscore stands for the dot)."""
        if not isinstance(path_or_name, (str, bytes)) and not hasattr(path_or_name, "__fspath__"):
            raise TypeError(f"path_or_name must be a path or a scene name, not {type(path_or_name).__name__}")
        sets = [f"{k.replace('__', '.')}={_toml_value(v)}" for k, v in overrides.items()]
        import os

        return cls(_native.Scene.load(os.fsdecode(path_or_name), sets))

    @classmethod
    def from_dict(cls, scene: Dict[str, Any], name: str = "scene") -> "Scene":
        """A scene from a dict shaped like the TOML file (``{"model": "mixture", "params": {...}}``)."""
        if not isinstance(scene, dict):
            raise TypeError(f"scene must be a dict, not {type(scene).__name__}")
        return cls(_native.Scene.from_text(_native.json_to_toml(json.dumps(scene)), name))

    def set(self, key: str, value: Any) -> "Scene":
        """Sets one key (``scene.set("params.B", 8)``) and validates; returns the scene."""
        if not isinstance(key, str):
            raise TypeError(f"key must be a string, not {type(key).__name__}")
        self._native.set(key, _toml_value(value))
        return self

    def copy(self) -> "Scene":
        """An independent copy."""
        return Scene(_native.Scene.from_text(self.toml, self.info()["name"]))

    @property
    def toml(self) -> str:
        """The scene as TOML after overrides (what run files store)."""
        return self._native.toml

    def info(self) -> Dict[str, Any]:
        """name, model, fields, n and L (a plane: dim, nx, ny, Lx, Ly), domain, t_end, every,
        method, scheme, description."""
        return dict(self._native.info())

    def __repr__(self) -> str:
        i = self.info()
        if i.get("dim") == 2:
            grid = f"Lx={i['Lx']}, Ly={i['Ly']}, nx={i['nx']}, ny={i['ny']}"
        else:
            grid = f"n={i['n']}, L={i['L']}"
        return f"Scene({i['name']!r}, model={i['model']!r}, {grid}, t_end={i['t_end']})"


class Simulation:
    """A run of a scene, stepped from Python.

    ``step(n)`` takes n accepted steps; ``run(t_end, every, callback)`` runs to a time,
    recording a snapshot every ``every`` (the scene's ``output.every`` by default) and calling
    ``callback(sim)`` after each. The same observers as the command line run: the blow-up
    detector stops a run at a finite-time singularity its fits confirm (``status ==
    "blowup"``), a run that outgrows its grid stops as ``"unresolved"``, an adaptive-step run
    that crawls (more than ``time.max_steps`` steps at its pace) stops as ``"stalled"``, a run that goes
    non-finite stops as ``"diverged"``, each keeping its last good state. With
    ``domain.adaptive = true`` the working grid refines itself: ``x``, ``fields`` and
    ``shape`` are the working grid's, snapshots stay on the scene's starting grid. Ctrl-C raises
    ``KeyboardInterrupt`` and leaves the state at the last completed step: call ``run`` again
    to continue.
    """

    def __init__(self, scene: Scene, allow_ill_posed: bool = False) -> None:
        if not isinstance(scene, Scene):
            raise TypeError(f"scene must be a stresslet.Scene, not {type(scene).__name__}")
        self.scene = scene
        self._native = _native.Simulation(scene._native, bool(allow_ill_posed))

    def step(self, n: int = 1) -> int:
        """Takes ``n`` accepted steps (fewer if the run ends); returns how many were taken."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise TypeError(f"n must be an integer, not {type(n).__name__}")
        if n < 0:
            raise ValueError(f"n = {n}: must be >= 0")
        return self._native.step(int(n))

    def run(
        self,
        t_end: Optional[float] = None,
        every: Optional[float] = None,
        callback: Optional[Callable[["Simulation"], Any]] = None,
        progress: Progress = None,
    ) -> "Simulation":
        """Runs to ``t_end``, snapshots every ``every``; returns self.

        What a call leaves out is the scene's (``time.t_end``, ``output.every``), not what an
        earlier call asked for. ``progress``: ``None`` shows a tqdm bar (a widget in a notebook)
        when tqdm is installed and stderr is a terminal or a notebook runs; ``True`` always,
        ``False`` never; a callable is called with ``(t, t_end)`` after each snapshot. A run
        that has ended (blow-up, divergence, ...) does nothing and warns why.
        """
        for name, v in (("t_end", t_end), ("every", every)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating))):
                raise TypeError(f"{name} must be a number, not {type(v).__name__}")
        if callback is not None and not callable(callback):
            raise TypeError("callback must be callable")
        status = self.status
        if status in _FINAL:
            reason = self._native.summary().get("reason") or ""
            warnings.warn(
                f"run() does nothing: the run ended with status {status!r} at t = {self.t:.6g}"
                + (f" ({reason})" if reason else "")
                + "; its result is final: start a new Simulation to go further",
                RuntimeWarning,
                stacklevel=2,
            )
            return self
        target = self.scene_t_end if t_end is None else float(t_end)
        if target <= self.t:
            warnings.warn(
                f"run() does nothing: t = {self.t:.6g} is already at or past t_end = {target:.6g}"
                + ("" if t_end is not None else " (the scene's time.t_end; pass t_end to go further)"),
                RuntimeWarning,
                stacklevel=2,
            )
            return self
        report = Reporter(progress, target, desc=f"{self.scene.info().get('name', 'run')}", unit="t")
        if callback is None and report.active:
            wrapped = lambda _native_sim: report(self.t)  # noqa: E731
        elif callback is None:
            wrapped = None
        else:
            def wrapped(_native_sim: Any) -> None:
                report(self.t)
                callback(self)
        try:
            self._native.run(
                None if t_end is None else float(t_end),
                None if every is None else float(every),
                wrapped,
            )
            report(self.t)
        finally:
            report.close()
        return self

    @property
    def scene_t_end(self) -> float:
        """The scene's ``time.t_end`` (what ``run()`` runs to by default)."""
        return float(self._native.scene_t_end)

    @property
    def t(self) -> float:
        """Current time."""
        return self._native.t

    @property
    def dt(self) -> float:
        """Size of the next step."""
        return self._native.dt

    @property
    def x(self) -> np.ndarray:
        """Grid coordinates (a copy); for a 2D run the x axis (nx values)."""
        ax = self._native.x_axis
        return self._native.x if ax is None else ax

    @property
    def y(self) -> Optional[np.ndarray]:
        """The y axis of a 2D or 3D run (ny values, a copy); ``None`` in 1D."""
        return self._native.y

    @property
    def z(self) -> Optional[np.ndarray]:
        """The z axis of a 3D run (nz values, a copy); ``None`` in 1D and 2D."""
        return self._native.z

    @property
    def shape(self) -> Optional[tuple]:
        """``(ny, nx)`` of a 2D run, ``(nz, ny, nx)`` of a 3D one; ``None`` in 1D. Fields and
        snapshots come shaped so."""
        s = self._native.shape
        return None if s is None else tuple(s)

    def _shaped(self, a: np.ndarray) -> np.ndarray:
        s = self._native.shape
        return a if s is None else a.reshape(a.shape[:-1] + tuple(s))

    @property
    def names(self) -> list:
        """Field names (``eps``, ``rho``, ``phi`` for the mixture)."""
        return list(self._native.names)

    @property
    def fields(self) -> Dict[str, np.ndarray]:
        """The current fields by name (copies)."""
        return {k: self._shaped(v) for k, v in self._native.fields.items()}

    @property
    def times(self) -> np.ndarray:
        """Times of the snapshots recorded so far (a copy)."""
        return self._native.times

    def snapshots(self, name: str) -> np.ndarray:
        """All snapshots of field ``name``, shape (nt, nx), (nt, ny, nx) in 2D or
        (nt, nz, ny, nx) in 3D (a copy), on the scene's starting grid."""
        a = self._native.snapshots(name)
        s = self._native.snapshot_shape
        return a if s is None else a.reshape(a.shape[:-1] + tuple(s))

    @property
    def mesh(self) -> Optional[np.ndarray]:
        """On a moving mesh (``space.method = "moving"``), every snapshot's node positions,
        ``(nt, n)`` (a copy): the values of snapshot k are at ``mesh[k]``. ``None`` on a fixed
        grid."""
        return self._native.mesh

    @property
    def snapshot_x(self) -> np.ndarray:
        """x of the snapshots' grid (the scene's starting grid; a 2D run's x axis), a copy."""
        return self._native.snapshot_x

    @property
    def refinements(self) -> int:
        """Times the working grid has doubled (``domain.adaptive = true``)."""
        return self._native.refinements

    @property
    def diagnostics(self) -> Dict[str, np.ndarray]:
        """Per-step diagnostics (t, dt, <field>_max/min, mass_<field>, ...), copies."""
        return dict(self._native.diagnostics)

    @property
    def status(self) -> str:
        """``running``, ``completed``, ``blowup``, ``unresolved``, ``stalled``, ``diverged`` or
        ``ill_posed``."""
        return self._native.status

    @property
    def summary(self) -> Dict[str, Any]:
        """What ``summary.json`` would hold (status, steps, reports such as the blow-up fit)."""
        return self._native.summary()

    def save(self, path: Any) -> None:
        """Writes the run as an HDF5 file in the command line's ``run.h5`` format."""
        import os

        self._native.save(os.fsdecode(path))

    def __repr__(self) -> str:
        return f"Simulation(t={self.t:.6g}, status={self.status!r}, snapshots={len(self.times)})"
