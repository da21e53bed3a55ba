"""docs/phases.md: the linear diagrams, the converged nonlinear sweeps, the bundled scenes."""

import math
import re
import statistics
import sys
from collections import Counter
from pathlib import Path

from ..recipes import recipe
from ..values import num, wall

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
import phase_grid  # noqa: E402  (docs/scripts/phase_grid.py: the majority table)


def grid_table(d):
    """The majority table of a two-axis sweep, as phase_grid.py prints it."""
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        phase_grid.main(str(d))
    lines = buf.getvalue().splitlines()
    return "\n".join(lines[: lines.index("")])


def counts(points):
    c = Counter(r["class"] for r in points)
    order = [k for k in phase_grid.ORDER if k in c]
    return ", ".join(f"{k} {num(c[k], 'd')}" for k in order), c


def cpu(points):
    return wall(sum(float(r["wall_seconds"]) for r in points), ".0f")


def diagram(eng, out, name, prefix, picture):
    """A two-axis sweep's majority table (key PREFIX.table) and picture; returns its rows and
    the class counts (as text and as a Counter)."""
    d, res = eng.sweep(f"configs/sweeps/{name}.toml")
    out.keys[f"{prefix}.table"] = grid_table(d)
    out.image(d / "phase_diagram.png", f"img/{picture}.png")
    return res, *counts(res["points"])


@recipe()
def fig1c_converged_linear(eng, out):
    res, text, c = diagram(eng, out, "fig1c_converged_linear", "phases.fig1c.linear", "fig1c_converged_linear")
    missing = [k for k in ("failed", "unresolved", "stalled") if k not in c]
    none = [f"`{k}`" for k in missing]
    none = ", ".join(none[:-1]) + f" or {none[-1]}" if len(none) > 1 else "".join(none)
    out.keys["phases.fig1c.linear.runs"] = f"Runs: {text}" + (f"; none {none}" if missing else "")
    out.keys["phases.fig1c.linear.cpu"] = f"{num(len(res['points']), 'd')} runs took {cpu(res['points'])} s of CPU"


@recipe()
def fig1c_converged_exponential(eng, out):
    res, text, c = diagram(eng, out, "fig1c_converged_exponential", "phases.fig1c.exponential",
                           "fig1c_converged_exponential")
    n_max = sorted({r["n_reached"] for r in res["points"] if r["class"] in ("stalled", "unresolved")})
    out.keys["phases.fig1c.exponential.runs"] = f"Runs: {text}" + (
        f"; every stalled and unresolved run had reached n_max = {n_max[0]}" if len(n_max) == 1 else "")
    out.keys["phases.fig1c.exponential.cpu"] = f"the exponential law's {cpu(res['points'])} s"


def span(vals, fmt=".1f"):
    """"a–b" of a list of numbers (one value: "a")."""
    lo, hi = min(vals), max(vals)
    return num(lo, fmt) if f"{lo:{fmt}}" == f"{hi:{fmt}}" else f"{num(lo, fmt)}–{num(hi, fmt)}"


def scene_seed(eng, scene):
    m = re.search(r"(?m)^seed = (\d+)", (eng.root / "configs" / "scenes" / f"{scene}.toml").read_text())
    return int(m.group(1)) if m else 0


def key(r, axes):
    return tuple(round(float(r[a]), 9) for a in axes) + (int(r.get("repeat", 0) or 0),)


@recipe(fast=True)
def linear_pictures(eng, out):
    """The linear-theory diagrams (Fig. 1a, and Fig. 1c's linear phases) and the kymograph."""
    d, _ = eng.sweep("configs/sweeps/fig1a.toml")
    out.image(d / "phase_diagram.png", "img/fig1a_linear.png")
    d, _ = eng.sweep("configs/sweeps/fig1c_linear_theory.toml")
    out.image(d / "phase_diagram.png", "img/fig1c_linear.png")
    d, _ = eng.run("travelling", "time.t_end=1200", name="travelling_1200")
    out.image(eng.plot(d, "--field", "phi", name="travelling_1200_plot"), "img/kymograph_travelling.png")


SPLITS = ["B8", "B7", "B6", "B5", "B4", "B3", "B2"]


