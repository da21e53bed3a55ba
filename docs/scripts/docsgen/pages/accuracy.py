"""docs/accuracy.md: the error-against-cost ladders of `stresslet convergence`."""

import json
import re

from ..engine import test_output
from ..recipes import recipe
from ..values import num, sci, wall

TRAVELLING = ("domain.n=512", "initial.kind=modes",
              'initial.modes=[{field="phi",n=5,amp=0.1,phase=0.0},{field="phi",n=6,amp=0.05,phase=1.0}]')


def ladder(eng, scene, sets, t_end, name):
    args = ["convergence", scene]
    for s in sets:
        args += ["--set", s]
    d, _ = eng.tool([*args, "--t-end", str(t_end)], name)
    res = json.loads((d / "convergence.json").read_text())
    runs = {(r["method"], r["n"], r["time"]): r for r in res["runs"]}
    return d, res, runs


def table(runs, rows):
    out = ["| method | n | time scheme | steps | wall time (s) | relative L2 error |", "|---|---|---|---|---|---|"]
    for key in rows:
        r = runs[key]
        out.append(f"| {key[0]} | {key[1]} | {key[2]} | {r['steps']} | {wall(r['wall_seconds'], '.4f')} | "
                   f"{num(r['error'], '.2e').replace('e-0', 'e-')} |")
    return "\n".join(out)


def reference(res):
    return f"spectral n = {res['n_ref']}, ARK4 tol 1e-11 (check difference {sci(res['reference_uncertainty'], 2)})."


def fv_ratios(runs, ns):
    errs = [runs[("fv", n, "ark4 tol=1e-6")]["error"] for n in ns]
    r = [a / b for a, b in zip(errs, errs[1:])]
    return min(r), max(r)


S1_ROWS = [("spectral", 32, "ark4 tol=1e-3"), ("spectral", 64, "ark4 tol=1e-3"), ("spectral", 64, "ark4 tol=1e-5"),
           ("spectral", 64, "ark4 tol=1e-7"), ("spectral", 128, "ark4 tol=1e-7"), ("spectral", 128, "ark4 tol=1e-9"),
           ("spectral", 512, "ark4 tol=1e-5"), ("spectral", 512, "ark4 tol=1e-9"), ("spectral", 512, "sbdf2 dt=1e-2"),
           ("spectral", 512, "sbdf2 dt=1e-3")] + [("fv", n, "ark4 tol=1e-6") for n in (128, 256, 512, 1024, 2048)]


@recipe(fast=True)
def s1(eng, out):
    d, res, runs = ladder(eng, "s1_modes", (), 3, "s1_modes-convergence")
    out.image(d / "convergence.png", "img/convergence_s1.png")
    out.keys["accuracy.s1.reference"] = reference(res)
    out.keys["accuracy.s1.table"] = table(runs, S1_ROWS)
    out.keys["accuracy.s1.count"] = f"all {num(len(res['runs']), 'd')} runs"
    lo, hi = fv_ratios(runs, (128, 256, 512, 1024, 2048))
    out.keys["accuracy.s1.fv"] = f"{num(lo, '.1f')}–{num(hi, '.1f')}×"
    fv, sp = runs[("fv", 512, "ark4 tol=1e-6")], runs[("spectral", 64, "ark4 tol=1e-5")]
    out.keys["accuracy.s1.cost"] = (
        f"at equal error ({sci(fv['error'])}), FV n = 512 costs {wall(fv['wall_seconds'] * 1e3, '.2g')} ms against "
        f"{wall(sp['wall_seconds'] * 1e3, '.2g')} ms for spectral n = 64 at tol 1e-5 (error {sci(sp['error'])})"
    )
    # the choice table: (row label, run, cost text)
    picks = {
        "fast": ("spectral", 32, "ark4 tol=1e-3"),
        "default": ("spectral", 64, "ark4 tol=1e-5"),
        "reference": ("spectral", 128, "ark4 tol=1e-9"),
        "fv": ("fv", 512, "ark4 tol=1e-6"),
        "dedalus": ("spectral", 512, "sbdf2 dt=1e-3"),
    }
    for label, key in picks.items():
        r = runs[key]
        ms = r["wall_seconds"] * 1e3
        where = f" (n = {key[1]})" if label != "dedalus" else ""
        out.keys[f"accuracy.choice.{label}"] = f"{wall(ms, '.2g')} ms{where} | {sci(r['error'])}"


