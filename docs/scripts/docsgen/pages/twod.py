"""docs/2d.md: S1 on a sheet (`chains_2d`) and the anchored disk cell (`cell_anchors_2d`)."""

from ..recipes import recipe
from ..values import num, pm, sci

# three modes on φ, all phases 0, so every mode peaks at the origin
MODES = ('initial.modes=[{field="phi",n=[3,1],amp=0.05,phase=0.0},{field="phi",n=[1,2],amp=0.04,phase=0.0},'
         '{field="phi",n=[2,-3],amp=0.03,phase=0.0}]')


def centred(x, period=35.0):
    """A periodic coordinate as the point nearest the origin (35 and 0 are one place)."""
    return x - period * round(x / period) + 0.0


def grid(n):
    return (f"domain.nx={n}", f"domain.ny={n}")


def status(s):
    b = s.get("blowup") or {}
    confirmed = (b.get("verdict") or {}).get("confirmed")
    return f"`{s['status']}`" + (", confirmed" if s["status"] == "blowup" and confirmed else "")


def widths(s):
    w = s["blowup"]["principal_widths"]
    return w[0], w[1]


def pictures(eng, out, d, name, *extra):
    out.image(eng.plot(d, "--field", "phi", *extra, name=f"{name}_phi_plot"), f"img/{name}_phi.png")


@recipe(fast=True)
def chains_noise(eng, out):
    d, s = eng.run("chains_2d", name="chains_2d")
    b = s["blowup"]
    w = widths(s)
    out.keys["2d.chains.stop"] = (
        f"the blow-up detector suspects a singularity at t = {num(b['detected_at'], '.2f')} and the run stops at "
        f"t = {num(s['t_final'], '.2f')} when resolution is lost ({sci(b['at_stop']['tail'], 2)} of φ's "
        f"spectrum in the top third; status {status(s)}"
    )
    out.keys["2d.chains.at_stop"] = (
        f"φ_max = {num(s['phi_max'], '.3g')}, ε_min = {num(s['eps_min'], '.2f')} and the peak "
        f"{num(w[0], '.1f')} × {num(w[1], '.1f')} wide ({num(b['at_stop']['width_cells'], '.2g')} cells across"
    )
    out.keys["2d.chains.fit"] = (
        f"t0 = {pm(b['t0'], b['t0_err'], '.2f', '.2f')}, p = {pm(b['p'], b['p_err'], '.1f', '.1f')}, "
        f"r = {pm(b['r'], b['r_err'], '.1f', '.1f')}"
    )
    w = next(w for w in s["warnings"] if w["kind"] == "negative_unbinding_rate")
    out.keys["2d.chains.warn"] = f"t = {num(w['t'], '.1f')}"
    pictures(eng, out, d, "chains_2d")
    out.image(eng.plot(d, "--field", "eps", name="chains_2d_eps_plot"), "img/chains_2d_eps.png")
    out.image(eng.plot(d, "--field", "phi", "--t", "5", name="chains_2d_phi_t5_plot"), "img/chains_2d_phi_t5.png")


@recipe(fast=True)
def chains_noise_256(eng, out):
    _, s = eng.run("chains_2d", *grid(256), "time.t_end=8", name="chains_2d_256")
    out.keys["2d.chains.noise256"] = (
        f"that run is {'still smooth' if s['status'] == 'completed' else s['status']} at "
        f"t = {num(s['t_final'], '.0f')}, φ_max = {num(s['phi_max'], '.2f')}"
    )


def modes_row(eng, n):
    d, s = eng.run("chains_2d", 'initial.kind="modes"', MODES, *grid(n), name=f"chains_2d_modes_{n}")
    b = s["blowup"]
    fmt = (".4f", ".2g") if b["t0_err"] < 0.01 else (".2f", ".2f")
    pfmt = (".3f", ".3f") if b["p_err"] < 0.1 else (".2f", ".2f")
    row = (
        f"| {n}² | t = {num(s['t_final'], '.3f')} (resolution lost: {status(s)}) | {num(s['phi_max'], '.3g')} | "
        f"{pm(b['t0'], b['t0_err'], *fmt)} | {pm(b['p'], b['p_err'], *pfmt)} | "
        f"({num(centred(b['x0']), '.0f')}, {num(centred(b['y0']), '.0f')}) |"
    )
    return d, s, row


