"""docs/blowup.md: the detector on synthetic series, full S1, S2 and the conservative system."""

from pathlib import Path

from ..engine import test_lines
from ..recipes import recipe
from ..series import at, diagnostics, fwhm, snapshot
from ..values import num, pm, sci, wall

NS = (512, 1024, 2048, 4096)


def s1_modes(eng, n):
    return eng.run("s1_modes", f"domain.n={n}", name=f"s1_modes_{n}")


def window_fit(eng, n):
    """`stresslet blowup --range 1,8` of the S1 modes run at N = n: (its directory, estimate)."""
    d, _ = s1_modes(eng, n)
    fit_dir, fit = eng.blowup(d, "--range", "1,8", name=f"s1_modes_{n}_fit")
    return fit_dir, fit["estimate"]


@recipe(fast=True)
def synthetic(eng, out):
    rows = {}
    for line in test_lines(eng, "synthetic", "t0_within", "synthetic"):
        kv = dict(f.split("=") for f in line.split())
        rows[(float(kv["p"]), float(kv["noise"]))] = {k: float(v) for k, v in kv.items()}
    names = {1 / 3: "1/3", 0.5: "1/2", 1.0: "1", 2.0: "2"}
    lines = ["| p | noise | \\|t0 error\\| (stated) | \\|p error\\| (stated) | r (true 1/3) |", "|---|---|---|---|---|"]
    worst = 0.0
    for (p, noise), r in sorted(rows.items()):
        if noise == 0:
            continue
        name = next(v for k, v in names.items() if abs(k - p) < 1e-12)
        lines.append(
            f"| {name} | {noise * 100:.0f} % | {num(r['t0_error'], '.1e')} ({num(r['t0_err'], '.1e')}) | "
            f"{num(r['p_error'], '.4f')} ({num(r['p_err'], '.3f')}) | {num(r['r'], '.4f')} |"
        )
        worst = max(worst, r["t0_error"] / 4.2)
    out.keys["blowup.synthetic.table"] = "\n".join(lines)
    out.keys["blowup.synthetic.worst"] = f"{num(worst * 100, '.4f')} %"


