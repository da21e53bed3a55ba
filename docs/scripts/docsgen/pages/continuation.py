"""docs/continuation.md: the travelling and standing branches at B = 4 and 3 for both laws."""

import math
import re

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
         "homogeneous": "it returns to the homogeneous state", "rigid_wave": "it meets the rigid travelling wave"}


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


def roundoff(x):
    """A value at round-off as a bound (its digits change with the machine); larger ones as they are."""
    return "less than 10⁻¹² (round-off)" if abs(x) < 1e-12 else sci(x, 1)


@recipe(fast=True)
def checks(eng, out):
    """What the continuation's tests measure (they print it; the bounds are theirs)."""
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
    start, bend0, bend1 = grab(waves, r"steady branch: p\* = " + num_re + r";.*\(p − p\*\)/a² = \[" + num_re + ", "
                               + num_re)
    moved, = grab(waves, r"steady pattern after t = 50: moved " + num_re)
    cs = [abs(float(v)) for v in re.search(r"steady branch: .*c = \[([^\]]*)\]", waves).group(1).split(",")]
    shape = ("bends back (subcritical, and unstable, as the exchange of stability requires)" if bend0 < 0 else
             "bends forward (supercritical, and stable, as the exchange of stability requires)")
    out.keys["cont.check.steady"] = (
        f"the branch starts at the linear threshold ζ_avg = {num(start, '.9f')} and {shape} as a pitchfork: "
        f"(ζ_avg − ζ*)/a² = {num(bend0, '.4f')} and {num(bend1, '.4f')} at its first two points; |c| is "
        f"{roundoff(max(cs))}, and the adaptive ARK4 run from the second point (tolerance 10⁻¹⁰) moves it by "
        f"{roundoff(moved)} in t = 50"
    )
    modulation, q, period, drift, speed, tau, near = grab(
        orbits, r"modulated wave: modulation period " + num_re + r" = " + num_re + r" × orbit period; orbit T = "
        + num_re + r", .*drift " + num_re + r" \(run's speed " + num_re + r"\).*run's recurrence τ = " + num_re
        + r" .*run within " + num_re + " of")
    lead, = grab(orbits, r"modulated wave: .*multipliers \[\(" + num_re + ", " + num_re + ", " + num_re + r"\)")[2:]
    out.keys["cont.check.modulated"] = (
        f"1/{num(int(q), 'd')} of the run's modulation period {num(modulation, '.3f')}: T = {num(period, '.6f')} "
        f"against the run's recurrence {num(tau, '.6f')} (the run within {sci(near, 1)} of the orbit), drift "
        f"{num(drift, '.6f')} against the run's carrier speed {num(speed, '.6f')}, leading multiplier |μ| = "
        f"{num(lead, '.5f')}")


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


def modulus(r):
    """|μ| of a row's leading multiplier."""
    return abs(complex(r["lambda_re"], r["lambda_im"]))