@recipe()
def split_reruns(eng, out):
    """The stalled exponential runs of Fig. 1c rerun with the turnover split off."""
    explicit, explicit_res = eng.sweep("configs/sweeps/fig1c_converged_exponential.toml")
    splits = [eng.sweep(f"configs/sweeps/fig1c_exponential_split/{b}.toml", name=f"split_{b}") for b in SPLITS]
    dirs = [d for d, _ in splits]
    import contextlib
    import io
    import runpy

    buf = io.StringIO()
    argv = sys.argv
    try:
        sys.argv = ["split_reruns.py", str(explicit), *map(str, dirs)]
        with contextlib.redirect_stdout(buf):
            runpy.run_path(str(Path(phase_grid.__file__).with_name("split_reruns.py")), run_name="__main__")
    finally:
        sys.argv = argv
    # the cached directories' names carry a hash: the row names the sweep file
    lines = [re.sub(r"\| split_([A-Za-z0-9_]+)-[0-9a-f]{12} ", r"| \1 ", l) for l in buf.getvalue().splitlines()]
    out.keys["phases.split.table"] = "\n".join(lines)
    # run by run: how much later (or sooner) the split run ends than the explicit stall, and
    # the split runs that end otherwise than `unresolved`
    axes = ["params.B", "params.zeta_avg"]
    exp_rows = {key(r, axes): r for r in explicit_res["points"]}
    seed0 = scene_seed(eng, "s3")
    delays, others = {}, []
    for b, (_, res) in zip(SPLITS, splits):
        bval = float(b[1:])
        for r in res["points"]:
            r = dict(r, **{"params.B": str(bval)})
            e = exp_rows.get(key(r, axes))
            if e is None:
                continue
            if e["class"] == "stalled":
                delays.setdefault(bval, []).append(float(r["t_final"]) - float(e["t_final"]))
            if r["class"] != "unresolved":
                seed = seed0 + int(r["repeat"])
                others.append(f"(B = {num(bval, 'g')}, ζ_avg = {num(float(r['params.zeta_avg']), 'g')}, seed {seed}): "
                              f"{describe([r])}, its explicit run `{e['class']}` at t = {num(float(e['t_final']), '.4g')}")
            if bval == 5 and abs(float(r["params.zeta_avg"]) - 4.0) < 1e-9 and e["class"] == "stalled":
                out.keys["phases.split.burst_class"] = describe([r])
    counts_by_b = {b: Counter(r["class"] for r in res["points"]) for b, (_, res) in zip(SPLITS, splits)}
    out.keys["phases.split.b2"] = ", ".join(f"{k} {v}" for k, v in sorted(counts_by_b["B2"].items()))
    out.keys["phases.split.b3"] = ", ".join(f"{k} {v}" for k, v in sorted(counts_by_b["B3"].items()))
    out.keys["phases.split.delays"] = ", ".join(
        f"{span(v, '.1f')} at B = {num(b, 'g')}" for b, v in sorted(delays.items()) if len(v) > 1)
    out.keys["phases.split.others"] = "; ".join(others) if others else "none"


def cell(runs, split_runs):
    """A threshold-table cell: the majority class with its agreement (and how far the stalled
    runs got), the other seeds' classes, and what the split reruns of the stalled ones did."""
    c = Counter(r["class"] for r in runs)
    best = max(c, key=lambda k: (c[k], -phase_grid.ORDER.index(k)))

    def times(cls):
        return span([float(r["t_final"]) for r in runs if r["class"] == cls], ".0f")

    text = f"{best} ({c[best]}/{len(runs)}" + (f", t = {times(best)}" if best == "stalled" else "")
    for cls in sorted(set(c) - {best}):
        text += f"; {cls} ×{c[cls]}" + (f" at t = {times(cls)}" if cls == "stalled" else "")
    text += ")"
    if split_runs:
        cs = Counter(r["class"] for r in split_runs)
        ns = sorted({str(r["n_reached"]) for r in split_runs})
        text += ("; split: " + ", ".join(f"{k} {v}" for k, v in sorted(cs.items())) + f" at n = {', '.join(ns)} "
                 f"(t = {span([float(r['t_final']) for r in split_runs], '.0f')})")
    return text