@recipe(fast=True)
def s1_modes_fits(eng, out):
    """The window 1 ≤ φ_max ≤ 8 at every N, and what the online detector reported."""
    fits, table, online = {}, [], []
    for n in NS:
        d, s = s1_modes(eng, n)
        fit_dir, e = window_fit(eng, n)
        fits[n] = e
        table.append(
            f"| {n} | {pm(e['t0'], e['t0_err'], '.4f', '.1g')} | {pm(e['p'], e['p_err'], '.3f', '.2g')} | "
            f"{pm(e['r'], e['r_err'], '.3f', '.2g')} | {num(e['x0'], '.3f')} |"
        )
        b = s["blowup"]
        online.append(
            f"| {n} | {num(s['t_final'], '.3f')} | {num(s['phi_max'], '.3g')} | "
            f"{pm(b['t0'], b['t0_err'], '.4f', '.1g')} | {pm(b['p'], b['p_err'], '.2f', '.1g')} |"
        )
        if n == 1024:
            out.image(fit_dir / "blowup.png", "img/blowup_s1_modes.png")
    head = "| N | t0 | p | r | x0 |\n|---|---|---|---|---|\n"
    out.keys["blowup.s1_modes.table"] = head + "\n".join(table)
    head = "| N | stopped at t | φ_max at stop | online t0 | online p (last factor-10 rise) |\n|---|---|---|---|---|\n"
    out.keys["blowup.s1_modes.online"] = head + "\n".join(online)
    fine = fits[NS[-1]]
    out.keys["blowup.summary.s1"] = f"p = {pm(fine['p'], fine['p_err'], '.2f', '.1g')} and r = {pm(fine['r'], fine['r_err'], '.2f', '.1g')}"
    out.keys["blowup.s1_modes.linear"] = sci(max(abs(e["t0_linear"] - e["t0"]) for e in fits.values()))
    spread = max(fits[n]["t0"] for n in NS[1:]) - min(fits[n]["t0"] for n in NS[1:])
    out.keys["blowup.summary.t0"] = sci(spread)
    sigmas = min((e["p"] - 1 / 3) / e["p_err"] for e in fits.values())
    out.keys["blowup.s1_modes.sigmas"] = num(int(sigmas), "d")
    d, s = s1_modes(eng, 1024)
    diag = diagnostics(d)
    e = fits[1024]
    out.keys["blowup.s1_modes.mean"] = (
        f"goes from {num(at(diag, 'mass_phi', e['t_first']) / 35.0, '.2f')} to "
        f"{num(at(diag, 'mass_phi', e['t_last']) / 35.0, '.2f')}"
    )
    out.keys["blowup.s1_modes.at39"] = num(at(diag, "phi_max", 3.9), ".3g")
    out.keys["blowup.cons.start"] = f"φ_max = {num(at(diag, 'phi_max', 3.9), '.3g')}"
    e = fits[1024]
    out.keys["blowup.s1_modes.collapse"] = f"p = {num(e['p'], '.3f')} and r = {num(e['r'], '.3f')}"
    w = next(w for w in s["warnings"] if w["kind"] == "negative_unbinding_rate")
    out.keys["blowup.s1_modes.warn"] = f"t = {num(w['t'], '.2f')}"
    # the local exponent on the finest grid: ln(φ_max − mean) against ln(t0 − t), with the
    # online t0, over a low and a high window of the peak
    import numpy as np

    d, s = s1_modes(eng, NS[-1])
    diag = diagnostics(d)
    t0 = s["blowup"]["t0"]
    h = diag["phi_max"] - diag["mass_phi"] / 35.0
    slopes = []
    for lo, hi in ((1.0, 8.0), (30.0, 300.0)):
        m = (h >= lo) & (h <= hi) & (diag["t"] < t0)
        slopes.append(-np.polyfit(np.log(t0 - diag["t"][m]), np.log(h[m]), 1)[0])
    i = int(np.argmax(diag["phi_max"] > 10.0))
    early = fits[NS[-1]]["t0"]
    out.keys["blowup.s1_modes.local"] = (
        f"the fit over 1 ≤ φ_max − φ̄ ≤ 8 puts t0 at {num(early, '.4f')}, but at N = 4096 the run passes that time and "
        f"goes on to t = {num(s['t_final'], '.3f')} (φ_max = {num(s['phi_max'], '.3g')}). Against the online t0 of its "
        f"last factor-10 rise ({num(t0, '.4f')}), the local exponent d ln(φ_max − φ̄) / d ln(t0 − t) is "
        f"{num(slopes[0], '.2f')} over 1–8 and {num(slopes[1], '.2f')} over 30–300. Where φ_max passes 10, "
        f"ε_min = {num(float(diag['eps_min'][i]), '.2f')}"
    )


@recipe(fast=True)
def s1_noise(eng, out):
    """The S1 scene itself (noise, seed 1, N = 512), run on past its movie's end."""
    d, s = eng.run("s1", "time.t_end=7", name="s1_t7")
    fit_dir, fit = eng.blowup(d, "--range", "1,8", name="s1_t7_fit")
    e = fit["estimate"]
    out.keys["blowup.s1.stop"] = f"t = {num(s['t_final'], '.3f')}"
    out.keys["blowup.s1.fit"] = (
        f"t0 = {pm(e['t0'], e['t0_err'], '.4f', '.1g')}, x0 = {num(e['x0'], '.2f')}, "
        f"p = {pm(e['p'], e['p_err'], '.3f', '.2g')} and r = {pm(e['r'], e['r_err'], '.3f', '.2g')}"
    )
    out.image(fit_dir / "blowup.png", "img/blowup_s1_noise.png")


@recipe(fast=True)
def s2(eng, out):
    _, s = eng.run("s2")
    b = s["blowup"]
    out.keys["blowup.summary.s2"] = f"p = {pm(b['p'], b['p_err'], '.2f', '.1g')}"


@recipe(fast=True)
def exponential(eng, out):
    """S1 modes with exponential unbinding, to t = 12."""
    runs = {n: eng.run("s1_modes", f"domain.n={n}", 'params.unbinding="exponential"', "time.t_end=12",
                       name=f"s1_modes_exp_{n}") for n in (512, 1024, 2048)}
    d, s = runs[2048]
    diag = diagnostics(d)
    import numpy as np

    t, u = diag["t"], diag["phi_max"]
    first = np.flatnonzero((t > 5) & (t < 8))
    i = first[np.argmax(u[first])]
    second = np.flatnonzero((t > 8) & (t < 11))
    j = second[np.argmax(u[second])]
    out.keys["blowup.exp.bursts"] = (
        f"φ_max rises to {num(u[i], '.2g')} near t = {num(t[i], '.1f')}, relaxes, and bursts again "
        f"({num(u[j], '.3g')} at t ≈ {num(t[j], '.1f')})"
    )
    out.keys["blowup.exp.fine"] = (
        f"the run reaches t = {num(s['t_final'], '.0f')} {'resolved' if s['status'] == 'completed' else s['status']}, "
        f"with φ_max = {num(s['phi_max'], '.2f')} at the end"
    )
    out.keys["blowup.exp.stops"] = f"t = {num(runs[512][1]['t_final'], '.2f')} and {num(runs[1024][1]['t_final'], '.2f')}"