@recipe(fast=True)
def chains_modes(eng, out):
    rows = []
    for n in (128, 256):
        d, s, row = modes_row(eng, n)
        rows.append(row)
    out.keys["2d.chains.modes"] = "| grid | stop | φ_max at stop | t0 | p | (x0, y0) |\n|---|---|---|---|---|---|\n" + "\n".join(rows)
    b = s["blowup"]
    out.keys["2d.chains.modes256.p"] = pm(b["p"], b["p_err"], ".2f", ".2f")
    pictures(eng, out, d, "chains_2d_modes_256")


def anchors_row(eng, n):
    sets = grid(n) if n != 128 else ()
    d, s = eng.run("cell_anchors_2d", *sets, name=f"cell_anchors_2d_{n}")
    b = s["blowup"]
    t0 = (".4f", ".4f") if b["t0_err"] < 0.01 else (".2f", ".2f")
    p = (".3f", ".3f") if b["p_err"] < 0.1 else (".1f", ".1f")
    row = (
        f"| {n}² ({status(s)}) | {num(s['t_final'], '.3f')} | {num(s['phi_max'], '.3g')} | "
        f"{pm(b['t0'], b['t0_err'], *t0)} | {pm(b['p'], b['p_err'], *p)} | {pm(b['r'], b['r_err'], '.2f', '.2f')} |"
    )
    return d, s, row


@recipe(fast=True)
def anchors(eng, out):
    _, _, fine = anchors_row(eng, 256)
    d, s, row = anchors_row(eng, 128)
    out.keys["2d.anchors.table"] = "| grid | stop | φ_max | t0 | p | r |\n|---|---|---|---|---|---|\n" + row + "\n" + fine
    b = s["blowup"]
    w = widths(s)
    out.keys["2d.anchors.widths"] = f"{num(w[0], '.3g')} across the chord and {num(w[1], '.2g')} along it (aspect {num(w[1] / w[0], '.0f')})"
    out.keys["2d.anchors.stop"] = (
        f"t = {num(s['t_final'], '.3f')} when the width across is {num(b['at_stop']['width_cells'], '.3g')} cells "
        f"({num(w[0], '.3g')}), φ_max = {num(s['phi_max'], '.3g')}, ε_min = {num(s['eps_min'], '.2f')}; the short window "
        f"gives t0 = {pm(b['t0'], b['t0_err'], '.2f', '.2f')}, p = {pm(b['p'], b['p_err'], '.1f', '.1f')}, "
        f"r = {pm(b['r'], b['r_err'], '.2f', '.2f')}"
    )
    pictures(eng, out, d, "cell_anchors_2d")
    out.image(eng.plot(d, "--field", "eps", name="cell_anchors_2d_eps_plot"), "img/cell_anchors_2d_eps.png")
    out.image(eng.plot(d, "--field", "phi", "--t", "1.5", name="cell_anchors_2d_phi_t1.5_plot"),
              "img/cell_anchors_2d_phi_t1.5.png")


@recipe(fast=True)
def anchors_fine(eng, out):
    d, s, _ = anchors_row(eng, 256)
    b = s["blowup"]
    w = widths(s)
    out.keys["2d.anchors.fine"] = (
        f"φ_max = {num(s['phi_max'], '.2g')}, ε_min = {num(s['eps_min'], '.2g')} and a width across of "
        f"{num(b['at_stop']['width_cells'], '.3g')} cells ({num(w[0], '.2g')}, along: {num(w[1], '.2g')}) at "
        f"t = {num(s['t_final'], '.3f')}"
    )
    pictures(eng, out, d, "cell_anchors_2d_256")