@recipe()
def threshold(eng, out):
    lin_dir, lin = eng.sweep("configs/sweeps/threshold_converged_linear.toml")
    exp_dir, exp = eng.sweep("configs/sweeps/threshold_converged_exponential.toml")
    _, split = eng.sweep("configs/sweeps/fig1c_exponential_split/threshold_B4.toml", name="split_threshold_B4")
    # the Fig. 1c split reruns at B = 4 are the same runs (parameters and seeds) at 3.75 and 4.0
    _, split_b4 = eng.sweep("configs/sweeps/fig1c_exponential_split/B4.toml", name="split_B4")

    def by(rows):
        out = {}
        for r in rows:
            out.setdefault(round(float(r["params.zeta_avg"]), 9), []).append(r)
        return out

    L, E = by(lin["points"]), by(exp["points"])
    S = by(split["points"] + [r for r in split_b4["points"] if round(float(r["params.zeta_avg"]), 9) in E])
    # the seed that stalls at 3.65 is docs/accuracy.md's turnover run (seed 3), rerun split there
    from .accuracy import POINT
    from ..series import diagnostics

    d, s = eng.run("s3", *POINT, "time.t_end=1000", 'time.turnover="split"', name="turnover_full_split")
    S.setdefault(3.65, []).append({"class": s["status"], "t_final": s["t_final"],
                                    "n_reached": int(diagnostics(d)["n"][-1])})
    rows = ["| ζ_avg | linear law | exponential law |", "|---|---|---|"]
    for z in sorted(L):
        rows.append(f"| {num(z, 'g')} | {cell(L[z], [])} | {cell(E.get(z, []), S.get(z, []))} |")
    out.keys["phases.threshold.table"] = "\n".join(rows)
    out.image(lin_dir / "phase_diagram.png", "img/threshold_linear.png")
    out.image(exp_dir / "phase_diagram.png", "img/threshold_exponential.png")


@recipe()
def eta_linear(eng, out):
    res, text, _ = diagram(eng, out, "oscillatory_converged_linear", "phases.eta.linear", "eta_converged_linear")
    n = sorted({r["n_reached"] for r in res["points"] if r["class"] == "unresolved"})
    out.keys["phases.eta.linear.runs"] = f"{text}" + (f" (every unresolved one at n_max = {n[0]})" if len(n) == 1 else "")
    out.keys["phases.eta.linear.cpu"] = f"{num(len(res['points']), 'd')} runs, {cpu(res['points'])} s of CPU"


@recipe()
def travelling_resolution(eng, out):
    _, res = eng.sweep("configs/sweeps/travelling_resolution.toml")
    rows = ["| n | class | carrier mode | speed | sideband ratio | Ω |", "|---|---|---|---|---|---|"]
    for r in sorted(res["points"], key=lambda r: int(r["domain.n"])):
        rows.append(f"| {r['domain.n']} | {r['class']} | {r['mode']} | {num(abs(float(r['speed'])), '.5f')} | "
                    f"{num(float(r['sideband_ratio']), '.4f')} | {num(float(r['modulation_frequency']), '.4f')} |")
    out.keys["phases.travelling.table"] = "\n".join(rows)
    sp = [float(r["speed"]) for r in res["points"]]
    sb = [float(r["sideband_ratio"]) for r in res["points"]]
    out.keys["phases.travelling.agree"] = (
        f"speed {num(abs(sp[0]), '.7f')} against {num(abs(sp[1]), '.7f')}, sideband ratio "
        f"{num(sb[0], '.6f')} against {num(sb[1], '.6f')}"
    )


# the sweeps that rerun every point of a converged sweep on finer grids: SWEEP_verify_LAW (every
# other point along each axis) and SWEEP_verify_LAW_REST (the points it leaves out)
VERIFY_REST = {"fig1c": ("odd_b", "odd_zeta"), "oscillatory": ("odd_zeta",)}