TRAVELLING_ROWS = [("spectral", 32, "ark4 tol=1e-7"), ("spectral", 64, "ark4 tol=1e-5"), ("spectral", 64, "ark4 tol=1e-7"),
                   ("spectral", 64, "ark4 tol=1e-9"), ("spectral", 128, "ark4 tol=1e-9"), ("spectral", 512, "ark4 tol=1e-7"),
                   ("spectral", 512, "sbdf2 dt=1e-2"), ("spectral", 512, "sbdf2 dt=1e-3")] + \
                  [("fv", n, "ark4 tol=1e-6") for n in (256, 512, 1024, 2048)]


@recipe(fast=True)
def travelling(eng, out):
    d, res, runs = ladder(eng, "travelling", TRAVELLING, 50, "travelling-convergence")
    out.image(d / "convergence.png", "img/convergence_travelling.png")
    out.keys["accuracy.travelling.reference"] = reference(res)
    out.keys["accuracy.travelling.table"] = table(runs, TRAVELLING_ROWS)
    out.keys["accuracy.travelling.n32"] = f"{num(runs[('spectral', 32, 'ark4 tol=1e-7')]['error'] * 100, '.0f')} %"
    ratios = [runs[("spectral", n, f"ark4 tol={t}")]["error"] / float(t)
              for n, t in ((64, "1e-5"), (64, "1e-7"), (512, "1e-7"))]
    out.keys["accuracy.travelling.tol"] = f"{num(min(ratios), '.0f')}–{num(max(ratios), '.0f')} × tol"
    lo, hi = fv_ratios(runs, (256, 512, 1024, 2048))
    out.keys["accuracy.travelling.fv"] = f"×{num(lo, '.1f')}–{num(hi, '.1f')} per doubling"
    a, b = runs[("spectral", 512, "sbdf2 dt=1e-2")], runs[("spectral", 512, "sbdf2 dt=1e-3")]
    ark = runs[("spectral", 512, "ark4 tol=1e-7")]
    out.keys["accuracy.travelling.sbdf2"] = (
        f"error ÷{num(a['error'] / b['error'], '.0f')} for dt ÷10). At dt = 1e-3 it costs "
        f"{wall(b['wall_seconds'] / ark['wall_seconds'], '.2g')}× ARK4 tol 1e-7 at n = 512"
    )


# the stalled Fig. 1c point: B = 4, ζ_avg = 3.65, exponential unbinding, seed 3
POINT = ("params.B=4", "params.zeta_avg=3.65", 'params.unbinding="exponential"', 'initial.kind="noise"',
         "initial.seed=3", "domain.n=128", "domain.adaptive=true", "domain.n_max=1024", "output.every=0.5")


def floats(text):
    return [float(v) for v in re.findall(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)]


