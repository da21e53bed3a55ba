"""Branches of travelling waves and periodic orbits (``stresslet continue`` from Python)."""

from __future__ import annotations

import os
from typing import Any, Dict, Optional, Union

from . import _stresslet as _native

__all__ = ["continuation"]


def continuation(
    scene: Any,
    param: str,
    to: float,
    *,
    hopf: Union[bool, int, None] = None,
    steady: Union[bool, int, None] = None,
    from_run: Optional[Union[str, os.PathLike]] = None,
    file: Optional[Union[str, os.PathLike]] = None,
    point: int = -1,
    orbit: bool = False,
    period: Optional[float] = None,
    dt: float = 0.01,
    ds: float = 0.01,
    ds_max: float = 0.1,
    max_points: int = 200,
    out: Optional[Union[str, os.PathLike]] = None,
    force: bool = False,
) -> Dict[str, Any]:
    """Continue a branch in the scene parameter ``param`` (a key under ``params.``) to ``to``.

    Exactly one start: ``hopf=N`` (the Hopf point of box mode N of the homogeneous state;
    ``hopf=True`` the first met), ``steady=N`` (its stationary bifurcation: steady patterns),
    ``from_run=DIR`` (a run's last snapshot) or ``file=PATH``
    (snapshot or branch point ``point`` of a run file or a ``branch.h5``). ``orbit=True``
    continues periodic orbits by shooting instead of travelling waves: swaps, and modulated
    waves as relative periodic orbits (at their shortest period, ``c`` their drift speed).

    Returns a dict: the parameter values under ``param``, ``c``, ``period``, ``amplitude``,
    ``stable``, ``bifurcation`` (names, "" where none), ``mode``, ``unstable``, the leading
    ``eigenvalues`` (waves) or ``multipliers`` (orbits) per point as (re, im) pairs, ``x`` and
    ``fields`` (name -> points x n states), ``hopf``, ``stop`` and ``stop_reason``, and
    ``report`` (the CLI's summary). With ``out`` the CLI's branch files are written there, all
    or none; a directory that holds a branch is refused unless ``force=True``.
    """
    from . import Scene

    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a stresslet.Scene, not {type(scene).__name__}")
    starts = [s is not None and s is not False for s in (hopf, steady, from_run, file)]
    if sum(starts) != 1:
        raise ValueError("give exactly one start: hopf=N, steady=N, from_run=DIR or file=PATH")
    if starts[1] and orbit:
        raise ValueError("steady=N starts steady patterns, not periodic orbits: drop orbit=True")
    mode = None
    onset = hopf if starts[0] else steady
    if onset is not None and onset is not False:
        mode = 0 if onset is True else int(onset)
        if mode < 0:
            raise ValueError(f"{'hopf' if starts[0] else 'steady'} = {onset}: a box mode is a positive integer")
    path = None
    if from_run is not None:
        path = os.path.join(os.fspath(from_run), "run.h5") if os.path.isdir(from_run) else os.fspath(from_run)
    elif file is not None:
        path = os.fspath(file)
    return _native.continuation(
        scene._native,
        str(param),
        float(to),
        mode,
        path,
        int(point),
        bool(orbit),
        None if period is None else float(period),
        float(dt),
        float(ds),
        float(ds_max),
        int(max_points),
        None if out is None else os.fspath(out),
        bool(starts[1]),
        bool(force),
    )
