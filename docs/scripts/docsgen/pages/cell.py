"""docs/cell.md: the free cell (diffuse domain): its benchmark, its checks and its two scenes."""

import json
import re
from pathlib import Path

from ..recipes import recipe
from ..values import num, sci

NUM = r"(-?[0-9.]+(?:e-?[0-9]+)?)"


def grab(text, pattern):
    m = re.search(pattern, text)
    if not m:
        raise SystemExit(f"cell: no line matching {pattern!r} in the tests' output")
    return [float(g) for g in m.groups()]


def roundoff(x):
    """A value at round-off as a bound (its digits change with the machine)."""
    return "less than 10⁻¹³ (round-off)" if abs(x) < 1e-13 else sci(x, 1)


@recipe(fast=True)
def checks(eng, out):
    """What the free cell's tests measure (they print it; the bounds are theirs)."""
    from ..engine import test_output

    text = test_output(eng, "integration", "cell::")
    from ..engine import cargo_output

    synth = cargo_output(eng, ["test", "--release", "-q", "-p", "stresslet-chains", "--lib", "--", "--nocapture"],
                         stderr=True)
    length, circ, curv, inv, tension, exact = grab(
        synth, r"ring: length " + NUM + r" \(2πR " + NUM + r"\), curvature " + NUM + r" \(1/R " + NUM
        + r"\), tension " + NUM + r" \(s√2π " + NUM)
    a1, a2, a3 = grab(synth, r"angles \[" + NUM + ", " + NUM + ", " + NUM)
    line, = grab(synth, r"line: length " + NUM)
    out.keys["cell.chains.synthetic"] = (
        f"a ring of radius {num(1 / inv, '.0f')} has length {num(length, '.2f')} (2πR = {num(circ, '.2f')}), "
        f"curvature {num(curv, '.4f')} and tension {num(tension, '.3f')} against the exact {num(exact, '.3f')}; "
        f"a three-way junction of arms at 120° gives angles {num(a1, '.1f')}°, {num(a2, '.1f')}° and "
        f"{num(a3, '.1f')}°; a straight chain across the periodic box (length 30) is a loop of length "
        f"{num(line, '.3f')}")
    b, u, exact = grab(synth, r"Young–Dupré: balanced junction residual " + NUM + r" .*equal tensions " + NUM
                       + r" \(exact " + NUM)
    out.keys["cell.chains.youngdupre"] = (
        f"{num(b, '.4f')} at a junction whose tensions 1 : 1 : √2 balance its directions (45°, 135°, 270°), and "
        f"{num(u, '.3f')} at the same junction with equal tensions (exact (√2 − 1)/3 = {num(exact, '.3f')})")
    rows = [grab(text, rf"free disk: n = {n}, w = {NUM}: max \|u − u_exact\| = {NUM} \(max \|u\| {NUM}")
            for n in (64, 128, 256)]
    orders = [float(v) for v in re.search(r"free disk: orders in w \[([^\]]*)\]", text).group(1).split(",")]
    out.keys["cell.bench.table"] = "\n" + "\n".join(
        ["| n | w | max \\|u − u_exact\\| | relative |", "|---|---|---|---|"]
        + [f"| {num(n, 'd')} | {num(w, '.4g')} | {sci(e, 3)} | {num(100 * e / s, '.2f')} % |"
           for n, (w, e, s) in zip((64, 128, 256), rows)]) + "\n"
    out.keys["cell.bench.orders"] = f"{num(orders[0], '.2f')} and {num(orders[1], '.2f')}"
    c2, c3, werr = grab(text, r"free disk: change from delta = 1e-5: " + NUM + r" \(1e-2\), " + NUM
                        + r" \(1e-3\); the w error " + NUM)
    out.keys["cell.bench.delta"] = (
        f"{sci(c2, 3)} at δ = 10⁻² and {sci(c3, 3)} at δ = 10⁻³ (ratio {num(c2 / c3, '.1f')}: first order in δ), "
        f"against the interface's error {sci(werr, 3)} at w = 0.625")
    free, exact, sheet = grab(text, r"free disk: largest \|u\| inside: free " + NUM + r" \(exact " + NUM
                              + r"\), sheet " + NUM)
    out.keys["cell.bench.sheet"] = (
        f"{sci(free, 3)} in the free disk (exact {sci(exact, 3)}), {sci(sheet, 3)} in the same disk of a "
        f"continuous sheet (δ = 1)")
    diffs = [grab(text, rf"psi = 1: field {f}: max difference {NUM}")[0] for f in range(3)]
    worst = max(diffs)
    out.keys["cell.check.psi1"] = ("less than 10⁻¹¹ (round-off, whose digits vary by machine)" if worst < 1e-11
                                   else f"at most {sci(worst, 1)}")
    drift0, a0, b0 = grab(text, r"free cell: species 0: mass drift " + NUM + r"; outside \(psi < 0.01\) " + NUM
                          + r" of it at t = 0, " + NUM)
    drift1, a1, b1 = grab(text, r"free cell: species 1: mass drift " + NUM + r"; outside \(psi < 0.01\) " + NUM
                          + r" of it at t = 0, " + NUM)
    its, = grab(text, r"free cell: [0-9]+ solves, " + NUM + " iterations each")
    out.keys["cell.check.mass"] = (
        f"the masses of ρ and φ change by {roundoff(max(drift0, drift1))} of themselves to t = 2; the share "
        f"outside the cell (ψ < 0.01) goes from {sci(a0, 2)} to {sci(b0, 2)} (ρ) and from {sci(a1, 2)} to "
        f"{sci(b1, 2)} (φ): the indicator's tail at the start, which the drift draws in; "
        f"{num(its, '.1f')} iterations per force-balance solve")
    p1x, p1y, p2x, p2y = grab(text, r"anchors at t = 1: P1 = \[" + NUM + ", " + NUM + r"\], P2 = \[" + NUM + ", "
                              + NUM + r"\]")
    sy, fy = grab(text, r"anchors at t = 1: .*sum \[[^,]*, " + NUM + r"\], friction \[[^,]*, " + NUM + r"\]")
    its, = grab(text, r"anchors: [0-9]+ steps, [0-9]+ solves, " + NUM + " iterations each")
    out.keys["cell.check.anchors"] = (
        f"at t = 1 the left anchor's reaction is ({num(p1x, '.4f')}, {num(p1y, '.4f')}) and the right one's "
        f"({num(p2x, '.4f')}, {num(p2y, '.4f')}): outward, and opposite, the tension the contracting disk "
        f"holds between them; their sum's y part {sci(sy, 4)} is the substrate's friction {sci(fy, 4)} "
        f"(the force balance over the box); {num(its, '.1f')} iterations per solve")


