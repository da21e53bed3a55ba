"""docs/performance.md: the machine, what its cores stream, the FFT-bound bench's tables, and a
sweep's parallel efficiency. Every number here is a timing (written, never compared)."""

import re

from ..engine import EngineError, cargo_output, command_output
from ..recipes import recipe
from ..values import timings, wall

# the first words of each table's title in `cargo bench --bench bound`'s output -> its key
BENCH_TABLES = {
    "FFT bound": "performance.bound",
    "2D and 3D on two threads": "performance.threads",
    "Blow-up detector": "performance.detector",
    "Local well-posedness monitor": "performance.monitor",
}


def tables(stdout):
    """{title prefix: the Markdown table under that title} of a bench's printed tables."""
    lines = stdout.splitlines()
    found = {}
    for i, line in enumerate(lines):
        for prefix in BENCH_TABLES:
            if line.startswith(prefix):
                rows = []
                for row in lines[i + 1 :]:
                    if not row.startswith("|"):
                        break
                    rows.append(row)
                found[prefix] = "\n".join(rows)
    return found


def script(eng, args):
    return command_output(eng, args).stdout


@recipe()
def machine(eng, out):
    """The machine (lscpu) and what one and two of its cores stream (docs/scripts/bandwidth.sh)."""
    info = dict(
        (k.strip(), v.strip()) for k, _, v in (l.partition(":") for l in script(eng, ["lscpu"]).splitlines()) if v
    )
    mem = int(re.search(r"MemTotal:\s+(\d+)", open("/proc/meminfo").read()).group(1)) / 2**20
    out.keys["performance.machine"] = (
        f"{info.get('Model name', 'unknown CPU')}, {timings(info.get('CPU(s)', '?'))} cores"
        + (f" under {info['Hypervisor vendor']}" if "Hypervisor vendor" in info else "")
        + f", L2 {timings(info.get('L2 cache', '?'))}, L3 {timings(info.get('L3 cache', '?'))}, "
        f"{wall(mem, '.0f')} GiB of memory"
    )
    table = [l for l in script(eng, ["bash", "docs/scripts/bandwidth.sh"]).splitlines() if l.startswith("|")]
    out.keys["performance.bandwidth"] = timings("\n".join(table))


@recipe()
def bench(eng, out):
    """`cargo bench --bench bound`: the FFT bound (1D, 2D, 3D), two threads, the observers."""
    found = tables(cargo_output(eng, ["bench", "--bench", "bound"]))
    for prefix, key in BENCH_TABLES.items():
        if prefix not in found:
            raise EngineError(f"the bench printed no table '{prefix} ...'")
        out.keys[key] = timings(found[prefix])
    out.keys["threed.cost"] = box_rows(found["FFT bound"], found["2D and 3D on two threads"])


def cells(row):
    return [c.strip() for c in row.strip().strip("|").split("|")]


def box_rows(bound, threads):
    """docs/3d.md's table: the 3D rows of the bound table, with the step's two-thread speed-up."""
    speed = {cells(r)[0]: cells(r)[-1] for r in threads.splitlines() if "³" in r}
    rows = ["| grid | threads | FFT pair ms | RHS / bound | step s | step / bound | speed-up of the step on 2 threads |",
            "|---|---|---|---|---|---|---|"]
    for r in bound.splitlines():
        c = cells(r)
        m = re.match(r"3D (\S+) on (\d) thread", c[0])
        if not m:
            continue
        grid, k = m.groups()
        rows.append(f"| {grid} | {k} | {float(c[1]) / 1e3:.2f} | {c[4]} | {float(c[6]) / 1e6:.3f} | {c[7]} | "
                    f"{speed.get(grid, '') if k == '2' else ''} |")
    if len(rows) < 4:
        raise EngineError(f"the bench printed no 3D rows:\n{bound}")
    return timings("\n".join(rows))


@recipe()
def sweep_efficiency(eng, out):
    """docs/scripts/sweep_efficiency.sh: a 36-point sweep on one and on two threads, three rounds."""
    eng.commands.append("cargo build --release -p stresslet-cli")
    text = script(eng, ["bash", "docs/scripts/sweep_efficiency.sh", str(eng.binary)])
    m = re.search(r"T1 median ([\d.]+) s, T2 median ([\d.]+) s", text)
    e = re.search(r"median ([\d.]+) \(rounds: ([\d.]+), ([\d.]+), ([\d.]+)\)", text)
    same = "identical" in text and "DIFFER" not in text
    if not (m and e and same):
        raise EngineError(f"unexpected sweep_efficiency.sh output:\n{text}")
    rounds = ", ".join(wall(float(x), ".2f") for x in e.groups()[1:])
    out.keys["performance.sweep"] = (
        "| T1 (median) | T2 (median) | efficiency T1 / (2 T2), median (rounds) |\n|---|---|---|\n"
        f"| {wall(float(m.group(1)), '.2f')} s | {wall(float(m.group(2)), '.2f')} s | "
        f"{wall(float(e.group(1)), '.2f')} ({rounds}) |"
    )


UNITS = {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def criterion_medians(stdout):
    """{bench id: its median time in seconds} from criterion's report lines (`ID time: [lo mid
    hi]`, the id on the line before when it is long)."""
    found, name = {}, None
    for line in stdout.splitlines():
        m = re.search(r"time:\s+\[\S+ \S+ (\S+) (\S+) \S+ \S+\]", line)
        if m:
            head = line[: m.start()].strip()
            found[head or name] = float(m.group(1)) * UNITS[m.group(2)]
        elif line.strip() and not line.startswith(" "):
            name = line.strip()
    return found


@recipe()
def step_bench(eng, out):
    """`cargo bench --bench step` for the two figures other pages quote: a split turnover step
    against an explicit one at n = 1024 (docs/accuracy.md) and the adaptive run against the
    fixed one (docs/adaptive.md)."""
    t = criterion_medians(cargo_output(eng, ["bench", "--bench", "step", "--", "adaptive_run|turnover_step_n1024"]))
    try:
        ex, sp = t["turnover_step_n1024/explicit"], t["turnover_step_n1024/split"]
        ad, fx = t["adaptive_run/adaptive_128_to_1024"], t["adaptive_run/fixed_1024"]
    except KeyError as e:
        raise EngineError(f"the step bench reported no {e} (it reported {sorted(t)})")
    out.keys["accuracy.turnover.step_cost"] = (
        f"costs {wall(ex * 1e6, '.0f')} µs explicit and {wall(sp * 1e6, '.0f')} µs split, {wall(sp / ex, '.1f')}×"
    )
    out.keys["adaptive.bench"] = (
        f"measured {wall(ad * 1e3, '.0f')} ms adaptive against {wall(fx * 1e3, '.0f')} ms fixed, "
        f"{wall(ad / fx, '.2f')} of the cost"
    )
