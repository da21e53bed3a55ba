"""docs/adaptive.md: band-limited noise, adaptive against fixed grids, and the verdicts."""

import re

from ..engine import example_output
from ..recipes import recipe
from ..series import diagnostics
from ..values import num, pm, sci, wall
from .twod import MODES, grid

EXP = ('params.unbinding="exponential"', "time.t_end=12")


def refinements(d, t_end=None):
    """[(t, n)] of each refinement of a run (the diagnostics' n column)."""
    diag = diagnostics(d)
    n, t = diag["n"], diag["t"]
    out = [(float(t[i + 1]), int(n[i + 1])) for i in range(len(n) - 1) if n[i + 1] != n[i]]
    return [r for r in out if t_end is None or r[0] <= t_end]


def example(eng):
    return example_output(eng, "adaptive")


@recipe(fast=True)
def fixed_against_adaptive(eng, out):
    text = example(eng)
    m = re.search(r"max \|128 - 256\| = ([0-9.e+-]+), max \|128 - 1024\| = ([0-9.e+-]+)", text)
    out.keys["adaptive.noise"] = sci(max(float(m.group(1)), float(m.group(2))), 2)
    # the refinement times, from the same runs through the CLI
    periodic, _ = eng.run("s1_modes", "domain.n=128", "domain.adaptive=true", "domain.n_max=1024", "time.t_end=4.0",
                          name="s1_modes_adaptive_t4")
    walls, _ = eng.run("s1_modes", 'domain.boundary="walls"', 'initial.kind="noise"', "initial.amp=0.2", "domain.n=128",
                       "domain.adaptive=true", "domain.n_max=1024", "time.t_end=2.6", name="s1_walls_noise_adaptive")
    rows = ["| case | t | refinements | difference | adaptive (s) | fixed (s) |", "|---|---|---|---|---|---|"]
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 6 or "→" not in cells[0] or cells[3] == "NaN":
            continue
        label, t, levels, diff, ta, tf = cells
        case = "periodic" if label.startswith("periodic") else "walls, band-limited noise"
        ref = refinements(periodic if case == "periodic" else walls, float(t))
        if len(ref) != int(levels):
            raise SystemExit(f"adaptive: the CLI run refined {len(ref)} times by t = {t}, the example {levels}")
        when = " (" + ", ".join(f"{n} at {num(tt, '.3f')}" for tt, n in ref) + ")" if ref else ""
        rows.append(f"| {case} | {num(float(t), 'g')} | {levels}{when} | {num(float(diff), '.1e').replace('e-0', 'e-')} | "
                    f"{wall(float(ta), '.3f')} | {wall(float(tf), '.3f')} |")
    out.keys["adaptive.table"] = "\n".join(rows)
    m = re.search(r"at t = 4.2: refinements (\d+), max rel. difference of phi against fixed 256² ([0-9.e+-]+) "
                  r"\(([0-9.]+) s against ([0-9.]+) s\)", text)
    out.keys["adaptive.punctum.at42"] = (
        f"At t = 4.2 it equals the fixed 256² run to {sci(float(m.group(2)), 2)}, and it took "
        f"{wall(float(m.group(3)), '.1f')} s against {wall(float(m.group(4)), '.1f')} s"
    )
    d, a = eng.run("punctum_2d", name="punctum_2d")
    _, f = eng.run("punctum_2d", *grid(256), "domain.adaptive=false", name="punctum_2d_256")
    ref = refinements(d)
    out.keys["adaptive.punctum.refines"] = " and ".join(f"to {n}² at t = {num(t, '.2f')}" for t, n in ref)
    ba, bf = a["blowup"], f["blowup"]
    out.keys["adaptive.punctum.fit"] = (
        f"t0 = {pm(ba['t0'], ba['t0_err'], '.5f', '.2g')} against {pm(bf['t0'], bf['t0_err'], '.5f', '.2g')}, "
        f"with p = {pm(ba['p'], ba['p_err'], '.3f', '.2g')}"
    )
    out.keys["adaptive.punctum.status"] = f"`{a['status']}` and `{f['status']}`"
    out.keys["adaptive.punctum.wall"] = f"{wall(a['wall_seconds'], '.1f')} s against {wall(f['wall_seconds'], '.1f')} s"


