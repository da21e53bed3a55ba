"""docs/accuracy.md: the error-against-cost ladders of `stresslet convergence`."""

import json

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
