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
    """(time, x, values) of the snapshot nearest t (x: the nodes of that snapshot on a moving
    mesh)."""
    h5py, np = _h5()
    with h5py.File(Path(run_dir) / "run.h5", "r") as f:
        ts = np.asarray(f["t"])
        i = int(np.argmin(abs(ts - t)))
        # a moving mesh's snapshot is at its own nodes
        x = np.asarray(f["mesh/x"][i]) if "mesh" in f else np.asarray(f["x"])
        return float(ts[i]), x, np.asarray(f["fields"][field][i])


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


def beat_growth(run_dir, field, mode, t_from, t_to, window=200.0):
    """The growth rate of the oscillation of |û_mode(t)| (a second wave beating with the pattern)
    between t_from and t_to: its frequency is the strongest of |û_mode| − its mean over the
    whole interval (a scan of 2000 frequencies up to the sampling limit), its amplitude in
    consecutive windows the projection on that frequency, and the rate the slope of their
    logarithm against the windows' centres. Returns (rate, amplitude in the first window, in
    the last)."""
    h5py, np = _h5()
    with h5py.File(Path(run_dir) / "run.h5", "r") as f:
        ts = np.asarray(f["t"])
        u = np.asarray(f["fields"][field])
    a = np.abs(np.fft.rfft(u, axis=1)[:, mode]) / u.shape[1]
    sel = (ts >= t_from) & (ts < t_to)
    t_all, x_all = ts[sel], a[sel] - a[sel].mean()
    nyquist = np.pi / np.median(np.diff(t_all))
    omegas = np.linspace(0.01, nyquist, 2000)
    power = [abs(np.sum(x_all * np.exp(-1j * w * t_all))) for w in omegas]
    omega = omegas[int(np.argmax(power))]
    centres, amps = [], []
    t0 = t_from
    while t0 + window <= t_to + 1e-9:
        s = (ts >= t0) & (ts < t0 + window)
        x = a[s] - a[s].mean()
        centres.append(t0 + window / 2)
        amps.append(float(abs(np.sum(x * np.exp(-1j * omega * ts[s]))) * 2 / len(x)))
        t0 += window
    rate = float(np.polyfit(centres, np.log(amps), 1)[0])
    return rate, amps[0], amps[-1]