def conservative_runs(eng, n, *extra, name, ok=(0, 4, 5)):
    """A segregated S1 state (the modes at t = 3.9) continued with turnover off and χ‴ = 0."""
    d1, _ = eng.run("s1_modes", f"domain.n={n}", "time.t_end=3.9", name=f"s1_modes_{n}_t3.9")
    return eng.run("s1_modes", f"domain.n={n}", "params.turnover=false", "params.chi3=0.0",
                   "initial.kind=file", f"initial.path={d1}/run.h5", "time.t_end=30", *extra, name=name, ok=ok)


@recipe()
def conservative(eng, out):
    """η = 1: a travelling spike that sweeps up mass, with no finite t0."""
    import numpy as np

    runs = {n: conservative_runs(eng, n, name=f"conservative_{n}") for n in (1024, 2048, 4096)}
    d, s = runs[4096]
    rho, phi, width = [], [], []
    for t in (0.0, 1.4, 2.55):
        ts, x, r = snapshot(d, "rho", t)
        _, _, p = snapshot(d, "phi", t)
        rho.append(num(r.max(), ".3g"))
        phi.append(num(p.max(), ".3g"))
        width.append(num(fwhm(x, p), ".2g"))
    out.keys["blowup.cons.seq"] = "\n".join([
        f"* ρ_max goes {' → '.join(rho)} at t = 0, 1.4 and 2.55 (snapshots, N = 4096);",
        f"* φ_max goes {' → '.join(phi)};",
        f"* the FWHM of φ above its mean goes {' → '.join(width)}.",
    ])
    diag = diagnostics(d)
    out.keys["blowup.cons.rho253"] = f"ρ_max = {num(at(diag, 'rho_max', 2.53), '.4g')}"
    t, x = diag["t"], np.unwrap(diag["x_phi_max"] * 2 * np.pi / 35.0) * 35.0 / (2 * np.pi)
    speeds = []
    for a, b in ((0.3, 0.6), (2.0, 2.5)):
        m = (t > a) & (t < b)
        speeds.append(-np.polyfit(t[m], x[m], 1)[0])
    i = int(np.argmax(t > 0.3))
    out.keys["blowup.cons.motion"] = (
        f"a new peak forms at x ≈ {num(diag['x_phi_max'][i], '.0f')} and travels left, speeding up from "
        f"{num(speeds[0], '.2g')} (t = 0.3–0.6) to {num(speeds[1], '.2g')} (t = 2.0–2.5)"
    )
    worst = {"phi_max": 0.0, "eps_min": 0.0}
    for n in (1024, 2048):
        o = diagnostics(runs[n][0])
        m = o["t"] <= 1.2
        for k in worst:
            ref = np.interp(o["t"][m], t, diag[k])
            worst[k] = max(worst[k], float(np.max(abs(o[k][m] - ref) / abs(ref))))
    out.keys["blowup.cons.agree"] = (
        f"φ_max and ε_min at N = 1024 and 2048 agree with N = 4096 to {sci(worst['phi_max'])} and "
        f"{sci(worst['eps_min'])} (relative) up to t = 1.2"
    )
    ends = ", ".join(num(runs[n][1]["t_final"], ".2f") for n in (1024, 2048)) + f" and {num(s['t_final'], '.2f')}"
    status = sorted({runs[n][1]["status"] for n in runs})
    out.keys["blowup.cons.stops"] = f"t = {ends} for N = 1024, 2048 and 4096 (status {', '.join(status)})"
    _, s = eng.run("s1_modes", "params.turnover=false", "params.chi3=0.0", 'initial.kind="tanh_domain"',
                   "initial.amp=1.0", "time.t_end=50", name="tanh_domain")
    out.keys["blowup.cons.tanh"] = f"φ_max = {num(s['phi_max'], '.2f')} at t = {num(s['t_final'], '.0f')}"