@recipe(fast=True)
def exponential(eng, out):
    d, a = eng.run("s1_modes", *EXP, "domain.adaptive=true", name="s1_modes_exp_adaptive")
    _, f1 = eng.run("s1_modes", "domain.n=1024", *EXP, name="s1_modes_exp_1024")
    _, f2 = eng.run("s1_modes", "domain.n=2048", *EXP, name="s1_modes_exp_2048")
    diag = diagnostics(d)
    i = int(diag["phi_max"].argmax())
    ref = refinements(d)
    b = f1["blowup"]
    out.keys["adaptive.exp.table"] = "\n".join([
        "| run | verdict |",
        "|---|---|",
        f"| adaptive from n = 512 | `{a['status']}` at t = {num(a['t_final'], '.0f')}, refined to {ref[-1][1]} "
        "(" + ", ".join(f"{n} at t = {num(t, '.2f')}" for t, n in ref) + f"); φ_max peaks at {num(diag['phi_max'][i], '.3g')} "
        f"at t = {num(diag['t'][i], '.2f')} and falls back; {wall(a['wall_seconds'], '.1f')} s |",
        f"| fixed n = 1024 | `{f1['status']}` at t = {num(f1['t_final'], '.3f')}: a blow-up was suspected "
        f"(t0 = {pm(b['t0'], b['t0_err'], '.2f', '.1g')}, p = {pm(b['p'], b['p_err'], '.1f', '.1f')}) but the peak had "
        f"not doubled since, so no fit confirms it; {wall(f1['wall_seconds'], '.1f')} s |",
        f"| fixed n = 2048 | `{f2['status']}` at t = {num(f2['t_final'], '.0f')}; {wall(f2['wall_seconds'], '.1f')} s |",
    ])
    out.keys["adaptive.exp.burst"] = f"t ≈ {num(diag['t'][i], '.1f')}"


@recipe(fast=True)
def linear_law(eng, out):
    _, f512 = eng.run("s1_modes", "domain.n=512", name="s1_modes_512")
    _, f1024 = eng.run("s1_modes", "domain.n=1024", name="s1_modes_1024")
    _, a = eng.run("s1_modes", "domain.n=128", "domain.adaptive=true", "domain.n_max=1024", name="s1_modes_adaptive")
    b512, b1024, ba = f512["blowup"], f1024["blowup"], a["blowup"]
    at512 = next(f for f in ba["verdict"]["fits_at_refinements"] if f["n"] == 512)
    out.keys["adaptive.linear"] = "\n".join([
        f"- fixed 512 stops at t0 = {pm(b512['t0'], b512['t0_err'], '.4f', '.4f')}, p = {pm(b512['p'], b512['p_err'], '.2f', '.2f')};",
        f"- fixed 1024 stops at t0 = {pm(b1024['t0'], b1024['t0_err'], '.4f', '.4f')};",
        f"- adaptive 128 → 1024 stops at t0 = {pm(ba['t0'], ba['t0_err'], '.4f', '.4f')}. Its n = 512 fit "
        f"(t0 = {pm(at512['t0'], at512['t0_err'], '.4f', '.4f')}, p = {pm(at512['p'], at512['p_err'], '.3f', '.3f')}) "
        f"{'agrees' if ba['verdict']['confirmed'] else 'does not agree'} with its n = 1024 fit.",
    ])
    statuses = {f512["status"], f1024["status"], a["status"]}
    out.keys["adaptive.linear.status"] = "confirmed on every grid tried" if statuses == {"blowup"} else f"ends {sorted(statuses)}"


@recipe(fast=True)
def two_d(eng, out):
    _, c = eng.run("chains_2d", name="chains_2d")
    _, cm = eng.run("chains_2d", 'initial.kind="modes"', MODES, *grid(128), name="chains_2d_modes_128")
    _, cm256 = eng.run("chains_2d", 'initial.kind="modes"', MODES, *grid(256), name="chains_2d_modes_256")
    _, an = eng.run("cell_anchors_2d", name="cell_anchors_2d_128")
    _, an256 = eng.run("cell_anchors_2d", *grid(256), name="cell_anchors_2d_256")
    _, ad = eng.run("cell_anchors_2d", "domain.adaptive=true", "domain.n_max=256", name="cell_anchors_2d_adaptive")
    b = cm256["blowup"]
    half = b["verdict"]["fits"][-2] if len(b["verdict"]["fits"]) > 1 else b["verdict"]["fits"][-1]
    out.keys["adaptive.example_fits"] = (
        f"t0 = {pm(half['t0'], half['t0_err'], '.2f', '.2f')}, and its last fit is {pm(b['t0'], b['t0_err'], '.4f', '.4f')}"
    )
    out.keys["adaptive.2d.chains"] = (
        f"`{c['status']}` at t = {num(c['t_final'], '.3f')}, and chains_2d from modes at 128² ends `{cm['status']}`"
    )
    out.keys["adaptive.2d.chains256"] = f"`{cm256['status']}`, t0 = {pm(b['t0'], b['t0_err'], '.4f', '.4f')}"
    out.keys["adaptive.2d.anchors"] = (
        f"`{an['status']}` at 128² (t = {num(an['t_final'], '.3f')}). At 256² it is `{an256['status']}`, "
        f"t0 = {pm(an256['blowup']['t0'], an256['blowup']['t0_err'], '.4f', '.4f')}"
    )
    ba = ad["blowup"]
    out.keys["adaptive.2d.anchors_adaptive"] = (
        f"`{ad['status']}` at t0 = {pm(ba['t0'], ba['t0_err'], '.4f', '.4f')} ({wall(ad['wall_seconds'], '.1f')} s)"
    )