@recipe(fast=True)
def turnover_tests(eng, out):
    """The order of the split and the stiff state, as the turnover tests print them."""
    text = test_output(eng, "integration", "turnover")
    m = re.search(r"split: dt \[([^\]]*)\] -> errors \[([^\]]*)\], orders \[([^\]]*)\]", text)
    dts, errs, orders = (floats(g) for g in m.groups())
    out.keys["accuracy.turnover.order"] = "\n".join([
        "| dt | " + " | ".join(num(d, "g") for d in dts) + " |",
        "|---" * (len(dts) + 1) + "|",
        "| error against explicit dt = 0.0025 | " + " | ".join(sci(e, 2) for e in errs) + " |",
    ])
    out.keys["accuracy.turnover.orders"] = " and ".join(num(o, ".2f") for o in orders)
    m = re.search(r"stiff state, split: tol 1e-7 -> \(([^)]*)\), tol 1e-10 -> \(([^)]*)\); explicit: tol 1e-7 -> \(([^)]*)\)",
                  text)
    (e7, s7), (e10, s10), (ex, sx) = (floats(g) for g in m.groups())
    out.keys["accuracy.turnover.stiff"] = "\n".join([
        "| turnover, tol | steps | error |",
        "|---|---|---|",
        f"| explicit, 1e-7 | {num(int(sx), 'd')} | {sci(ex, 2)} |",
        f"| split, 1e-7 | {num(int(s7), 'd')} | {sci(e7, 2)} |",
        f"| split, 1e-10 | {num(int(s10), 'd')} | {sci(e10, 2)} |",
    ])
    out.keys["accuracy.turnover.undercount"] = f"{num(e7 / 1e-7, '.0f')}-fold"


@recipe(fast=True)
def turnover_smooth(eng, out):
    """Both treatments at two tolerances to t = 20, against explicit at tol 1e-9."""
    from ..series import _h5

    h5py, np = _h5()
    ref, _ = eng.run("s3", *POINT, "time.t_end=20", "time.tol=1e-9", name="turnover_ref20")
    with h5py.File(ref / "run.h5", "r") as f:
        r = {k: np.asarray(f["final"][k]) for k in f["final"]}
    rows = ["| turnover, tol | steps | rhs evaluations | wall | max error |", "|---|---|---|---|---|"]
    res = {}
    for tv in ("explicit", "split"):
        for tol in ("1e-6", "1e-8"):
            d, s = eng.run("s3", *POINT, "time.t_end=20", f"time.tol={tol}", f'time.turnover="{tv}"',
                           name=f"turnover_{tv}_{tol}")
            with h5py.File(d / "run.h5", "r") as f:
                err = max(float(np.max(np.abs(np.asarray(f["final"][k]) - r[k]))) for k in r)
            res[(tv, tol)] = (s, err)
            sp = lambda v: num(v, "d")
            rows.append(f"| {tv}, {tol} | {sp(s['steps'])} | {sp(s['rhs_evals'])} | {wall(s['wall_seconds'], '.2f')} s | "
                        f"{sci(err, 2)} |")
    out.keys["accuracy.turnover.smooth"] = "\n".join(rows)
    cost = [res[("split", t)][0]["wall_seconds"] / res[("explicit", t)][0]["wall_seconds"] for t in ("1e-6", "1e-8")]
    rhs = [res[("split", t)][0]["rhs_evals"] / res[("explicit", t)][0]["rhs_evals"] for t in ("1e-6", "1e-8")]
    gain = [res[("explicit", t)][1] / res[("split", t)][1] for t in ("1e-6", "1e-8")]
    out.keys["accuracy.turnover.trade"] = (
        f"the split costs {wall(min(cost), '.0f')}–{wall(max(cost), '.0f')}× the wall time of explicit "
        f"({num(min(rhs), '.0f')}–{num(max(rhs), '.0f')}× the right-hand sides), for a "
        f"{num(min(gain), '.0f')}–{num(max(gain), '.0f')}× smaller error"
    )


