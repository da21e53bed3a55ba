"""docs/model-notes.md and docs/model.md: the measured statements about the model itself."""

import re

from ..engine import test_output
from ..recipes import recipe
from ..series import diagnostics
from ..values import num, pm
from .blowup import window_fit


def ainf(eng, scene, name):
    """The eigenvalues of A∞ that `stresslet linear` prints for SCENE at η = 0."""
    src = (eng.root / "configs" / "scenes" / f"{scene}.toml").read_text()
    toml = re.sub(r"(?m)^eta = .*$", "eta = 0.0", src)
    path = eng.scratch(f"{name}.toml", toml)
    _, meta = eng.tool(["linear", str(path)], name, out_flag=False)
    vals = re.search(r"eigenvalues \[([^\]]+)\]", meta["stdout"]).group(1)
    return [complex(v.strip().replace("i", "j")) for v in vals.split(",")]


def pair(vals):
    """"a ± bi" for a complex pair, then the real ones: the way the pages write spectra."""
    cpx = [v for v in vals if v.imag > 1e-12]
    real = [v.real for v in vals if abs(v.imag) <= 1e-12]
    out = [f"{num(v.real, '.3f')} ± {num(v.imag, '.3f')}i" for v in cpx]
    out += [num(r, "g") for r in real]
    return ", ".join(out)


@recipe(fast=True)
def well_posedness(eng, out):
    s3 = ainf(eng, "s3", "linear_s3_eta0")
    out.keys["notes.s3_ainf"] = pair([v for v in s3 if abs(v.imag) > 1e-12])
    out.keys["model.s3_ainf"] = out.keys["notes.s3_ainf"]
    out.keys["notes.s1_ainf"] = pair(ainf(eng, "s1", "linear_s1_eta0"))
    ts, xs = [], []
    for method in ("spectral", "fv"):
        for n in (256, 512, 1024):
            _, s = eng.run("s1_modes", "params.eta=0.0", f'space.method="{method}"', f"domain.n={n}", "time.t_end=3.0",
                           name=f"s1_modes_eta0_{method}_{n}", ok=(3,))
            m = re.search(r"ill posed at t = [0-9.]+, x = ([0-9.]+)", s["reason"])
            ts.append(s["t_final"])
            xs.append(float(m.group(1)))
    t, x = ts[1], xs[1]
    spread = max(ts) - min(ts)
    out.keys["notes.s1_local"] = (
        f"at t = {num(t, '.3f')}, x ≈ {num(x, '.2f')}: within {num(spread, '.1g')} in t at n = 256, 512 and 1024 and for both methods"
    )
    out.keys["accuracy.s1_local"] = out.keys["notes.s1_local"]
    out.keys["model.s1_local"] = f"t = {num(t, '.3f')}"


@recipe(fast=True)
def damped_scenes(eng, out):
    text = test_output(eng, "integration", "s3_s4_s5_decay_at_the_linear_rate_at_eta_1")
    found = re.findall(r"(s[345]): decay rate (-?[0-9.]+) vs slowest Re lambda (-?[0-9.]+)", text)
    if len(found) != 3:
        raise SystemExit(f"notes: the decay test printed {len(found)} of its 3 lines")
    out.keys["notes.decay"] = ", ".join(
        f"{num(float(a), '.5f')} vs Re λ = {num(float(b), '.5f')} ({s.upper()})" for s, a, b in found
    )


@recipe(fast=True)
def exponents(eng, out):
    fits = {n: window_fit(eng, n)[1] for n in (2048, 4096)}
    e = fits[4096]
    out.keys["notes.p_r"] = f"p = {pm(e['p'], e['p_err'], '.2f', '.1g')} and r = {pm(e['r'], e['r_err'], '.2f', '.1g')}"
    d, s = eng.run("s1_modes", "domain.n=2048", 'params.unbinding="exponential"', "time.t_end=12", name="s1_modes_exp_2048")
    diag = diagnostics(d)
    out.keys["notes.exp"] = (
        f"it reaches t = {num(s['t_final'], '.0f')} {'resolved' if s['status'] == 'completed' else s['status']}, "
        f"with bursts up to φ_max ≈ {num(float(diag['phi_max'].max()), '.2g')} that relax"
    )
    out.keys["notes.exp_linear"] = f"t0 = {num(fits[2048]['t0'], '.2f')}"