@recipe()
def modulated(eng, out):
    """The `travelling` scene's modulated wave as a relative periodic orbit: from a run at n = 128
    (t = 2500), its branch down and up in ζ_avg; the orbits at ζ_avg = 3.5 and 3.503 at n = 128
    and 256 (from a run to t = 8000); and a run at n = 256 and ζ_avg = 3.503, past the torus point, whose
    counter-propagating wave grows at the rate the multiplier gives."""
    from ..series import beat_growth

    # n = 256 from the scene's noise (drawn per grid point, so another field) reaches the orbit
    # later: its slowest transient still has ~3e-3 at t = 2500
    runs = {}
    for n, t_end in ((128, 2500), (256, 8000)):
        runs[n], _ = eng.run("travelling", f"domain.n={n}", f"time.t_end={t_end}", "output.every=0.5",
                             name=f"travelling_{n}_{t_end}")
    orbit = ["--orbit", "--from", str(runs[128]), "--ds", "5e-4"]
    _, down, dinfo, _ = branch(eng, "travelling", "domain.n=128",
                               flags=["--param", "params.zeta_avg", "--to", "3.496", *orbit, "--max-points", "30"],
                               name="mtw_down_128")
    d_up, up, _, report = branch(eng, "travelling", "domain.n=128",
                                  flags=["--param", "params.zeta_avg", "--to", "3.515", *orbit, "--max-points", "30"],
                                  name="mtw_up_128")
    start = up[0]
    guess = float(re.search(r"\(guess ([0-9.]+)", report).group(1))
    out.keys["cont.mtw.start"] = (
        f"period T = {num(start['period'], '.5f')} (the run's modulation period, reduced to a fifth: "
        f"{num(guess, '.4f')} read off the run, {num(start['period'], '.4f')} after Newton), drift speed "
        f"{num(start['c'], '.5f')}, leading multiplier |μ| = {num(modulus(start), '.5f')}: stable"
    )
    torus = next((r for r in up if r["bifurcation"] == "torus"), None)
    if torus is None:
        raise SystemExit("continuation: the modulated branch has no torus point up to 3.515")
    low = down[-1]
    if dinfo["stop"] != "rigid_wave" or not all(r["stable"] for r in down):
        raise SystemExit(f"continuation: the modulated branch below 3.5 ends otherwise: {dinfo['stop_reason']}")
    end = float(dinfo["stop_reason"].split("vanishing near ")[1].split(":")[0])
    # the rigid wave's own branch at the same resolution: where it loses stability to a sideband
    _, rows5, _, _ = waves(eng, "linear", 4, 128, mode=5)
    # where its stable stretch ends (the point after its last stable one)
    last_stable = max(i for i, r in enumerate(rows5) if r["stable"])
    side = rows5[last_stable + 1]
    if not (side["bifurcation"] or "").startswith("sideband_hopf"):
        raise SystemExit(f"continuation: the mode-5 wave at n = 128 loses stability otherwise ({side['bifurcation']})")
    out.keys["cont.mtw.band"] = (
        f"stable at every orbit from its lower end, where its modulation vanishes near ζ_avg = {num(end, '.6f')} "
        f"(period {num(low['period'], '.3f')}): it meets the rigid mode-5 wave there, whose own branch at n = 128 "
        f"loses stability to a sideband Hopf pair at ζ_avg ≈ {num(side['bifurcation_at'], '.5f')} (interpolated "
        f"between two of its points). It is stable up to a "
        f"torus bifurcation at ζ_avg ≈ {num(torus['bifurcation_at'], '.5f')} (period {num(torus['period'], '.3f')}), "
        f"where a complex pair of multipliers leaves the unit circle; unstable beyond, to ζ_avg = "
        f"{num(up[-1]['params.zeta_avg'], '.4f')} (period {num(up[-1]['period'], '.3f')})"
    )
    out.image(d_up / "branch.png", "img/continuation_mtw.png")
    # the orbits at 3.5 and 3.503 at both resolutions (the second orbit is solved at p + ds exactly)
    fine = {}
    for n in (128, 256):
        _, rows, _, _ = branch(eng, "travelling", f"domain.n={n}",
                               flags=["--param", "params.zeta_avg", "--to", "3.503", "--orbit", "--from",
                                      str(runs[n]), "--ds", "3e-3", "--max-points", "2"],
                               name=f"mtw_3503_{n}")
        fine[n] = rows
    a, b = fine[128], fine[256]
    out.keys["cont.mtw.resolution"] = (
        f"at ζ_avg = 3.5 the period is {num(b[0]['period'], '.6f')} at n = 256 ({num(a[0]['period'], '.6f')} at n = 128), "
        f"the drift {num(b[0]['c'], '.6f')} ({num(a[0]['c'], '.6f')}), |μ| = {num(modulus(b[0]), '.5f')} "
        f"({num(modulus(a[0]), '.5f')}); at ζ_avg = 3.503 the period is {num(b[1]['period'], '.5f')} "
        f"({num(a[1]['period'], '.5f')}), |μ| = {num(modulus(b[1]), '.5f')} ({num(modulus(a[1]), '.5f')})"
    )
    # past the torus point, a run leaves the orbit at the rate the multiplier gives
    d, _ = eng.run("travelling", "params.zeta_avg=3.503", "time.t_end=4000", "output.every=0.5",
                   name="travelling_256_3503")
    _, coarse = eng.run("travelling", "domain.n=128", "params.zeta_avg=3.503", "time.t_end=4000",
                        "output.every=0.5", name="travelling_128_3503")
    out.keys["cont.mtw.collapse"] = (
        f"collapses: φ_max reaches {num(coarse['phi_max'], '.2f')} and the run stops ({coarse['status']}) at "
        f"t = {num(coarse['t_final'], '.0f')}" if coarse["status"] != "completed" else
        f"completes to t = {num(coarse['t_final'], '.0f')} with φ_max = {num(coarse['phi_max'], '.3f')}"
    )
    rate, first, last = beat_growth(d, "phi", 6, 1400.0, 2400.0)
    late, _, _ = beat_growth(d, "phi", 6, 2400.0, 3800.0)
    predicted = math.log(modulus(b[1])) / b[1]["period"]
    out.keys["cont.mtw.growth"] = (
        f"{sci(rate, 3)} per unit time over t = 1400–2400, where its beat in |φ̂₆| grows from {sci(first, 2)} "
        f"to {sci(last, 2)}, against ln|μ|/T = {sci(predicted, 3)} for the orbit at n = 256 (later, at larger "
        f"amplitude, faster: {sci(late, 3)} over t = 2400–3800)"
    )
