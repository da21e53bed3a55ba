"""stresslet from Python, notebook style: run S1, look at it, ask the linear theory, sweep.

Run with ``python python/examples/quickstart.py`` (pictures go to $STRESSLET_EXAMPLE_OUT,
default ./out/python-quickstart).
"""

import os

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt
import numpy as np

import stresslet


def main():
    out = os.environ.get("STRESSLET_EXAMPLE_OUT", os.path.join("out", "python-quickstart"))
    os.makedirs(out, exist_ok=True)

    # %% S1: segregation of a symmetric mixture, heading for a finite-time singularity
    scene = stresslet.Scene.from_toml("s1", **{"domain.n": 256})
    print(scene)
    sim = stresslet.Simulation(scene)
    sim.run()  # to the scene's t_end; the blow-up detector may stop it earlier
    print(sim, "->", sim.summary["status"], sim.summary.get("reason"))
    phi = sim.snapshots("phi")  # nt x nx, a copy

    fig, ax = plt.subplots(figsize=(6, 4))
    im = ax.pcolormesh(sim.x, sim.times, phi, shading="auto", cmap="magma")
    ax.set(xlabel="x", ylabel="t", title="S1: φ(x, t)")
    fig.colorbar(im, ax=ax, label="φ")
    fig.savefig(os.path.join(out, "kymograph_phi.png"), dpi=120)
    if "blowup" in sim.summary:
        b = sim.summary["blowup"]
        print(f"blow-up: t0 = {b['t0']:.4f} ± {b['t0_err']:.4f}, p = {b['p']:.3f} ± {b['p_err']:.3f}")

    # %% the linear theory: which modes grow
    q = np.linspace(0.0, 3.0, 300)
    lam = stresslet.linear.dispersion(scene, q)
    print("phase:", stresslet.linear.phase(scene)["phase"])
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(q, lam[:, 0].real, label="Re λ_max")
    ax.plot(q, lam[:, 0].imag, "--", label="Im λ_max")
    ax.axhline(0, color="k", lw=0.5)
    ax.set(xlabel="q", ylabel="λ", title="S1 dispersion")
    ax.legend()
    fig.savefig(os.path.join(out, "dispersion.png"), dpi=120)

    # %% a phase diagram (SI Fig. 1a) on a Dask cluster: how a sweep leaves one machine
    sweep = {
        "scene": "s1",
        "kind": "linear",
        "set": {"params.B": 8.0, "params.zeta_avg": 1.0, "params.chi1": 1.0},
        "axis": [
            {"key": "params.zeta_rel", "linspace": [-3.0, 3.0, 13]},
            {"key": "params.k4", "linspace": [-3.0, 3.0, 13]},
        ],
    }
    try:
        from distributed import Client, LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None) as cluster:
            with Client(cluster) as client:
                res = stresslet.sweep(sweep, executor=client.get_executor())
    except ImportError:
        res = stresslet.sweep(sweep)
    classes = sorted(set(res["class"]))
    code = np.array([classes.index(c) for c in res["class"]]).reshape(13, 13)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.imshow(code.T, origin="lower", extent=[-3, 3, -3, 3], cmap="tab10", vmin=0, vmax=9)
    ax.set(xlabel="ζ_rel", ylabel="k4", title="linear phases: " + ", ".join(classes))
    fig.savefig(os.path.join(out, "phase_diagram.png"), dpi=120)
    print({str(c): int((res["class"] == c).sum()) for c in classes})


# the guard matters: Dask (and process pools) start workers that import this file
if __name__ == "__main__":
    main()