def chains(eng, run_dir, name):
    """`stresslet chains RUN` (its chains.json and chains.png beside the run)."""
    eng._call(["chains", str(run_dir)], name, out_flag=False)
    return json.loads((run_dir / "chains.json").read_text())["graph"]


def chain_text(c):
    spread = c["tension_spread"]
    return (f"length {num(c['length'], '.2f')}, curvature {num(c['curvature'], '.3f')}, tension "
            f"{num(c['tension'], '.2f')} (varying by {num(100 * spread, '.0f')} % along it)")


def scene_text(s):
    cell = s["cell"]
    return (f"status {s['status']} at t = {num(s['t_final'], '.2f')} in {num(s['steps'], 'd')} steps "
            f"({num(cell['force_balance_iterations_mean'], '.1f')} conjugate-gradient iterations per "
            f"force-balance solve), φ_max = {num(s['phi_max'], '.3f')}, ε_min = {num(s['eps_min'], '.3f')}")


@recipe()
def scenes(eng, out):
    """The two bundled free cells, with their pictures and the anchors' reaction forces."""
    d, s = eng.run("cell_free_disk", name="cell_free_disk")
    out.keys["cell.scene.disk"] = scene_text(s)
    out.image(eng.plot(d, "--field", "phi", name="cell_free_disk_phi_plot"), "img/cell_free_disk_phi.png")
    g = chains(eng, d, "cell_free_disk_chains")
    out.image(d / "chains.png", "img/cell_free_disk_chains.png")
    ring = [c for c in g["chains"] if not c["ends"]]
    out.keys["cell.chains.disk"] = (
        f"{num(len(g['chains']), 'd')} chain, closed ({num(len(ring), 'd')} loop), {chain_text(g['chains'][0])}: "
        f"a ring of radius {num(g['chains'][0]['length'] / (2 * 3.141592653589793), '.2f')}")
    out.image(eng.plot(d, "--field", "eps", name="cell_free_disk_eps_plot"), "img/cell_free_disk_eps.png")
    d, s = eng.run("cell_web", name="cell_web")
    out.keys["cell.scene.web"] = scene_text(s)
    forces = s["cell"]["anchor_forces"]
    out.keys["cell.scene.forces"] = "; ".join(
        f"({num(f[0], '.2f')}, {num(f[1], '.2f')})" for f in forces)
    total = s["cell"]["anchor_force_sum"]
    fr = s["cell"]["substrate_friction"]
    out.keys["cell.scene.sum"] = (
        f"({num(total[0], '.4f')}, {num(total[1], '.4f')}), the substrate's friction "
        f"({num(fr[0], '.4f')}, {num(fr[1], '.4f')})")
    out.image(eng.plot(d, "--field", "phi", name="cell_web_phi_plot"), "img/cell_web_phi.png")
    g = chains(eng, d, "cell_web_chains")
    out.image(d / "chains.png", "img/cell_web_chains.png")
    junctions = sum(1 for n in g["nodes"] if n["valence"] >= 3)
    ends = sum(1 for n in g["nodes"] if n["valence"] == 1)
    out.keys["cell.chains.web"] = (
        f"{num(len(g['chains']), 'd')} chains, {num(junctions, 'd')} junctions and {num(ends, 'd')} free ends; "
        + "; ".join(chain_text(c) for c in g["chains"]))
    out.image(eng.plot(d, "--field", "eps", name="cell_web_eps_plot"), "img/cell_web_eps.png")


