"""docs/continuation.md: the travelling and standing branches at B = 4 and 3 for both laws."""

from ..engine import branch
from ..recipes import recipe
from ..values import num, sci

# the travelling scene (S3's mixture at η = 1, L = 35) from below its first Hopf point
LAWS = ("linear", "exponential")
ENDS = {4: ("3.8", "4.2"), 3: ("3.3", "3.6")}  # ζ_avg ends: standing, travelling


def sets(law, b, n):
    return (f"domain.n={n}", f"params.B={b}", f'params.unbinding="{law}"', "params.zeta_avg=2.8")


def waves(eng, law, b, n, mode=""):
    hopf = ["--hopf", str(mode)] if mode else ["--hopf"]
    return branch(eng, "travelling", *sets(law, b, n),
                  flags=["--param", "params.zeta_avg", "--to", ENDS[b][1], *hopf, "--ds", "1e-3", "--ds-max",
                         "0.05", "--max-points", "60"],
                  name=f"tw_{law}_{b}_{n}{f'_mode{mode}' if mode else ''}")


def window_text(rows, info):
    """Where a travelling branch is stable: its Hopf point and the stable stretch, bounded by
    the bifurcations on either side (interpolated between points)."""
    h = info["hopf"]
    head = f"born at ζ_avg = {num(h['p'], '.5f')}"
    idx = [i for i, r in enumerate(rows) if r["stable"]]
    if not idx:
        return f"{head}, unstable at every one of its {num(len(rows), 'd')} points"
    a, b = idx[0], idx[-1]
    lo = rows[a]["bifurcation_at"] if rows[a]["bifurcation_at"] is not None else rows[a]["params.zeta_avg"]
    after = rows[b + 1] if b + 1 < len(rows) else rows[b]
    hi = after["bifurcation_at"] if after["bifurcation_at"] is not None else rows[b]["params.zeta_avg"]
    pts = "point" if a == b else "points"
    end = ""
    if after is not rows[b] and after["bifurcation"]:
        mode = f" of mode {num(int(after['critical_mode']), 'd')}" if after["critical_mode"] is not None else ""
        end = f"; the stretch ends at a {after['bifurcation'].replace('_', ' ')} point{mode}"
    return (f"{head}, stable between ζ_avg ≈ {num(min(lo, hi), '.4f')} and {num(max(lo, hi), '.4f')} "
            f"({num(b - a + 1, 'd')} {pts} of its {num(len(rows), 'd')}: amplitude {num(rows[a]['amplitude'], '.3f')}, "
            f"speed {num(abs(rows[a]['c']), '.3f')}), unstable elsewhere{end}")


def swaps(eng, law, b, n):
    return branch(eng, "travelling", *sets(law, b, n),
                  flags=["--param", "params.zeta_avg", "--to", ENDS[b][0], "--orbit", "--hopf", "--ds", "1e-3",
                         "--ds-max", "0.05", "--max-points", "40"],
                  name=f"sw_{law}_{b}_{n}")


STOPS = {"lost_resolution": "the pattern outgrows the grid", "reached": "the range ends",
         "max_points": "the last point asked for", "step_too_small": "Newton fails at the smallest step",
         "homogeneous": "it returns to the homogeneous state"}


def tw_text(rows, info):
    """What the travelling branch does, in words and the numbers behind them."""
    last = rows[-1]
    stable = sum(1 for r in rows if r["stable"])
    first = rows[0]
    fold = next((r for r in rows if r["bifurcation"] == "fold"), None)
    if rows[1]["params.zeta_avg"] > first["params.zeta_avg"]:
        shape = (f"supercritical: ζ_avg grows along it to {num(last['params.zeta_avg'], '.4f')} "
                 f"(amplitude {num(last['amplitude'], '.3f')}, where {STOPS[info['stop']]})")
    elif fold is not None:
        shape = (f"subcritical: it turns back below the Hopf point, its speed falling from "
                 f"{num(abs(first['c']), '.3f')} to {num(abs(fold['c']), '.3f')} at a fold at ζ_avg = "
                 f"{num(fold['bifurcation_at'], '.3f')} (amplitude {num(fold['amplitude'], '.2f')})")
    else:
        shape = (f"subcritical: it turns back below the Hopf point, to ζ_avg = "
                 f"{num(last['params.zeta_avg'], '.4f')} (amplitude {num(last['amplitude'], '.3f')})")
    lead = complex(first["lambda_re"], first["lambda_im"])
    omega = 2 * 3.141592653589793 / first["period"]  # the wave's frequency at a fixed point
    if abs(lead.imag) < 1e-6:
        why = "a real eigenvalue (the amplitude direction)"
    elif abs(abs(lead.imag) - 2 * omega) < 0.02 * omega:
        why = (f"a complex pair of frequency {num(abs(lead.imag), '.3f')} in the wave's frame, twice the wave's "
               f"{num(omega, '.3f')}: the counter-propagating wave")
    else:
        why = f"a complex pair of frequency {num(abs(lead.imag), '.3f')} in the wave's frame"
    side = next((r for r in rows if (r["bifurcation"] or "").startswith("sideband")), None)
    sb = (f"; sideband instabilities from ζ_avg ≈ {num(side['bifurcation_at'], '.4f')} (mode {int(side['critical_mode'])})"
          if side else "")
    st = "unstable at every point" if stable == 0 else f"stable at {num(stable, 'd')} of its {num(len(rows), 'd')} points"
    return f"{shape}; {st}, its first point already to {why}{sb}"