@recipe(fast=True)
def conservative_inviscid(eng, out):
    """η = 0: the local well-posedness check stops the run; allowed on, it breaks down at the grid."""
    refused = {n: conservative_runs(eng, n, "params.eta=0.0", name=f"conservative_eta0_{n}", ok=(3,))[1] for n in (1024, 2048, 4096)}
    allowed = {n: conservative_runs(eng, n, "params.eta=0.0", "allow_ill_posed=true",
                                    name=f"conservative_eta0_allowed_{n}")[1] for n in (1024, 2048, 4096)}
    import re

    s = refused[4096]
    lam = float(re.search(r"real part ([0-9.e+-]+)", s["reason"]).group(1))
    out.keys["blowup.cons0.refused"] = (
        f"status `{s['status']}` at t = {sci(s['t_final'], 2)} (after {num(s['steps'], 'd')} step), "
        f"the local principal symbol having an eigenvalue with real part {num(lam, '.3g')} at x = "
        f"{num(float(re.search(r'x = ([0-9.]+)', s['reason']).group(1)), '.2f')}"
    )
    out.keys["blowup.cons0.allowed"] = (
        "t = " + ", ".join(sci(allowed[n]["t_final"], 3) for n in (1024, 2048)) +
        f" and {sci(allowed[4096]['t_final'], 3)} for N = 1024, 2048 and 4096 "
        f"(status {', '.join(sorted({a['status'] for a in allowed.values()}))})"
    )


# --- the moving mesh: S1 followed past where uniform grids stop -------------------------------

L_S1 = 35.0
MOVING_NS = (250, 500, 1000)


def _frames(run_dir):
    """(t, nodes per snapshot or None, {field: snapshots}) of a run file."""
    import h5py
    import numpy as np

    with h5py.File(Path(run_dir) / "run.h5", "r") as f:
        t = np.asarray(f["t"])
        nodes = np.asarray(f["mesh/x"]) if "mesh" in f else None
        x = np.asarray(f["x"])
        fields = {k: np.asarray(v) for k, v in f["fields"].items()}
    if nodes is None:
        nodes = np.broadcast_to(x, (len(t), len(x)))
    return t, nodes, fields