STUDY_ANCHORS = (2, 3, 4, 6)
# (n, w): two resolutions at each of two interface widths, each w at least 5 cells (w = 2.5 is 6
# and 8 cells; w = 1.67 is 5.3 and 6.7): at 4 cells the noise cut by the indicator already puts
# 1e-3 of φ's spectrum in the top third of the modes, and the run stops as unresolved at t = 0.03
STUDY_GRIDS = ((96, 2.5), (128, 2.5), (128, 1.67), (160, 1.67))
STUDY_T = 1.2


# the anchors' own edge width in the study: the same spots whatever the cell's width
STUDY_ANCHOR_WIDTH = 1.67


def web_scene(n_anchors, n, w, t_end=STUDY_T, every=0.1, extra="", anchor_width=None):
    """`cell_web` with `n_anchors` anchors evenly on the rim (the first on the +x axis), at n²
    and interface width w (the anchors' spots with their own edge width, if given)."""
    import math
    base = (Path(__file__).resolve().parents[4] / "configs" / "scenes" / "cell_web.toml").read_text()
    head, tail = base.split("[[anchors]]")[0], "[time]" + base.split("[time]")[1]
    head = re.sub(r"nx = \d+", f"nx = {n}", head)
    head = re.sub(r"ny = \d+", f"ny = {n}", head)
    head = re.sub(r"width = [0-9.]+", f"width = {w}", head)
    head = re.sub(r'name = "[^"]*"', f'name = "web{n_anchors}"', head) + extra
    anchors = "".join(
        f"[[anchors]]\nx = {20 + 15 * math.cos(2 * math.pi * k / n_anchors):.6f}\n"
        f"y = {20 + 15 * math.sin(2 * math.pi * k / n_anchors):.6f}\nradius = 1.5\nkappa = 200.0\n"
        + (f"width = {anchor_width}\n" if anchor_width else "") + "\n"
        for k in range(n_anchors))
    tail = re.sub(r"t_end = [0-9.]+", f"t_end = {t_end}", tail)
    tail = re.sub(r"every = [0-9.]+", f"every = {every}", tail)
    return head + anchors + tail


def web_row(s, g):
    """What one run of the study formed: its chains and nodes, and its anchors' reactions."""
    import math
    chains_ = g["chains"]
    measured = [c for c in chains_ if c["tension"] is not None]
    forces = s["cell"]["anchor_forces"]
    total = s["cell"]["anchor_force_sum"]
    return {
        "chains": len(chains_),
        "junctions": sum(1 for n in g["nodes"] if n["valence"] >= 3),
        "length": sum(c["length"] for c in chains_),
        # length-weighted, over the chains whose tension was measured (a chain the stress's
        # grid cannot cross both sides of has none)
        "tension": (sum(c["tension"] * c["length"] for c in measured) / sum(c["length"] for c in measured)
                    if measured else float("nan")),
        "curvature": (sum(c["curvature"] * c["length"] for c in chains_) / sum(c["length"] for c in chains_)
                      if chains_ else float("nan")),
        "reaction": sum(math.hypot(*f) for f in forces) / len(forces),
        "sum": math.hypot(*total) / sum(math.hypot(*f) for f in forces),
        "phi_max": s["phi_max"],
        "status": s["status"],
    }