def sw_text(rows):
    """Where the standing branch is stable and how it loses stability."""
    stable = [r for r in rows if r["stable"]]
    loss = next((r for r in rows if not r["stable"]), None)
    p0 = rows[0]
    if loss is None:
        return (f"stable at every orbit from ζ_avg = {num(p0['params.zeta_avg'], '.5f')} to "
                f"{num(rows[-1]['params.zeta_avg'], '.4f')} (period {num(p0['period'], '.4f')} to "
                f"{num(rows[-1]['period'], '.4f')})")
    at = loss["bifurcation_at"] if loss["bifurcation_at"] is not None else loss["params.zeta_avg"]
    kind = (loss["bifurcation"] or "instability").replace("_", " ")
    if len(stable) <= 3:
        return (f"stable only within {sci(at - p0['params.zeta_avg'], 2)} of its Hopf point in ζ_avg, where a real "
                f"multiplier passes +1 (a {kind}, at amplitude {num(loss['amplitude'], '.3f')}); unstable beyond, it "
                f"rises steeply: amplitude {num(rows[-1]['amplitude'], '.2f')} by ζ_avg = "
                f"{num(rows[-1]['params.zeta_avg'], '.3f')}")
    before = stable[-1]
    return (f"stable from its Hopf point to ζ_avg ≈ {num(at, '.3f')}, where a real multiplier passes +1 (a {kind}); "
            f"period {num(p0['period'], '.4f')} at onset, {num(before['period'], '.3f')} at the last stable orbit "
            f"(amplitude {num(before['amplitude'], '.3f')})")


@recipe()
def branches(eng, out):
    """Both branches from the first Hopf point, both laws, B = 4 and 3, at n = 256."""
    for law in LAWS:
        for b in (4, 3):
            d, rows, info, _ = waves(eng, law, b, 256)
            h = info["hopf"]
            out.keys[f"cont.{law}.{b}.hopf"] = (
                f"box mode {num(h['mode'], 'd')} at ζ_avg = {num(h['p'], '.6f')} (ω = {num(h['omega'], '.6f')}, "
                f"c = {num(h['c'], '+.5f')})"
            )
            out.keys[f"cont.{law}.{b}.tw"] = tw_text(rows, info)
            if b == 4:
                out.image(d / "branch.png", f"img/continuation_tw_{law}.png")
            _, rows5, info5, _ = waves(eng, law, b, 256, mode=5)
            out.keys[f"cont.{law}.{b}.tw5"] = window_text(rows5, info5)
            d, orbits, _, _ = swaps(eng, law, b, 256)
            out.keys[f"cont.{law}.{b}.sw"] = sw_text(orbits)
            if b == 4:
                out.image(d / "branch.png", f"img/continuation_sw_{law}.png")


@recipe()
def resolution(eng, out):
    """The resolution check: the swaps on either side of the exponential-law loss of stability
    re-solved at n = 512 from the n = 256 branch, and the linear-law travelling branch at n = 128."""
    lines = []
    for law, b in (("exponential", 4), ("exponential", 3)):
        d, rows, _, _ = swaps(eng, law, b, 256)
        k = max(i for i, r in enumerate(rows) if r["stable"])
        here, there = rows[k], rows[k + 1]
        sets512 = ("domain.n=512", f"params.B={b}", f'params.unbinding="{law}"', f"params.zeta_avg={here['params.zeta_avg']!r}")
        _, fine, _, _ = branch(eng, "travelling", *sets512,
                               flags=["--param", "params.zeta_avg", "--to", repr(there["params.zeta_avg"] + 1e-3),
                                      "--orbit", "--file", str(d / "branch.h5"), "--point", str(k),
                                      "--period", repr(here["period"]),
                                      "--ds", repr(there["params.zeta_avg"] - here["params.zeta_avg"]),
                                      "--max-points", "2"],
                               name=f"sw_{law}_{b}_512")
        mu = lambda r: abs(complex(r["lambda_re"], r["lambda_im"]))  # noqa: E731
        lines.append(
            f"the {law}-law swaps at B = {b} on either side of the loss, at ζ_avg = "
            f"{num(here['params.zeta_avg'], '.4f')} and {num(fine[1]['params.zeta_avg'], '.4f')}, have periods "
            f"{num(fine[0]['period'], '.6f')} and {num(fine[1]['period'], '.6f')} at n = 512 "
            f"({num(here['period'], '.6f')} and {num(there['period'], '.6f')} at n = 256) and leading multipliers "
            f"|μ| = {num(mu(fine[0]), '.5f')} and {num(mu(fine[1]), '.5f')} ({num(mu(here), '.5f')} and "
            f"{num(mu(there), '.5f')})"
        )
    turns = []
    for n in (128, 256):
        _, rows, _, _ = waves(eng, "linear", 4, n)
        turns.append(min(r["params.zeta_avg"] for r in rows if r["amplitude"] < 0.5))
    lines.append(f"the linear-law travelling branch at B = 4 reaches ζ_avg = {num(turns[0], '.5f')} and "
                 f"{num(turns[1], '.5f')} before its amplitude passes 0.5 (n = 128, 256)")
    out.keys["cont.resolution"] = "; ".join(lines)


