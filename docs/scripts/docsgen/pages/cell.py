"""docs/cell.md: the free cell (diffuse domain): its benchmark, its checks and its two scenes."""

import json
import re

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
