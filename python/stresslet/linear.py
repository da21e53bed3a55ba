"""Linear stability of the homogeneous state: the matrix M(q), its eigenvalues, the phase.

``params`` is a :class:`stresslet.Scene`, or a dict of model parameters (``{"B": 10, ...}``,
optionally with ``"model": "single"`` etc.; the mixture by default) completed by the model's
defaults the way a scene file's ``[params]`` is.
"""

from __future__ import annotations

from typing import Any, Dict, Union

import numpy as np

from . import _stresslet as _native

__all__ = ["matrix", "dispersion", "phase"]


def _scene(params: Any):
    from . import Scene

    if isinstance(params, Scene):
        return params._native
    if isinstance(params, dict):
        p = dict(params)
        model = p.pop("model", "mixture")
        # a nominal box (S1's, L = 35 with 256 points) for the phase test over box modes
        box = {"L": 35.0, "n": 256}
        return Scene.from_dict(
            {"model": model, "params": p, "domain": box, "time": {"t_end": 1.0}}, name="params"
        )._native
    raise TypeError(f"params must be a stresslet.Scene or a dict, not {type(params).__name__}")


def matrix(params: Any, q: float) -> np.ndarray:
    """The linear matrix M(q) (n × n, real): d/dt δu_q = M(q) δu_q."""
    if isinstance(q, bool) or not isinstance(q, (int, float, np.integer, np.floating)):
        raise TypeError(f"q must be a number, not {type(q).__name__}")
    if not np.isfinite(q):
        raise ValueError(f"q = {q}: must be finite")
    return _native.linear_matrix(_scene(params), float(q))


def dispersion(params: Any, q: Union[float, np.ndarray]) -> np.ndarray:
    """Eigenvalues λ(q) of M(q), sorted by decreasing real part: complex, shape (len(q), n)
    (shape (n,) for a scalar q)."""
    qa = np.asarray(q, dtype=float)
    re, im = _native.linear_dispersion(_scene(params), qa.reshape(-1).tolist())
    lam = re + 1j * im
    return lam[0] if qa.ndim == 0 else lam.reshape(qa.shape + (lam.shape[1],))


def phase(params: Any) -> Dict[str, Any]:
    """The phase of the homogeneous state over the box modes of the scene (or of the
    default box, L = 35 with n = 256, for a parameter dict): phase, B̃0, fastest mode, λ there, well-posedness."""
    r = _native.linear_phase(_scene(params))
    r["lambda_fastest"] = complex(*r["lambda_fastest"])
    for k in ("q", "re", "im", "exceptional_points"):
        r[k] = np.asarray(r[k], dtype=float)
    return r