@recipe(fast=True)
def hopf_start(eng, out):
    """The fast check: the Hopf branch at n = 64 starts at the linear frequency (the CI subset)."""
    _, rows, info, _ = branch(eng, "travelling", "domain.n=64", "params.zeta_avg=3.4",
                              flags=["--param", "params.zeta_avg", "--to", "3.6", "--hopf", "5", "--ds", "1e-4",
                                     "--max-points", "3"], name="tw_hopf5_64")
    h = info["hopf"]
    k = 2 * 3.141592653589793 * 5 / 35.0
    out.keys["cont.hopf5"] = (
        f"ζ_avg = {num(h['p'], '.8f')}, where Im λ = {num(h['omega'], '.8f')}; the first wave (amplitude "
        f"{sci(rows[0]['amplitude'], 1)}) turns at |c| k = {num(abs(rows[0]['c']) * k, '.8f')}"
    )


@recipe(fast=True)
def checks(eng, out):
    """What the continuation's tests measure (they print it; the bounds are theirs)."""
    import re

    from ..engine import test_output

    waves = test_output(eng, "waves", "")
    orbits = test_output(eng, "orbits", "")

    def grab(text, pattern):
        m = re.search(pattern, text)
        if not m:
            raise SystemExit(f"continuation: no line matching {pattern!r} in the tests' output")
        return [float(g) for g in m.groups()]

    num_re = r"(-?[0-9.]+(?:e-?[0-9]+)?)"
    e, = grab(waves, r"rigid translation: .* max error " + num_re)
    t, = grab(waves, r"rigid translation: .*\(t = " + num_re + r"\)")
    out.keys["cont.check.rigid"] = f"{sci(e, 1)} after five periods (t = {num(t, '.2f')})"
    a, b, c, d = grab(waves, r"unstable wave: .*computed λ = " + num_re + r"\+?" + num_re + r"i .*run: " + num_re
                      + r"\+?" + num_re + "i")
    out.keys["cont.check.grow"] = (f"computed {sci(a, 6)} + {num(b, '.6f')}i, measured {sci(c, 6)} + {num(d, '.6f')}i")
    a, b, c, d = grab(waves, r"stable wave: .*computed λ = " + num_re + r"\+?" + num_re + r"i, run: " + num_re
                      + r"\+?" + num_re + "i")
    out.keys["cont.check.decay"] = (f"computed {sci(a, 6)} + {num(b, '.6f')}i, measured {sci(c, 6)} + {num(d, '.6f')}i")
    run, shot = grab(orbits, r"swap orbit: run period " + num_re + r" .*shooting T = " + num_re)
    out.keys["cont.check.swap"] = f"{num(shot, '.8f')} against the run's {num(run, '.8f')}"
    period, linear = grab(orbits, r"standing branch: .*period " + num_re + r" against 2π/Im λ = " + num_re)
    out.keys["cont.check.standing"] = f"{num(period, '.8f')} against 2π/Im λ = {num(linear, '.8f')}"


@recipe(fast=True)
def mode5(eng, out):
    """The `travelling` scene's pure mode-5 wave at ζ_avg = 3.5, from a run's state (--from)."""
    d, _ = eng.run("travelling", "domain.n=128", "time.t_end=600", "output.every=0.25", name="travelling_128_600")
    _, rows, _, _ = branch(eng, "travelling", "domain.n=128",
                           flags=["--param", "params.zeta_avg", "--to", "3.52", "--from", str(d), "--max-points", "2"],
                           name="tw_mode5_from_run")
    r = rows[0]
    lead = complex(r["lambda_re"], r["lambda_im"])
    out.keys["cont.mode5"] = (
        f"c = {num(r['c'], '.5f')}, amplitude {num(r['amplitude'], '.3f')}, with {num(int(r['unstable']), 'd')} "
        f"growing eigenvalues; the leading one is {sci(lead.real, 3)} + {num(abs(lead.imag), '.4f')}i"
    )
