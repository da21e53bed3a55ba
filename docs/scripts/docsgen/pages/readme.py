"""README.md: the main job's output and what it shows, and the speed/accuracy table."""

import re

from ..engine import example_output
from ..recipes import recipe
from ..series import _h5
from ..values import num, wall


@recipe(fast=True)
def s1(eng, out):
    d, s = eng.run("s1", flags=["--plot"], name="s1")
    lines = (eng.last["stdout"] + eng.last["stderr"]).replace(str(d), "out/s1").splitlines()
    lines = [l for l in lines if l.strip()]
    head = lines[0]
    m = re.search(r"\(([0-9]+) steps, ([0-9.]+) s\)", head)
    head = head[: m.start()] + f"({m.group(1)} steps, {wall(float(m.group(2)), '.3f')} s)" + head[m.end():]
    body = "\n".join([head, *lines[1:]])
    out.keys["readme.s1.output"] = f"```text\n$ cargo run --release -p stresslet-cli -- run s1 --plot\n{body}\n```"
    h5py, np = _h5()
    with h5py.File(d / "run.h5", "r") as f:
        eps, phi, t = np.asarray(f["final/eps"]), np.asarray(f["final/phi"]), float(f["final"].attrs["t"])
        x = np.asarray(f["x"])
    out.keys["readme.s1.corr"] = f"{num(float(np.corrcoef(eps, phi)[0, 1]), '.3f')} at t = {num(t, '.1f')}"
    out.keys["readme.s1.peak"] = f"x ≈ {num(float(x[np.argmax(phi)]), '.0f')}"


@recipe(fast=True)
def s1_linear(eng, out):
    _, meta = eng.tool(["linear", "s1"], "linear_s1", out_flag=False)
    text = meta["stdout"]
    bt0 = float(re.search(r"Bt0 = ([-0-9.e]+)", text).group(1))
    m = re.search(r"fastest mode: n = (\d+), q = ([0-9.e-]+), lambda = ([-0-9.e]+)", text)
    phase = re.search(r"phase: (\w+)", text).group(1)
    out.keys["readme.s1.linear"] = (
        f"puts it in the {phase} phase: B̃0 = {num(bt0, '.2f')}, fastest box mode n = {m.group(1)} "
        f"(q = {num(float(m.group(2)), '.3f')}) growing at λ = {num(float(m.group(3)), '.3f')}"
    )


@recipe(fast=True)
def s1_blowup(eng, out):
    _, s = eng.run("s1", "time.t_end=8", name="s1_t8")
    b = s["blowup"]
    out.keys["readme.s1.stop"] = f"t = {num(s['t_final'], '.3f')} with `status = \"{s['status']}\"`"
    out.keys["readme.s1.fit"] = f"t0 = {num(b['t0'], '.3f')}, x0 = {num(b['x0'], '.1f')} and p = {num(b['p'], '.2f')}"


# the README's rows of the example's table: (scheme, setting) -> the label it gives them
ROWS = {
    ("ark4", "tol = 1e-4"): "tol = 1e-4",
    ("ark4", "tol = 1e-5"): "tol = 1e-5",
    ("ark4", "tol = 1e-6"): "tol = 1e-6 (scene default)",
    ("ark4", "tol = 1e-8"): "tol = 1e-8",
    ("sbdf2", "dt = 1e-2"): "dt = 1e-2",
    ("sbdf2", "dt = 1e-4"): "dt = 1e-4 (the paper's Dedalus setting)",
}
DEDALUS_SECONDS = 22.7  # Dedalus, SBDF2, N = 512, dt = 1e-4 on this machine kind (not rerun here)


@recipe(fast=True)
def speed(eng, out):
    text = example_output(eng, "s1_speed_accuracy")
    rows, ms = [], {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 6 and (cells[0], cells[1]) in ROWS:
            scheme, setting, _, steps, wall_ms, err = cells
            ms[(scheme, setting)] = (float(wall_ms), int(steps))
            rows.append(
                f"| {scheme} | {ROWS[(scheme, setting)]} | {steps} | {wall(float(wall_ms), '.3g')} | "
                f"{num(float(err), '.1e').replace('e-0', 'e-')} |"
            )
    if len(rows) != len(ROWS):
        raise SystemExit(f"readme.speed: the example printed {len(rows)} of the {len(ROWS)} rows")
    out.keys["readme.speed.table"] = (
        "| scheme | setting | steps | wall (ms) | rel. L2 error of φ |\n|---|---|---|---|---|\n" + "\n".join(rows)
    )
    fast = ms[("ark4", "tol = 1e-5")][0]
    sb_ms, sb_steps = ms[("sbdf2", "dt = 1e-4")]
    out.keys["readme.speed.ratio"] = (
        f"ARK4 at tol 1e-5 is ~{wall(round(DEDALUS_SECONDS * 1000 / fast, -2), '.0f')}× faster at better accuracy,\n"
        f"and our SBDF2 at Dedalus' own settings is {wall(sb_ms / sb_steps, '.2g')} ms/step "
        f"(~{wall(0.76 / (sb_ms / sb_steps), '.2g')}× per step)"
    )


@recipe()
def dask(eng, out):
    """python/benchmarks/dask_sweep.py (in the Python that runs this, with the wheel and
    distributed installed): the 153-point Fig. 1c grid locally and on a 2-worker cluster."""
    import sys

    from ..engine import EngineError, command_output

    p = command_output(eng, [sys.executable, "python/benchmarks/dask_sweep.py"],
                       shown="python python/benchmarks/dask_sweep.py")
    m = re.search(r"(\d+) points: local ([\d.]+) s; Dask, one point per task ([\d.]+) s .*32 batches ([\d.]+) s",
                  p.stdout)
    if not m:
        raise EngineError(f"dask_sweep.py failed:\n{p.stdout[-1500:]}{p.stderr[-1500:]}")
    n, local, one, batched = int(m.group(1)), *(float(g) for g in m.groups()[1:])
    out.keys["readme.dask"] = (
        f"on a warm 2-worker Dask local cluster the {num(n, 'd')}-point Fig. 1c grid (n = 64, t = 100) took "
        f"{wall(batched, '.2f')} s in batches, {wall(one, '.2f')} s one point per task, and "
        f"{wall(local, '.2f')} s locally"
    )
