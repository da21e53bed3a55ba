"""docs/reliability.md: the long-run soak (invariants, memory, the detector's cost on a long
oscillating run) and the fuzzers' rates."""

import os
import re

from ..engine import EngineError, command_output
from ..recipes import recipe
from ..values import num, sci, wall

SOAK = ["test", "--release", "-q", "--workspace", "--test", "integration", "soak", "--", "--ignored",
        "--nocapture"]


def soak(eng, steps=None, extra=""):
    """One run of the ignored soak test (tests/soak.rs) with `STRESSLET_SOAK_STEPS` and
    `STRESSLET_SOAK_SET`; returns the numbers of its report line."""
    env = dict(os.environ)
    shown = []
    if steps:
        env["STRESSLET_SOAK_STEPS"] = str(steps)
        shown.append(f"STRESSLET_SOAK_STEPS={steps}")
    if extra:
        env["STRESSLET_SOAK_SET"] = extra
        shown.append(f"STRESSLET_SOAK_SET='{extra}'")
    p = command_output(eng, ["cargo", *SOAK], env=env, shown=" ".join(shown + ["cargo", *SOAK]))
    m = re.search(
        r"soak: (\d+) steps in ([\d.]+) s \(([\d.]+) us/step\); max \|∫ε\| ([-\d.e+]+); relative range of "
        r"\(∫ρ, ∫φ\) over the last half \[([-\d.e+]+), ([-\d.e+]+)\]; RSS after the first tenth "
        r"(\d+)\.\.(\d+) KiB \(growth (\d+) KiB\)",
        p.stderr,
    )
    if not m:
        raise EngineError(f"no soak line in:\n{p.stderr[-1500:]}")
    g = m.groups()
    return {"steps": int(g[0]), "us": float(g[2]), "eps": float(g[3]), "rho": float(g[4]), "phi": float(g[5]),
            "lo": float(g[6]), "hi": float(g[7])}


@recipe()
def soak_run(eng, out):
    """10^6 SBDF2 steps of the travelling scene through the whole driver."""
    s = soak(eng)
    out.keys["reliability.soak"] = (
        f"{num(s['steps'], 'd')} SBDF2 steps took {wall(s['us'], '.1f')} µs a step; the largest |∫ε| was "
        + (f"{num(s['eps'], '.0f')} (exactly zero)" if s["eps"] == 0 else sci(s["eps"]))
        + f"; the masses' relative ranges over the last half were {sci(s['rho'])} (ρ) and {sci(s['phi'])} (φ); "
        f"the resident memory after the first tenth stayed within {wall(s['lo'] / 1024, '.1f')}–"
        f"{wall(s['hi'] / 1024, '.1f')} MiB (growth {wall((s['hi'] - s['lo']) / 1024, '.2f')} MiB)"
    )


@recipe()
def fuzz_rates(eng, out):
    """`fuzz/run.sh 60`: each target's executions per minute (two targets at a time)."""
    secs = 60
    p = command_output(eng, ["bash", "fuzz/run.sh", str(secs)], shown=f"fuzz/run.sh {secs}")
    rates = {}
    for t, runs, s in re.findall(r"(?m)^(\w+): Done (\d+) runs in (\d+) second", p.stdout):
        rates[t] = int(runs) * 60.0 / int(s)
    for t in ("scene", "snapshot", "overrides", "sweep"):
        if t not in rates:
            raise EngineError(f"fuzz/run.sh printed no rate for {t}:\n{p.stdout[-2000:]}")
        r = rates[t]
        out.keys[f"reliability.fuzz.{t}"] = f"about {wall(r / 1000, '.0f')} thousand executions per minute"
