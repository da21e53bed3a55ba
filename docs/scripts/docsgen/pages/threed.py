"""docs/3d.md: S1 in a periodic box (`chains_3d`) at 64³ and 128³ from one band-limited field."""

import json

from ..recipes import recipe
from ..values import num, pm, sci


def grid(n):
    return (f"domain.nx={n}", f"domain.ny={n}", f"domain.nz={n}")


def structures(eng, d, name):
    """`stresslet structures RUN`: (directory, structures.json)."""
    eng.tool(["structures", str(d)], name, out_flag=False)
    return json.loads((d / "structures.json").read_text())


@recipe()
def chains(eng, out):
    rows, series = [], {}
    for n in (64, 128):
        d, s = eng.run("chains_3d", *grid(n), name=f"chains_3d_{n}")
        b = s.get("blowup")
        head = f"| {n}³ | t = {num(s['t_final'], '.2f')} (`{s['status']}`) | {num(s['phi_max'], '.3g')} | "
        if b is None:
            # stopped before the detector suspected anything: no fit to show
            rows.append(head + "none suspected | — | — | — | — |")
        else:
            w = b["principal_widths"]
            rows.append(
                head + f"{pm(b['t0'], b['t0_err'], '.3f', '.1g')} | "
                f"{pm(b['p'], b['p_err'], '.2f', '.2f')} | "
                f"({num(b['x0'], '.1f')}, {num(b['y0'], '.1f')}, {num(b['z0'], '.1f')}) | "
                f"{num(w[0], '.2g')}, {num(w[1], '.2g')}, {num(w[2], '.2g')} | "
                f"{sci(b['at_stop']['tail'], 2)} |"
            )
        series[n] = (d, s, structures(eng, d, f"chains_3d_{n}_structures"))
    out.keys["3d.chains.table"] = (
        "| grid | stop | φ_max at stop | t0 (suspected) | p | (x0, y0, z0) | principal widths | tail at stop |\n"
        "|---|---|---|---|---|---|---|---|\n" + "\n".join(rows)
    )
    # the structures over time on both grids, at the times both have
    lines = ["| t | 64³: sheets, lines, punctae | 128³: sheets, lines, punctae | 128³: volume of punctae |",
             "|---|---|---|---|"]
    coarse = {round(r["t"], 6): r for r in series[64][2]["snapshots"]}
    for r in series[128][2]["snapshots"][::2]:
        c = coarse.get(round(r["t"], 6))
        cell = (lambda q: ", ".join(num(q["counts"][k], "d") for k in ("sheet", "line", "punctum")))
        lines.append(
            f"| {num(r['t'], '.1f')} | {cell(c) if c else '(stopped)'} | {cell(r)} | "
            f"{sci(r['volume_fractions']['punctum'], 2) if r['volume_fractions']['punctum'] > 0 else num(0, 'd')} |"
        )
    out.keys["3d.chains.structures"] = "\n".join(lines)
    d, s, _ = series[128]
    w = next(w for w in s["warnings"] if w["kind"] == "negative_unbinding_rate")
    out.keys["3d.chains.warn"] = f"t = {num(w['t'], '.2f')}"
    eng.tool(["plot", str(d), "--field", "phi"], "chains_3d_128_plot", out_flag=False)
    for v in ("mip",):
        out.image(d / f"phi_{v}.png", f"img/chains_3d_phi_{v}.png")
    out.image(d / "structures.png", "img/chains_3d_structures.png")