def _extreme(x, u, sign, spectral):
    """(value, position) of the extreme of sign·u: on a uniform spectral grid the Fourier
    interpolant around the extreme node, on moving nodes the quartic through the five nodes
    around it (node values alone miss a narrow peak between nodes by ~(h/w)²)."""
    import numpy as np

    n = len(u)
    k = int(np.argmax(sign * u))
    if spectral:
        c = np.fft.rfft(u) / n
        m = np.arange(len(c))
        w = np.where((m == 0) | (m == n // 2), 1.0, 2.0) * c
        h = L_S1 / n
        xs = x[k] + np.linspace(-2 * h, 2 * h, 801)
        vals = np.real(np.exp(2j * np.pi * np.outer(xs, m) / L_S1) @ w)
    else:
        idx = [(k + d) % n for d in range(-2, 3)]
        px = np.array([x[i] + (L_S1 if k + d >= n else -L_S1 if k + d < 0 else 0.0)
                       for i, d in zip(idx, range(-2, 3))])
        coef = np.polyfit(px - px[2], u[idx], 4)
        xs = np.linspace(px[1], px[3], 801)
        vals = np.polyval(coef, xs - px[2])
    j = int(np.argmax(sign * vals))
    return float(vals[j]), float(xs[j] % L_S1)


def _moving(eng, n, t_end, tol, every, name):
    return eng.run("s1_modes", "space.method=moving", f"domain.n={n}", f"time.tol={tol}",
                   f"time.t_end={t_end}", f"output.every={every}", "blowup.enabled=false", name=name)


def _spectral(eng, n, t_end, every, name):
    return eng.run("s1_modes", f"domain.n={n}", "time.tol=1e-10", f"time.t_end={t_end}",
                   f"output.every={every}", "blowup.enabled=false", name=name)


def _at(run_dir, t, spectral):
    """φ_max, its x, ε_min and its x at the snapshot at time t."""
    import numpy as np

    ts, nodes, f = _frames(run_dir)
    i = int(np.argmin(abs(ts - t)))
    assert abs(ts[i] - t) < 1e-9, (run_dir, t, ts[i])
    p, xp = _extreme(nodes[i], f["phi"][i], 1.0, spectral)
    e, xe = _extreme(nodes[i], f["eps"][i], -1.0, spectral)
    return p, xp, e, xe


@recipe()
def moving_agreement(eng, out):
    """The moving mesh against the spectral stepper at N = 4096 where both resolve S1."""
    ref, _ = _spectral(eng, 4096, 4.03, 0.01, "s1_modes_ref4096")
    times = (3.0, 4.0, 4.03)
    want = {t: _at(ref, t, True) for t in times}
    rows = []
    for n in MOVING_NS:
        d, s = _moving(eng, n, 4.03, 1e-9, 0.01, f"s1_modes_moving_{n}")
        errs = []
        for t in times:
            p, _, e, _ = _at(d, t, False)
            errs.append(f"{sci(abs(p / want[t][0] - 1))} / {sci(abs(e / want[t][2] - 1))}")
        rows.append(f"| {n} | " + " | ".join(errs) + f" | {num(s['steps'], 'd')} | {wall(s['wall_seconds'], '.1f')} |")
    head = "| nodes | t = 3 | t = 4 | t = 4.03 | steps | seconds |\n|---|---|---|---|---|---|\n"
    out.keys["blowup.moving.agree"] = head + "\n".join(rows)
    # the window fit and the collapse on the moving nodes (the re-analysis reads /mesh/x)
    fit_dir, fit = eng.blowup(d, "--range", "1,8", name=f"s1_modes_moving_{MOVING_NS[-1]}_fit")
    e = fit["estimate"]
    out.keys["blowup.moving.fit"] = (
        f"t0 = {pm(e['t0'], e['t0_err'], '.4f', '.1g')}, p = {pm(e['p'], e['p_err'], '.3f', '.2g')} "
        f"and r = {pm(e['r'], e['r_err'], '.3f', '.2g')}"
    )
    out.image(fit_dir / "blowup.png", "img/blowup_s1_moving.png")
    out.keys["blowup.moving.ref"] = (
        f"φ_max = {num(want[4.03][0], '.6f')} and ε_min = {num(want[4.03][2], '.6f')} at t = 4.03"
    )


@recipe()
def moving_depth(eng, out):
    """Past t = 4.035: the peak leaves the strain minimum and travels (moving N = 500, 1000
    against the spectral stepper at N = 8192, which still resolves it to t = 4.045)."""
    ref, _ = _spectral(eng, 8192, 4.045, 0.0025, "s1_modes_ref8192")
    runs = {n: _moving(eng, n, 4.05, 1e-8, 0.0025, f"s1_modes_moving_deep_{n}") for n in (500, 1000)}
    rows = []
    for t in (4.035, 4.04, 4.045, 4.05):
        cells = []
        for key in ("ref", 500, 1000):
            if key == "ref" and t > 4.045:
                cells.append("—")
                continue
            d = ref if key == "ref" else runs[key][0]
            p, xp, e, xe = _at(d, t, key == "ref")
            cells.append(f"{num(p, '.4g')} at {num(xp, '.4f')}; {num(e, '.4g')} at {num(xe, '.4f')}")
        rows.append(f"| {num(t, '.3f')} | " + " | ".join(cells) + " |")
    head = ("| t | spectral N = 8192 | moving 500 | moving 1000 |\n|---|---|---|---|\n")
    out.keys["blowup.moving.depth"] = head + "\n".join(rows)
    d, s = runs[1000]
    out.keys["blowup.moving.cost"] = (
        f"{num(s['steps'], 'd')} steps in {wall(s['wall_seconds'], '.0f')} s"
    )


@recipe(fast=True)
def moving_handoff(eng, out):
    """An adaptive run that outgrows n_max = 512, with and without the hand-off."""
    base = ("domain.n=128", "domain.adaptive=true", "domain.n_max=512", "time.t_end=4.03")
    _, stop = eng.run("s1_modes", *base, name="s1_modes_adaptive_512")
    _, moved = eng.run("s1_modes", *base, "domain.outgrow=moving", name="s1_modes_handoff_512")
    ref, _ = _spectral(eng, 4096, 4.03, 0.01, "s1_modes_ref4096")
    want = _at(ref, 4.03, True)[0]
    w = next(w for w in moved["warnings"] if w["kind"] == "handoff")
    out.keys["blowup.handoff"] = (
        f"stops with status `{stop['status']}` at t = {num(stop['t_final'], '.4f')}; with "
        f"`domain.outgrow = \"moving\"` the same run hands over at t = {num(w['t'], '.4f')} to "
        f"{num(w['nodes'], 'd')} moving nodes and reaches t = 4.03 ({wall(moved['wall_seconds'], '.1f')} s in all), "
        f"its φ_max there within {sci(abs(moved['phi_max'] / want - 1))} of the spectral stepper's at N = 4096"
    )