@recipe()
def turnover_stalled(eng, out):
    """The stalled run itself, to t = 1000: explicit stalls, split goes on."""
    _, ex = eng.run("s3", *POINT, "time.t_end=1000", 'time.turnover="explicit"', name="turnover_full_explicit")
    _, sp = eng.run("s3", *POINT, "time.t_end=1000", 'time.turnover="split"', name="turnover_full_split")
    out.keys["accuracy.turnover.stalled"] = (
        f"stops as `{ex['status']}` at t = {num(ex['t_final'], '.1f')} after {wall(ex['wall_seconds'], '.0f')} s: "
        f"{num(ex['steps'], 'd')} steps"
    )
    m = re.search(r"last (\d+) steps advanced t by (\S+) \(dt = (\S+) at t = (\S+)\).*?largest local turnover rate is "
                  r"(\S+) at x = (\S+) and rate × dt = ([0-9.]+)", ex["reason"])
    steps, span, dt, t, rate, x, prod = m.groups()
    out.keys["phases.threshold.crawl"] = (
        f"with φ_max = {num(ex['phi_max'], '.3g')} and ε_min = {num(ex['eps_min'], '.3g')} it stops as `{ex['status']}` at "
        f"t = {num(float(t), '.1f')}, saying that its last {steps} steps advanced t by {num(float(span), '.3g')} "
        f"(dt = {sci(float(dt), 2)}) and that the largest local turnover rate, {sci(float(rate), 2)} at "
        f"x = {num(float(x.rstrip(';,')), '.2f')}, times the step is {num(float(prod), '.2f')}: the explicit part of ARK4 is "
        f"at its stability bound"
    )
    out.keys["accuracy.turnover.split"] = (
        f"At t = {num(sp['t_final'], '.2f')} ({wall(sp['wall_seconds'], '.0f')} s, "
        f"{num(sp['steps'], 'd')} steps) it stops as `{sp['status']}` at n_max = 1024: "
        f"φ_max = {num(sp['phi_max'], '.2g')}, ε_min = {num(sp['eps_min'], '.2g')}"
    )


def wave(d, length=35.0, window=10.0):
    """(mode, wavelength, speed, φ_max range over the second half) of a run's final pattern:
    the strongest Fourier mode of φ over the last `window` time units, its speed from the
    drift of its phase, and the range of the per-step φ_max over t ≥ t_final / 2."""
    from ..series import _h5, diagnostics

    h5py, np = _h5()
    with h5py.File(d / "run.h5", "r") as f:
        t = np.asarray(f["t"])
        phi = np.asarray(f["fields"]["phi"])
    keep = t >= t[-1] - window
    c = np.fft.rfft(phi[keep], axis=1)
    m = int(np.argmax(np.abs(c[:, 1:]).mean(axis=0))) + 1
    phase = np.unwrap(np.angle(c[:, m]))
    omega = np.polyfit(t[keep], phase, 1)[0]
    k = 2 * np.pi * m / length
    diag = diagnostics(d)
    late = diag["t"] >= diag["t"][-1] / 2
    return m, length / m, -omega / k, float(diag["phi_max"][late].min()), float(diag["phi_max"][late].max())


PAPER = ("params.eta=0.0", "allow_ill_posed=true", 'time.scheme="sbdf2"', "time.dt=0.001", "time.t_end=50", "time.max_steps=1e6",
         "output.every=0.1")


