"""Reading a run's per-step diagnostics and snapshots (needs h5py and numpy)."""

from pathlib import Path


def _h5():
    """(h5py, numpy), or a clear exit naming what to install."""
    try:
        import h5py
        import numpy
    except ImportError as e:  # pragma: no cover
        raise SystemExit(f"this recipe reads run.h5 and needs h5py and numpy ({e}): pip install h5py numpy")
    return h5py, numpy


def diagnostics(run_dir):
    """{name: array} of /diagnostics (t, phi_max, rho_max, x_phi_max, ...)."""
    h5py, np = _h5()
    with h5py.File(Path(run_dir) / "run.h5", "r") as f:
        return {k: np.asarray(v) for k, v in f["diagnostics"].items()}


def at(diag, name, t):
    """The diagnostic `name` at time t, linearly interpolated between steps."""
    _, np = _h5()
    return float(np.interp(t, diag["t"], diag[name]))


def snapshot(run_dir, field, t):
    """(time, x, values) of the snapshot nearest t."""
    h5py, np = _h5()
    with h5py.File(Path(run_dir) / "run.h5", "r") as f:
        ts = np.asarray(f["t"])
        i = int(np.argmin(abs(ts - t)))
        return float(ts[i]), np.asarray(f["x"]), np.asarray(f["fields"][field][i])


def fwhm(x, u):
    """Full width at half maximum of u's highest peak above its mean (periodic, interpolated)."""
    _, np = _h5()
    h = u - u.mean()
    n = len(u)
    i = int(np.argmax(h))
    half = h[i] / 2
    j = i
    while h[(j + 1) % n] > half:
        j += 1
    right = j + (h[j % n] - half) / (h[j % n] - h[(j + 1) % n])
    j = i
    while h[(j - 1) % n] > half:
        j -= 1
    left = j - (h[j % n] - half) / (h[j % n] - h[(j - 1) % n])
    return float((right - left) * (x[1] - x[0]))