def verify_pairs(eng, law, sweep="fig1c", axes=("params.B", "params.zeta_avg")):
    """Every point of SWEEP_converged_LAW from the same fields on finer grids (n = 256 → 2048:
    SWEEP_verify_LAW and its rest): the (coarse, fine) row pairs and the text of the
    comparison."""
    _, base = eng.sweep(f"configs/sweeps/{sweep}_converged_{law}.toml")
    fine = []
    for rest in ("", *(f"_{r}" for r in VERIFY_REST[sweep])):
        fine += eng.sweep(f"configs/sweeps/{sweep}_verify_{law}{rest}.toml")[1]["points"]
    by_key = {key(r, axes): r for r in base["points"]}
    pairs = [(by_key[key(r, axes)], r) for r in fine if key(r, axes) in by_key]
    left = len(by_key) - len({key(b, axes) for _, b in pairs})
    same = sum(a["class"] == b["class"] for a, b in pairs)
    c = Counter(b["class"] for _, b in pairs)
    text = (
        f"{num(same, 'd')} of the {num(len(pairs), 'd')} runs get the same class "
        "(" + ", ".join(f"{k} {num(v, 'd')}" for k, v in c.most_common()) + f"; {cpu(fine)} s of CPU)"
        + (f"; {num(left, 'd')} runs of the sweep have no rerun" if left else "")
    )
    return pairs, text


@recipe()
def verify_linear(eng, out):
    """Every Fig. 1c point from the same fields on finer grids (n = 256 → 2048)."""
    pairs, text = verify_pairs(eng, "linear")
    out.keys["phases.verify.linear"] = text
    out.keys["phases.verify.linear.moved"] = moved_classes(pairs)
    later = sorted(float(b["t_final"]) - float(a["t_final"]) for a, b in pairs if a["class"] == b["class"] == "blowup")
    if later:
        out.keys["phases.verify.later"] = (
            f"a median {num(later[len(later) // 2], '.3f')} (at most {num(later[-1], '.3f')}) later"
        )


@recipe(hours=True)
def verify_exponential(eng, out):
    """The same check under the exponential law: classes, periods and speeds, and where the
    classes differ, what each grid called the run."""
    pairs, text = verify_pairs(eng, "exponential")
    out.keys["phases.verify.exponential"] = text
    out.keys["phases.verify.exponential.moved"] = moved_classes(pairs)
    # when the two grids' runs of a point stall: the turnover sets it, not the grid
    d = sorted(abs(float(b["t_final"]) - float(a["t_final"])) for a, b in pairs
               if a["class"] == b["class"] == "stalled")
    if d:
        close = sum(v < 1e-3 for v in d)
        out.keys["phases.verify.exponential.stalled"] = (
            f"{num(close, 'd')} of the {num(len(d), 'd')} runs that stall on both grids stall within 10⁻³ of the same "
            f"time (median difference {num(d[len(d) // 2], '.1e')}; largest {num(d[-1], '.0f')})"
        )


verify_exponential.keys = ("phases.verify.exponential", "phases.verify.exponential.moved",
                           "phases.verify.exponential.stalled")


@recipe()
def verify_eta_linear(eng, out):
    """Every point of the η sweep, linear law, on finer grids."""
    pairs, text = verify_pairs(eng, "linear", "oscillatory", ("params.eta", "params.zeta_avg"))
    out.keys["phases.verify.eta.linear"] = text
    out.keys["phases.verify.eta.linear.moved"] = moved_classes(pairs)


@recipe(hours=True)
def verify_eta_exponential(eng, out):
    """Every point of the η sweep, exponential law, on finer grids."""
    pairs, text = verify_pairs(eng, "exponential", "oscillatory", ("params.eta", "params.zeta_avg"))
    out.keys["phases.verify.eta.exponential"] = text
    out.keys["phases.verify.eta.exponential.moved"] = moved_classes(pairs)


verify_eta_exponential.keys = ("phases.verify.eta.exponential", "phases.verify.eta.exponential.moved")

# what each class's runs are compared by when both grids give it: (class, column, its name)
# (a swap's period is twice the window over its count of sign changes: equal counts give equal
# periods, so its amplitude is the finer comparison; a damped run has decayed to round-off by
# t = 1000, and its period too is a count)
AGREE = (("modulated", "speed", "modulated waves' speeds"), ("travelling", "speed", "travelling waves' speeds"),
         ("swap", "amplitude", "swaps' amplitudes"))


