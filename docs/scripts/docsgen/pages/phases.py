"""docs/phases.md: the linear diagrams, the converged nonlinear sweeps, the bundled scenes."""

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


@recipe()
def fig1c_converged_linear(eng, out):
    d, res = eng.sweep("configs/sweeps/fig1c_converged_linear.toml")
    out.keys["phases.fig1c.linear.table"] = grid_table(d)
    text, c = counts(res["points"])
    missing = [k for k in ("failed", "unresolved", "stalled") if k not in c]
    out.keys["phases.fig1c.linear.runs"] = f"Runs: {text}" + (f"; none {', '.join(f'`{k}`' for k in missing)}" if missing else "")
    out.keys["phases.fig1c.linear.cpu"] = f"{num(len(res['points']), 'd')} runs took {cpu(res['points'])} s of CPU"
    out.image(d / "phase_diagram.png", "img/fig1c_converged_linear.png")


@recipe()
def fig1c_converged_exponential(eng, out):
    d, res = eng.sweep("configs/sweeps/fig1c_converged_exponential.toml")
    out.keys["phases.fig1c.exponential.table"] = grid_table(d)
    text, c = counts(res["points"])
    n_max = sorted({r["n_reached"] for r in res["points"] if r["class"] in ("stalled", "unresolved")})
    out.keys["phases.fig1c.exponential.runs"] = f"Runs: {text}" + (
        f"; every stalled and unresolved run had reached n_max = {n_max[0]}" if len(n_max) == 1 else "")
    out.keys["phases.fig1c.exponential.cpu"] = f"the exponential law's {cpu(res['points'])} s"
    out.image(d / "phase_diagram.png", "img/fig1c_converged_exponential.png")