@recipe()
def paper_procedure(eng, out):
    """S3 at η = 0 with the paper's first-order upwind finite differences, and other schemes."""
    rows = ["| scheme | dx | what the run does to t = 50 |", "|---|---|---|"]
    results = []
    cases = [("FV upwind (paper)", 'space.limiter="upwind"', "fv", 176), ("FV upwind", 'space.limiter="upwind"', "fv", 350),
             ("FV upwind", 'space.limiter="upwind"', "fv", 700), ("FV MUSCL (van Leer)", 'space.limiter="vanleer"', "fv", 176),
             ("FV MUSCL (van Leer)", 'space.limiter="vanleer"', "fv", 350), ("FV MUSCL (van Leer)", 'space.limiter="vanleer"', "fv", 700),
             ("spectral", None, "spectral", 176)]
    for label, limiter, method, n in cases:
        sets = [*PAPER, f'space.method="{method}"', f"domain.n={n}"] + ([limiter] if limiter else [])
        d, s = eng.run("s3", *sets, ok=(0, 3, 4, 5, 6), name=f"s3_paper_{method}_{(limiter or '').split('=')[-1].strip(chr(34))}_{n}")
        dx = num(35.0 / n, ".2g")
        if s["status"] == "completed":
            m, lam, c, lo, hi = wave(d)
            what = (f"completes: a wave of mode {m} (wavelength {num(lam, '.2g')}) travels at "
                    f"{'+' if c > 0 else ''}{num(c, '.2f')}; φ_max is {num(lo, '.2f')}–{num(hi, '.2f')}")
        else:
            what = f"`{s['status']}` at t = {num(s['t_final'], '.3g')}"
        rows.append(f"| {label} | {dx} | {what} |")
        results.append((label, n, s))
    out.keys["accuracy.paper.table"] = "\n".join(rows)
    first = results[0][2]["locally_ill_posed"]
    out.keys["accuracy.paper.local"] = f"Re λ = {num(first['max_re_eigenvalue'], '.2f')} at t = {num(first['t'], 'g')}"
    done = [f"{label} at dx = {num(35.0 / n, '.2g')}" for label, n, s in results if s["status"] == "completed"]
    upwind = [(n, s) for label, n, s in results if label.startswith("FV upwind")]
    out.keys["accuracy.paper.summary"] = (
        f"Of the seven runs {'only ' if len(done) == 1 else ''}{num(len(done), 'd')} "
        f"{'reaches' if len(done) == 1 else 'reach'} t = 50 "
        f"({', '.join(done) or 'none'}). Halving dx with the paper's scheme ends the run as "
        + " and ".join(f"`{s['status']}` at t = {num(s['t_final'], '.3g')} (dx = {num(35.0 / n, '.2g')})" for n, s in upwind[1:])
    )


@recipe(fast=True)
def paper_one_mode(eng, out):
    """The same procedure from one smooth mode: sooner on the finer grid at η = 0."""
    text = test_output(eng, "integration", "s3_at_eta_zero_with_the_papers_upwind_scheme")
    m = re.search(r"paper procedure, one mode: eta = 0 loses resolution at t = (\S+) \(dx = 0.2\) and (\S+) "
                  r"\(dx = 0.1\); eta = 1: phi_max (\S+) and (\S+)", text)
    a, b, c, d = (float(g) for g in m.groups())
    out.keys["accuracy.paper.one_mode"] = (
        f"lose resolution at t = {num(a, '.3f')} (dx = 0.2) and t = {num(b, '.3f')} (dx = 0.1)"
    )
    out.keys["accuracy.paper.eta1"] = f"{sci(abs(c - d) / abs(d), 1)} in φ_max"