def moved_classes(pairs):
    """The text: how closely the runs that keep their class agree (the largest and median
    relative difference of the quantity AGREE names for the class), the runs whose class the finer grid changed,
    and the grids the stalled and unresolved fine runs reached."""
    agree = []
    for cls, col, what in AGREE:
        d = []
        for a, b in pairs:
            if a["class"] == b["class"] == cls:
                try:
                    va, vb = float(a[col]), float(b[col])
                except ValueError:
                    continue
                if va != 0.0 and math.isfinite(va) and math.isfinite(vb):
                    d.append(abs(vb / va - 1.0))
        if d:
            d.sort()
            agree.append(f"the {num(len(d), 'd')} {what} to {num(d[-1], '.1e')} (median {num(d[len(d) // 2], '.1e')})")
    out = ["the runs that keep their class agree (largest relative difference): " + ", ".join(agree)] if agree else []
    moved = Counter((a["class"], b["class"]) for a, b in pairs if a["class"] != b["class"])
    moves = "; ".join(f"{a} → {b} ×{num(v, 'd')}" for (a, b), v in sorted(moved.items(), key=lambda kv: -kv[1]))
    fine_n = sorted({int(b["n_reached"]) for _, b in pairs if b["class"] in ("stalled", "unresolved")})
    out.append(
        (f"the runs whose class moved (n_max = 1024 → 2048): {moves}" if moves else "no run changed its class")
        + (f"; every stalled or unresolved fine run had reached n = {fine_n[0]}" if len(fine_n) == 1
           else (f"; the stalled or unresolved fine runs reached n = {', '.join(map(str, fine_n))}" if fine_n else ""))
    )
    return "; ".join(out)


@recipe(hours=True)
def eta_exponential(eng, out):
    res, text, _ = diagram(eng, out, "oscillatory_converged_exponential", "phases.eta.exponential",
                           "eta_converged_exponential")
    n = sorted({r["n_reached"] for r in res["points"] if r["class"] in ("stalled", "unresolved")})
    out.keys["phases.eta.exponential.runs"] = f"{text}" + (
        f" (every stalled and unresolved one at n_max = {n[0]})" if len(n) == 1 else "")
    out.keys["phases.eta.exponential.cpu"] = f"{num(len(res['points']), 'd')} runs, {cpu(res['points'])} s of CPU"
    for eta in (2.0, 1.0, 0.5, 0.25):
        rows = [r for r in res["points"] if abs(float(r["params.eta"]) - eta) < 1e-9]
        out.keys[f"phases.eta.exponential.{eta:g}"] = line_summary(rows)
    # modulated runs whose strongest sideband carries about as much as the carrier: two modes
    # of equal weight rather than a carrier with sidebands
    mod = [float(r["sideband_ratio"]) for r in res["points"] if r["class"] == "modulated"]
    two = [v for v in mod if v >= TWO_MODE]
    out.keys["phases.eta.exponential.two_mode"] = (
        f"{num(len(two), 'd')} of the {num(len(mod), 'd')} modulated runs have a sideband of at least "
        f"{num(TWO_MODE, '.1f')} of the carrier" + (f" (ratios {span(two, '.2f')})" if two else "")
    )


# a modulated wave whose strongest sideband reaches this fraction of its carrier is a two-mode
# state (docs/phases.md)
TWO_MODE = 0.9


# the one stalled Fig. 1c run the split carries to t = 1000: B = 5, ζ_avg = 4.0, seed 3
BURST = ("params.B=5", "params.zeta_avg=4.0", 'params.unbinding="exponential"', 'initial.kind="noise"',
         "initial.seed=3", "domain.n=128", "domain.adaptive=true", "domain.n_max=1024", "output.every=0.5",
         "time.t_end=1000", 'time.turnover="split"')