def anchor_hold(eng, run_dir):
    """(mean |u| at the anchors' centres, largest |u| inside the cell) at a free cell's last
    state (run.h5 /final/ux, uy)."""
    import tomllib
    from ..series import _h5
    h5py, np = _h5()
    with h5py.File(Path(run_dir) / "run.h5", "r") as f:
        x, y = np.asarray(f["x"]), np.asarray(f["y"])
        u = np.hypot(np.asarray(f["final/ux"]), np.asarray(f["final/uy"]))
        scene = tomllib.loads(f.attrs["scene"] if isinstance(f.attrs["scene"], str)
                              else f.attrs["scene"].decode())
    cx, cy = scene["cell"]["center"]
    r = np.hypot(*np.meshgrid(x - cx, y - cy))
    held = np.mean([u[int(np.argmin(abs(y - a["y"]))), int(np.argmin(abs(x - a["x"])))]
                    for a in scene["anchors"]])
    return float(held), float(u[r < scene["cell"]["radius"]].max())


@recipe()
def study(eng, out):
    """2, 3, 4 and 6 anchors on the free disk, each at two resolutions and two interface widths."""
    rows, rows_dirs = {}, {}
    for na in STUDY_ANCHORS:
        for n, w in STUDY_GRIDS:
            name = f"web{na}_{n}_w{w}"
            path = eng.scratch(f"{name}.toml", web_scene(na, n, w, anchor_width=STUDY_ANCHOR_WIDTH))
            d, s = eng.run(str(path), "space.parallel=false", name=name)
            g = chains(eng, d, f"{name}_chains")
            rows[(na, n, w)] = web_row(s, g)
            rows_dirs[(na, n, w)] = d
            if (n, w) == (128, 2.5):
                out.image(d / "cell_stress.png", f"img/cell_web{na}_stress.png")
                if na == 6:
                    out.image(d / "cell_strain.png", f"img/cell_web{na}_strain.png")
    lines = ["| anchors | n | w | status | chains | junctions | total length | mean curvature | mean tension "
             "| mean \\|P\\| | \\|ΣP\\| / Σ\\|P\\| | φ_max |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (na, n, w), r in rows.items():
        lines.append(
            f"| {num(na, 'd')} | {num(n, 'd')} | {num(w, '.3g')} | {r['status']} | {num(r['chains'], 'd')} | "
            f"{num(r['junctions'], 'd')} | {num(r['length'], '.1f')} | {num(r['curvature'], '.3f')} | "
            f"{num(r['tension'], '.1f')} | "
            f"{num(r['reaction'], '.1f')} | {sci(r['sum'], 1)} | {num(r['phi_max'], '.3f')} |")
    out.keys["cell.study.table"] = "\n" + "\n".join(lines) + "\n"

    def change(key, pairs):
        """The largest relative change of `key` between the grids of each pair, over anchor counts."""
        return max(abs(rows[(na, *a)][key] - rows[(na, *b)][key]) / abs(rows[(na, *b)][key])
                   for na in STUDY_ANCHORS for a, b in pairs)

    def bound(x):
        """The power of ten above x (a change whose digits are noise)."""
        import math
        return 10.0 ** math.ceil(math.log10(max(x, 1e-300)))

    by_n = [((96, 2.5), (128, 2.5)), ((128, 1.67), (160, 1.67))]
    by_w = [((128, 2.5), (128, 1.67))]
    same = all(len({(rows[(na, n, w)]["chains"], rows[(na, n, w)]["junctions"]) for n, w in STUDY_GRIDS}) == 1
               for na in STUDY_ANCHORS)
    out.keys["cell.study.agree"] = (
        f"{'the same' if same else 'not the same'} numbers of chains and junctions on all four grids for each "
        f"anchor count. Refining the grid at a fixed width changes the mean reaction by less than "
        f"{sci(bound(100 * change('reaction', by_n)), 1)} %, φ_max by {num(100 * change('phi_max', by_n), '.1f')} %, the "
        f"mean tension by {num(100 * change('tension', by_n), '.0f')} % and the total chain length by "
        f"{num(100 * change('length', by_n), '.0f')} %. Narrowing the interface from w = 2.5 to 1.67 (at 128²) "
        f"changes the mean reaction by up to {num(100 * change('reaction', by_w), '.0f')} %, φ_max by "
        f"{num(100 * change('phi_max', by_w), '.0f')} % and the total chain length by "
        f"{num(100 * change('length', by_w), '.0f')} %")
    # the spots hold the mesh nearly still: the tether force κ ∫ χ u is carried by their edge
    held, free = anchor_hold(eng, rows_dirs[(4, 128, 2.5)])
    out.keys["cell.study.spring"] = (
        f"at 128² and w = 2.5 (4 anchors) |u| at the anchors' centres is {num(held, '.3f')}, against "
        f"{num(free, '.3f')} at most in the cell")
    return rows


# below the bulk instability (ζ_avg = 3, ζ_rel = 2 are above it): the linear theory of the
# homogeneous state (`stresslet linear`) puts each of these in the stable phase
REGIMES = (
    ("ζ_avg = 1.5, ζ_rel = 0.8", ["params.zeta_avg=1.5", "params.zeta_rel=0.8"]),
    ("ζ_avg = 1, ζ_rel = 0.5", ["params.zeta_avg=1.0", "params.zeta_rel=0.5"]),
    ("ζ_avg = 1.5, ζ_rel = 0.8 with D = 4", ["params.zeta_avg=1.5", "params.zeta_rel=0.8", "params.D=4.0"]),
)


@recipe()
def regimes(eng, out):
    """Four anchors below the bulk instability, to t = 20: does the web come to rest?"""
    from ..series import diagnostics

    path = eng.scratch("web4_slow.toml", web_scene(4, 96, 2.5, t_end=20.0, every=1.0))
    texts = []
    for i, (label, sets) in enumerate(REGIMES):
        _, lin = eng.tool(["linear", str(path), *[a for s in sets for a in ("--set", s)], "--json"],
                          f"web4_slow{i}_linear", out_flag=False)
        phase = json.loads(lin["stdout"])["phase"]
        d, s = eng.run(str(path), "space.parallel=false", *sets, name=f"web4_slow{i}")
        diag = diagnostics(d)
        at = [f"{num(float(diag['phi_max'][k]), '.2f')} at t = {num(t, '.0f')}"
              for t in (5.0, 10.0, 15.0, 20.0)
              for k in [int((diag["t"] >= t - 1e-9).argmax())] if diag["t"][-1] >= t - 1e-9]
        if s["status"] == "completed":
            p, t = diag["phi_max"], diag["t"]
            k15 = int((t >= 15.0 - 1e-9).argmax())
            trend = "still rising" if p[-1] > p[k15] else "no longer rising"
            end = f"completed at t = 20 with φ_max {trend}"
        else:
            end = f"stopped {s['status']} at t = {num(s['t_final'], '.2f')}"
        texts.append(f"{label} (linear phase: {phase}): φ_max {', '.join(at)}; {end}")
    out.keys["cell.regimes"] = "; ".join(texts)


# weak enough contractility and fast enough diffusion that the rim's pull saturates
REST = ["params.zeta_avg=0.5", "params.zeta_rel=0.25", "params.D=4.0"]
REST_T = 45.0


@recipe()
def rest(eng, out):
    """Four anchors with weak contractility, run until the web is at rest, at two resolutions:
    the paper's statements about static chains and the reactions of a resting web."""
    import math
    from ..series import diagnostics

    texts, rows = [], {}
    for n in (96, 128):
        path = eng.scratch(f"web4_rest_{n}.toml", web_scene(4, n, 2.5, t_end=REST_T, every=5.0))
        d, s = eng.run(str(path), "space.parallel=false", *REST, name=f"web4_rest_{n}")
        g = chains(eng, d, f"web4_rest_{n}_chains")
        diag = diagnostics(d)
        t, p = diag["t"], diag["phi_max"]
        k5 = int((t >= REST_T - 5.0 - 1e-9).argmax())
        rate = (p[-1] - p[k5]) / (t[-1] - t[k5]) / p[-1]
        forces = s["cell"]["anchor_forces"]
        total = sum(math.hypot(*f) for f in forces)
        fr = math.hypot(*s["cell"]["substrate_friction"])
        rows[n] = dict(rate=rate, fr=fr / total, chains=len(g["chains"]),
                       longest=max((c["length"] for c in g["chains"]), default=0.0),
                       reaction=total / len(forces), phi_max=s["phi_max"], status=s["status"])
        if n == 128:
            out.image(d / "cell_stress.png", "img/cell_web4_rest_stress.png")
            out.image(d / "chains.png", "img/cell_web4_rest_chains.png")
    for n, r in rows.items():
        texts.append(
            f"at {num(n, 'd')}², status {r['status']}: φ_max = {num(r['phi_max'], '.4f')}, changing by "
            f"{sci(abs(r['rate']), 1)} of itself per unit time over the last 5; the band holds "
            f"{num(r['chains'], 'd')} ridges, the longest {num(r['longest'], '.2f')} long; the mean reaction is "
            f"{num(r['reaction'], '.3f')}, and the substrate's friction, which the reactions sum to, is "
            f"{sci(r['fr'], 1)} of their total")
    out.keys["cell.rest"] = "; ".join(texts)