@recipe(fast=True)
def extremes(eng, out):
    """Stiff elasticity, N = 16384, sharp fronts and η → 0, as their tests print them; S1 run
    into its singularity with both methods through the CLI."""
    text = test_output(eng, "integration", "stiff_elasticity_b_1000")
    found = dict((m, (float(a), float(b), float(c), int(n))) for m, a, b, c, n in re.findall(
        r"stiff elasticity, (\w+): fastest eigenvalue (\S+), decay (\S+) vs (\S+), (\d+) steps", text))
    out.keys["accuracy.extremes.stiff"] = (
        f"The fast eigenvalue of mode 3 is {num(found['spectral'][0], '.0f')}. A mode along the slowest eigenvector "
        f"decays at its linear rate to {sci(max(abs(b - c) / abs(c) for _, b, c, _ in found.values()), 1)} relative, "
        f"with both methods, in {num(max(n for *_, n in found.values()), 'd')} steps or fewer to t = 3"
    )
    text = test_output(eng, "integration", "n_16384_on_l_35")
    e = dict((m, float(v)) for m, v in re.findall(r"n = 16384, (\w+): relative difference (\S+)", text))
    out.keys["accuracy.extremes.fine.spectral"] = f"to {sci(e['spectral'], 1)}"
    out.keys["accuracy.extremes.fine.fv"] = f"to {sci(e['fv'], 1)}"
    text = test_output(eng, "integration", "sharp_fronts_at_small_diffusion")
    m = re.search(r"sharp fronts: fv to t = 2: species min (\S+), at most (\d+) extrema; spectral at t = 0.2: "
                  r"species min (\S+), (\d+) extrema", text)
    fv_min, fv_ext, sp_min, sp_ext = float(m.group(1)), int(m.group(2)), float(m.group(3)), int(m.group(4))
    out.keys["accuracy.extremes.fronts"] = (
        f"FV keeps both species ≥ {sci(fv_min, 1) if fv_min < 0 else num(0, 'd')} with at most {num(fv_ext, 'd')} local "
        f"extrema. On the same grid the spectral representation rings: by t = 0.2 a species reaches "
        f"{num(sp_min, '.2g')} and there are {num(sp_ext, 'd')} extrema"
    )
    text = test_output(eng, "integration", "fv_with_eta_zero_converges")
    m = re.search(r"fv eta -> 0: relative difference to eta = 0 at t = 2: eta = 1e-3 -> (\S+), 1e-2 -> (\S+)", text)
    out.keys["accuracy.extremes.eta0"] = f"{sci(float(m.group(1)), 2)} at η = 1e-3 and {sci(float(m.group(2)), 2)} at η = 1e-2"
    ends = []
    for n in (128, 256, 512):
        _, s = eng.run("s1_modes", "params.eta=0.0", "allow_ill_posed=true", f"domain.n={n}", "time.t_end=3.0",
                       name=f"s1_modes_eta0_allowed_{n}")
        ends.append(s)
    statuses = sorted({s["status"] for s in ends})
    out.keys["accuracy.extremes.eta0_allowed"] = (
        "allowed to go on, the spectral runs stop as " + "/".join(f"`{x}`" for x in statuses) + " at t = "
        + ", ".join(num(s["t_final"], ".2f") for s in ends[:-1]) + f" and {num(ends[-1]['t_final'], '.2f')} for n = 128, "
        "256 and 512: sooner on the finer grid"
    )
    d = {}
    for method in ("spectral", "fv"):
        _, s = eng.run("s1_modes", f'space.method="{method}"', name=f"s1_modes_{method}_blowup")
        d[method] = s
    b = [d[m]["blowup"] for m in ("spectral", "fv")]
    out.keys["accuracy.extremes.singularity"] = (
        f"spectral gives t0 = {num(b[0]['t0'], '.3f')}, x0 = {num(b[0]['x0'], '.2f')}, p = {num(b[0]['p'], '.2f')} "
        f"(status `{d['spectral']['status']}`); FV t0 = {num(b[1]['t0'], '.3f')}, x0 = {num(b[1]['x0'], '.2f')}, "
        f"p = {num(b[1]['p'], '.2f')} (`{d['fv']['status']}`)"
    )


@recipe()
def long_oscillatory(eng, out):
    """The travelling scene to t = 10⁴ at n = 256: bounded, its speed constant."""
    from ..series import _h5

    h5py, np = _h5()
    d, s = eng.run("travelling", "time.t_end=10000", "output.every=1.0", name="travelling_10000")
    with h5py.File(d / "run.h5", "r") as f:
        t = np.asarray(f["t"])
        phi = np.asarray(f["fields"]["phi"])
    c = np.fft.rfft(phi, axis=1)[:, 5] / phi.shape[1]
    speeds, amps = [], []
    for a, b in ((5000, 7500), (7500, 10000)):
        m = (t >= a) & (t <= b)
        omega = np.polyfit(t[m], np.unwrap(np.angle(c[m])), 1)[0]
        speeds.append(-omega / (2 * np.pi * 5 / 35.0))
        amps.extend(2 * np.abs(c[m]))
    out.keys["accuracy.extremes.long"] = (
        f"{num(s['steps'], 'd')} steps, {wall(s['wall_seconds'], '.0f')} s. It ends `{s['status']}`; over t = 5000–7500 "
        f"and 7500–10000 the speeds of mode 5 are {num(speeds[0], '.5f')} and {num(speeds[1], '.5f')}, and its "
        f"amplitude is {num(min(amps), '.4f')}–{num(max(amps), '.4f')}"
    )