@recipe()
def bursts(eng, out):
    """The bursting puncta at two tolerances: where the bursts begin, their statistics."""
    from ..series import diagnostics

    import numpy as np

    stats = []
    for tol in ("1e-6", "1e-7"):
        d, s = eng.run("s3", *BURST, f"time.tol={tol}", name=f"bursts_{tol}")
        diag = diagnostics(d)
        t, u, e = diag["t"], diag["phi_max"], diag["eps_min"]
        start = float(t[np.argmax(u > 10.0)])
        late = t > 300
        stats.append((start, float(np.median(u[late])), float(u.max()), float(e.min()), s))
        if tol == "1e-6":
            out.image(eng.plot(d, "--field", "phi", name="bursts_1e-6_plot"), "img/bursts_exponential_phi.png")
    (a, b) = stats
    out.keys["phases.bursts.start"] = (
        f"the bursts (φ_max first above 10) begin at t = {num(a[0], '.1f')} and {num(b[0], '.1f')}"
    )
    out.keys["phases.bursts.median"] = f"{num(a[1], '.2f')} and {num(b[1], '.2f')}"
    out.keys["phases.bursts.largest"] = (
        f"{num(a[2], '.1f')} and {num(b[2], '.1f')}, and ε_min {num(a[3], '.1f')} and {num(b[3], '.1f')}"
    )
    out.keys["phases.bursts.agree"] = (
        f"the medians agree to {num(100 * abs(a[1] - b[1]) / b[1], '.0f')} % and the largest bursts to "
        f"{num(100 * abs(a[2] - b[2]) / b[2], '.0f')} %"
    )
    out.keys["phases.bursts.status"] = f"`{a[4]['status']}` and `{b[4]['status']}` at t = {num(a[4]['t_final'], '.0f')}"


# the key prefix of the spans eta_exponential makes (a complete check without --all skips them)
eta_exponential.keys = ("phases.eta.exponential.",)


def describe(runs):
    """What the seeds at one point do, class by class, with each class's measured numbers."""
    parts = []
    by = {}
    for r in sorted(runs, key=lambda r: int(r["repeat"])):
        by.setdefault(r["class"], []).append(r)
    for cls in sorted(by, key=lambda c: (-len(by[c]), phase_grid.ORDER.index(c))):
        rs = by[cls]
        what = f"{cls} ×{len(rs)}"
        if cls == "travelling":
            what += " (speed " + ", ".join(num(float(r["speed"]), "+.2f") for r in rs) + ")"
        elif cls == "modulated":
            what += " (sideband ratio " + ", ".join(num(float(r["sideband_ratio"]), ".2f") for r in rs) + ")"
        elif cls == "swap":
            what += (" (mode " + ", ".join(sorted({r["mode"] for r in rs})) + ", period "
                     + ", ".join(num(float(r["period"]), ".2f") for r in rs) + ")")
        elif cls in ("stalled", "blowup", "unresolved"):
            what += " (t = " + ", ".join(num(float(r["t_final"]), ".4g") for r in rs) + ")"
        parts.append(what)
    return "; ".join(parts)


THRESHOLD = [(2, 2.5), (3, 3.0), (4, 3.5), (5, 4.0)]


@recipe()
def fig1c_details(eng, out):
    """The threshold points and the stalled runs of the two converged Fig. 1c sweeps."""
    _, lin = eng.sweep("configs/sweeps/fig1c_converged_linear.toml")
    _, exp = eng.sweep("configs/sweeps/fig1c_converged_exponential.toml")

    def at(res, b, z):
        return [r for r in res["points"] if abs(float(r["params.B"]) - b) < 1e-9 and abs(float(r["params.zeta_avg"]) - z) < 1e-9]

    for law, res in (("linear", lin), ("exponential", exp)):
        out.keys[f"phases.fig1c.{law}.threshold"] = "; ".join(
            f"({b}, {num(z, 'g')}): {describe(at(res, b, z))}" for b, z in THRESHOLD)
    stalled = sorted(float(r["t_final"]) for r in exp["points"] if r["class"] == "stalled")
    out.keys["phases.fig1c.exponential.stalled"] = (
        f"median t = {num(statistics.median(stalled), '.1f')}; range {num(stalled[0], '.1f')}–{num(stalled[-1], '.0f')}"
    )
    out.keys["phases.fig1c.exponential.b2"] = (
        f"at ζ_avg = 2.75 ({describe(at(exp, 2, 2.75))}) and at 3.0 ({describe(at(exp, 2, 3.0))})"
    )


def line_summary(runs, axis="params.zeta_avg"):
    """One line of a sweep, point by point along `axis`: how far every seed is damped, what
    the points in between do (class by class, with their numbers), and from where every seed
    ends in one class."""
    by = {}
    for r in runs:
        by.setdefault(round(float(r[axis]), 9), []).append(r)
    zs = sorted(by)
    # a blow-up and a run that outgrew its finest grid are both a collapse
    group = {"blowup": "collapse", "unresolved": "collapse"}
    groups = {z: {group.get(r["class"], r["class"]) for r in by[z]} for z in zs}
    k = 0
    while k < len(zs) and groups[zs[k]] == {"damped"}:
        k += 1
    j = len(zs)
    while j > k and len(groups[zs[j - 1]]) == 1 and groups[zs[j - 1]] == groups[zs[-1]]:
        j -= 1
    parts = []
    if k:
        parts.append(f"damped for every seed up to {num(zs[k - 1], 'g')}")
    parts += [f"{num(z, 'g')}: {describe(by[z])}" for z in zs[k:j]]
    if j < len(zs) and groups[zs[-1]] != {"damped"}:
        tail_runs = [r for z in zs[j:] for r in by[z]]
        c = Counter(r["class"] for r in tail_runs)
        ts = [float(r["t_final"]) for r in tail_runs]
        when = f"t = {span(ts, '.3g')}" if set(c) <= {"blowup", "stalled", "unresolved"} else ""
        if len(c) == 1:
            what, tail = f"`{next(iter(c))}`", f" ({when})" if when else ""
        else:
            what = "collapses (" + ", ".join(f"{k2} ×{v}" for k2, v in sorted(c.items())) + (f"; {when}" if when else "") + ")"
            tail = ""
        start = f"from {num(zs[j], 'g')}" if j > 0 else "from the first point on,"
        parts.append(f"{start} every seed {what}{tail}")
    return "; ".join(parts)


@recipe()
def threshold_lines(eng, out):
    """The B = 4 threshold line, point by point, for both laws."""
    _, lin = eng.sweep("configs/sweeps/threshold_converged_linear.toml")
    _, exp = eng.sweep("configs/sweeps/threshold_converged_exponential.toml")
    out.keys["phases.threshold.linear.line"] = line_summary(lin["points"])
    out.keys["phases.threshold.exponential.line"] = line_summary(exp["points"])


@recipe()
def eta_lines(eng, out):
    """The linear law's η sweep, row by row."""
    _, res = eng.sweep("configs/sweeps/oscillatory_converged_linear.toml")
    for eta in (2.0, 1.0, 0.5, 0.25):
        rows = [r for r in res["points"] if abs(float(r["params.eta"]) - eta) < 1e-9]
        out.keys[f"phases.eta.linear.{eta:g}"] = line_summary(rows)


def one_point(eng, name, toml):
    """A one-point nonlinear sweep written into the cache (as the classifier test runs it)."""
    path = eng.scratch(f"{name}.toml", toml)
    _, res = eng.sweep(str(path), name=name)
    return res["points"]


@recipe()
def bundled_scenes(eng, out):
    """The classifier on the bundled scenes, as crates/sweep/tests/sweep.rs runs them."""
    (t,) = one_point(eng, "travelling_n64", 'scene = "travelling"\nkind = "nonlinear"\n'
                     'set = { "domain.n" = 64, "time.t_end" = 1500.0 }\n[[axis]]\nkey = "params.B"\nvalues = [4.0]\n')
    out.keys["phases.scenes.travelling"] = (
        f"`{t['class']}`: carrier mode {t['mode']} at speed {num(float(t['speed']), '.2f')}, sideband ratio "
        f"{num(float(t['sideband_ratio']), '.2f')}"
    )
    (w,) = one_point(eng, "swap_exponential_point", 'scene = "swap_exponential"\nkind = "nonlinear"\n'
                     '[[axis]]\nkey = "params.zeta_avg"\nvalues = [3.55]\n')
    (b,) = one_point(eng, "swap_linear_point", 'scene = "swap_exponential"\nkind = "nonlinear"\n'
                     'set = { "params.unbinding" = "linear" }\n[[axis]]\nkey = "params.zeta_avg"\nvalues = [3.55]\n')
    out.keys["phases.scenes.swap"] = (
        f"`{w['class']}`, mode {w['mode']}, period {num(float(w['period']), '.2f')}; the same scene with linear "
        f"unbinding → `{b['class']}`"
    )
    out.keys["model.swap_exponential"] = f"mode {w['mode']}, period {num(float(w['period']), '.2f')}"
