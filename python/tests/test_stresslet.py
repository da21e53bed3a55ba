"""The Python API against the command line and the mathematics it must reproduce."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import h5py
import numpy as np
import pytest

import stresslet
from stresslet import Scene, Simulation

S1_SMALL = {"domain.n": 128, "time.t_end": 2.0}


def _h5(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
        # every run has its own identity (a resume checks it): the one dataset that differs
        assert out.pop("run_id").size == 16
        attrs = {k: f.attrs[k] for k in f.attrs}
        final_t = f["final"].attrs["t"]
    return out, attrs, final_t


def test_python_run_of_s1_equals_the_cli_run_bit_for_bit(cli, tmp_path):
    out = tmp_path / "cli"
    sets = sum((["--set", f"{k}={v}"] for k, v in S1_SMALL.items()), [])
    r = subprocess.run([cli, "run", "s1", *sets, "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    sim = Simulation(Scene.from_toml("s1", **S1_SMALL)).run()
    sim.save(tmp_path / "py.h5")
    a, attrs_a, ta = _h5(out / "run.h5")
    b, attrs_b, tb = _h5(tmp_path / "py.h5")
    assert sorted(a) == sorted(b)
    for name in a:
        assert a[name].dtype == b[name].dtype and a[name].shape == b[name].shape, name
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert attrs_a == attrs_b
    assert ta == tb == 2.0
    # the summary's numbers too
    s = json.loads((out / "summary.json").read_text())
    for k in ("steps", "rejected_steps", "rhs_evals", "snapshots", "t_final", "phi_max", "status"):
        assert s[k] == sim.summary[k], k


def test_fields_are_copies_and_the_api_shapes(tmp_path):
    sim = Simulation(Scene.from_toml("s1", **{"domain.n": 64, "time.t_end": 0.5}))
    assert sim.names == ["eps", "rho", "phi"] and sim.t == 0.0 and sim.status == "running"
    f = sim.fields
    f["phi"][:] = 99.0
    assert not np.any(sim.fields["phi"] == 99.0)
    assert sim.step(5) == 5 and sim.t > 0
    seen = []
    sim.run(every=0.1, callback=lambda s: seen.append(s.t))
    assert sim.status == "completed" and sim.t == 0.5
    assert np.allclose(seen, [0.1, 0.2, 0.3, 0.4, 0.5], rtol=0, atol=1e-12)
    assert sim.snapshots("phi").shape == (len(sim.times), 64)
    d = sim.diagnostics
    assert len(d["t"]) == sim.summary["steps"] + 1
    # with turnover on mass is not conserved, but ∫ε = 0 always
    assert np.max(np.abs(d["mass_eps"])) < 1e-12


def _closed_form(p, q):
    """docs/model.md, Linear stability: the rows of M(q)."""
    C, A, D, k1, k2, k3, k4, kb = p["C"], p["A"], p["D"], p["k1"], p["k2"], p["k3"], p["k4"], p["kb_rel"]
    rho0 = (k1 - k2 * kb) / (k1**2 - k2**2)
    phi0 = (k1 * kb - k2) / (k1**2 - k2**2)
    Z0 = p["zeta_avg"] * rho0 + p["zeta_rel"] * phi0
    Bt0 = p["B"] - C**2 / A - 2 * p["chi1"] * (C / A) * Z0
    g = q**2 / (1 + p["eta"] * q**2)
    row_eps = np.array([-g * Bt0, -g * 2 * p["chi0"] * p["zeta_avg"], -g * 2 * p["chi0"] * p["zeta_rel"]])
    row_rho = -rho0 * row_eps + np.array([-(C / A + k3 * rho0 + k4 * phi0), -(D * q**2 + k1), -k2])
    row_phi = -phi0 * row_eps + np.array([-(kb * C / A + k3 * phi0 + k4 * rho0), -k2, -(D * q**2 + k1)])
    return np.array([row_eps, row_rho, row_phi])


def test_linear_matrix_is_model_md_closed_form_and_matches_the_cli(cli):
    params = dict(B=10.0, eta=1.0, zeta_avg=3.0, zeta_rel=2.0, k3=1.0, k4=2.0, C=1.0, A=1.0, D=1.0,
                  k1=1.0, k2=0.3, kb_rel=0.2, chi0=1.0, chi1=0.01, chi2=0.001, chi3=-0.001)
    for q in (0.0, 0.1, 0.7, 3.0, 40.0):
        m = stresslet.linear.matrix(params, q)
        np.testing.assert_allclose(m, _closed_form(params, q), rtol=1e-13, atol=1e-13)
        lam = stresslet.linear.dispersion(params, q)
        ref = np.linalg.eigvals(_closed_form(params, q))
        assert np.allclose(sorted(lam.real), sorted(ref.real), atol=1e-10)
        assert lam[0].real == max(lam.real)
    # against the Rust CLI's `linear --json` on the box modes of S1
    r = json.loads(subprocess.run([cli, "linear", "s1", "--json"], capture_output=True, text=True, check=True).stdout)
    lam = stresslet.linear.dispersion(Scene.from_toml("s1"), np.array(r["q"]))
    assert np.array_equal(lam[:, 0].real, np.array(r["re"]))
    assert np.array_equal(np.abs(lam[:, 0].imag), np.abs(np.array(r["im"])))
    ph = stresslet.linear.phase(Scene.from_toml("s1"))
    assert ph["phase"] == r["phase"] and ph["bt0"] == r["bt0"] and ph["q_fastest"] == r["q_fastest"]
    # the one report of the model crate: the same exceptional points and dispersion as the CLI's
    assert np.array_equal(ph["exceptional_points"], np.array(r["exceptional_points"], dtype=float))
    assert np.array_equal(ph["re"], np.array(r["re"])) and isinstance(ph["well_posed"], bool)


SWEEP = {
    "scene": "s3",
    "kind": "nonlinear",
    "set": {"domain.n": 64, "time.t_end": 100.0},
    "axis": [{"key": "params.zeta_avg", "values": [1.0, 2.4, 3.5]}, {"key": "params.B", "values": [4.0, 6.0]}],
}


def _same(a, b):
    assert list(a) == list(b)
    for k in a:
        if k == "wall_seconds":
            continue
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k


def test_sweep_on_a_dask_local_cluster_equals_the_serial_sweep_and_the_cli(cli, tmp_path):
    distributed = pytest.importorskip("distributed")
    serial = stresslet.sweep(SWEEP)
    assert len(serial["id"]) == 6 and set(serial["class"]) <= {
        "stable", "damped", "segregation", "travelling", "modulated", "swap", "coexistence", "contractile",
        "blowup", "unresolved"}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            on_dask = stresslet.sweep(SWEEP, executor=client.get_executor())
    _same(serial, on_dask)
    # the CLI's points.csv holds the same rows
    spec = tmp_path / "sweep.toml"
    spec.write_text(stresslet._stresslet.json_to_toml(json.dumps(SWEEP)))
    r = subprocess.run([cli, "sweep", str(spec), "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    lines = (tmp_path / "out" / "points.csv").read_text().splitlines()
    header = lines[0].split(",")
    rows = sorted((l.split(",") for l in lines[1:]), key=lambda f: int(f[0]))
    for j, col in enumerate(header):
        if col in ("wall_seconds", "status"):
            continue
        got = [str(v) for v in serial[col]] if col in ("class",) else None
        if got is not None:
            assert got == [r[j] for r in rows], col
        else:
            assert np.array_equal(serial[col], np.array([float(r[j]) for r in rows]), equal_nan=True), col
    if serial.frame is not None:
        assert list(serial.frame.columns) == list(serial)


def test_a_linear_sweep_in_a_process_pool_equals_the_serial_one():
    from concurrent.futures import ProcessPoolExecutor

    spec = {"scene": "s1", "kind": "linear",
            "axis": [{"key": "params.zeta_rel", "values": [-2.0, 0.0, 2.0]}, {"key": "params.k4", "values": [0.5, 2.0]}]}
    serial = stresslet.sweep(spec)
    with ProcessPoolExecutor(2) as ex:
        _same(serial, stresslet.sweep(spec, executor=ex))
    assert serial["class"][serial["params.zeta_rel"] * serial["params.k4"] > 0].tolist().count("segregation") >= 1


def test_bad_arguments_raise_with_the_cli_messages(cli, tmp_path):
    r = subprocess.run([cli, "run", "s1", "--set", "params.B=nan", "--out", str(tmp_path / "x")], capture_output=True, text=True)
    cli_message = r.stderr.strip().removeprefix("error: ")
    with pytest.raises(ValueError) as e:
        Scene.from_toml("s1", **{"params.B": float("nan")})
    assert str(e.value) == cli_message
    with pytest.raises(ValueError, match="domain.n"):
        Scene.from_toml("s1").set("domain.n", 4)
    with pytest.raises(ValueError, match="params.mu"):
        Scene.from_toml("s1", params__mu=1.0)
    with pytest.raises(ValueError, match="not a bundled scene"):
        Scene.from_toml("no-such-scene")
    with pytest.raises(TypeError):
        Scene.from_toml("s1").set("params.B", {"a": 1})
    with pytest.raises(TypeError):
        Simulation("s1")
    sim = Simulation(Scene.from_toml("s1", **{"domain.n": 64}))
    with pytest.raises(TypeError):
        sim.step(1.5)
    with pytest.raises(ValueError, match="must be >= 0"):
        sim.step(-1)
    with pytest.raises(ValueError, match="every"):
        sim.run(every=-1.0)
    with pytest.raises(ValueError, match="no field"):
        sim.snapshots("psi")
    with pytest.raises(TypeError):
        stresslet.linear.matrix([1, 2], 0.5)
    # an ill-posed scene is refused unless allowed, as on the CLI
    with pytest.raises(ValueError, match="ill posed|ill-posed"):
        Simulation(Scene.from_toml("s3", **{"params.eta": 0.0, "domain.n": 64}))


def test_ctrl_c_stops_a_run_and_leaves_it_usable():
    sim = Simulation(Scene.from_toml("travelling", **{"time.t_end": 1e6, "domain.n": 128}))
    # a process started in the background of a non-interactive shell inherits SIGINT ignored,
    # and Python then installs no KeyboardInterrupt handler: install it for this test
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.7, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.run()
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.monotonic() - start < 5.0
    t = sim.t
    assert 0 < t < 1e6 and sim.status == "running"
    assert sim.step(3) == 3 and sim.t > t
    assert np.all(np.isfinite(sim.fields["phi"]))


def test_the_example_script_runs(tmp_path):
    here = os.path.dirname(__file__)
    script = os.path.join(here, "..", "examples", "quickstart.py")
    env = dict(os.environ, MPLBACKEND="Agg", STRESSLET_EXAMPLE_OUT=str(tmp_path))
    r = subprocess.run([sys.executable, script], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "kymograph_phi.png").stat().st_size > 10_000
    assert (tmp_path / "dispersion.png").exists() and (tmp_path / "phase_diagram.png").exists()


def _saved_and_cli_files(cli, tmp_path, sim, scene, sets):
    """`sim` saved, and the CLI's run of the same scene and overrides: their datasets must be
    the same, bit for bit. Returns the CLI file's datasets and its run directory."""
    sim.save(tmp_path / "py.h5")
    out = tmp_path / "cli"
    toml = {True: "true", False: "false"}
    args = sum((["--set", f"{k}={toml.get(v, v) if isinstance(v, bool) else v}"] for k, v in sets.items()), [])
    r = subprocess.run([cli, "run", scene, *args, "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    a, _, _ = _h5(out / "run.h5")
    b, _, _ = _h5(tmp_path / "py.h5")
    assert set(a) == set(b)
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    return a, out


def test_a_2d_simulation_comes_shaped_ny_by_nx_and_saves_like_the_cli(cli, tmp_path):
    sets = {"domain.nx": 32, "domain.ny": 24, "time.t_end": 0.3, "output.every": 0.1}
    sim = Simulation(Scene.from_toml("cell_anchors_2d", **sets)).run()
    assert sim.shape == (24, 32) and sim.x.shape == (32,) and sim.y.shape == (24,)
    assert sim.fields["phi"].shape == (24, 32)
    assert sim.snapshots("phi").shape == (4, 24, 32)
    a, _ = _saved_and_cli_files(cli, tmp_path, sim, "cell_anchors_2d", sets)
    assert a["fields/phi"].shape == (4, 24, 32)


def test_a_3d_simulation_comes_shaped_nz_by_ny_by_nx_and_saves_like_the_cli(cli, tmp_path):
    sets = {"domain.nx": 16, "domain.ny": 12, "domain.nz": 10, "initial.n_modes": 3,
            "time.t_end": 0.2, "output.every": 0.1, "blowup.max_tail": 1e-2}
    sim = Simulation(Scene.from_toml("chains_3d", **sets)).run()
    assert sim.shape == (10, 12, 16)
    assert sim.x.shape == (16,) and sim.y.shape == (12,) and sim.z.shape == (10,)
    assert sim.fields["phi"].shape == (10, 12, 16)
    assert sim.snapshots("phi").shape == (3, 10, 12, 16)
    # x varies fastest: along the last axis the grid steps by Lx/nx
    assert np.allclose(np.diff(sim.x), 35.0 / 16) and np.allclose(np.diff(sim.z), 35.0 / 10)
    a, out = _saved_and_cli_files(cli, tmp_path, sim, "chains_3d", sets)
    assert a["fields/phi"].shape == (3, 10, 12, 16) and a["final/phi"].shape == (10, 12, 16)
    run = stresslet.open(out)
    # opening reads no snapshot; one snapshot is read alone, as its series would give it
    assert run._fields == {}
    assert np.array_equal(run.snapshot("phi", 1), sim.snapshots("phi")[1]) and run._fields == {}
    assert np.array_equal(run.fields["eps"], sim.fields["eps"]) and run._fields == {}
    assert run.z.shape == (10,) and run.snapshots("phi").shape == (3, 10, 12, 16)
    assert np.array_equal(run.snapshots("phi"), sim.snapshots("phi"))
    assert np.array_equal(run.snapshot("phi", -3), sim.snapshots("phi")[0])
    with pytest.raises(IndexError, match="3 snapshots"):
        run.snapshot("phi", 3)
    # the axes are dimension scales of the fields, slowest first
    with h5py.File(out / "run.h5", "r") as f:
        assert [d[0].name for d in f["fields/phi"].dims] == ["/t", "/z", "/y", "/x"]
    # the XDMF sidecar: per snapshot a 3D grid (z, y, x spacings) whose hyperslab of the
    # HDF5 series is that snapshot
    import xml.etree.ElementTree as ET

    grids = ET.parse(out / "run.xdmf").getroot().findall("./Domain/Grid/Grid")
    assert len(grids) == len(run.times)
    for k, g in enumerate(grids):
        assert float(g.find("Time").get("Value")) == run.times[k]
        assert g.find("Topology").get("Dimensions") == "10 12 16"
        spacing = [float(v) for v in g.findall("Geometry/DataItem")[1].text.split()]
        assert np.allclose(spacing, [35.0 / 10, 35.0 / 12, 35.0 / 16])
        attr = next(a for a in g.findall("Attribute") if a.get("Name") == "phi")
        sel, src = attr.find("DataItem").findall("DataItem")
        start, stride, count = np.array(sel.text.split(), dtype=int).reshape(3, 4)
        file, path = src.text.split(":")
        with h5py.File(out / file, "r") as f:
            ds = f[path]
            slab = ds[tuple(slice(b, b + c * s, s) for b, s, c in zip(start, stride, count))]
        assert np.array_equal(slab.reshape(10, 12, 16), run.snapshots("phi")[k])


def test_an_adaptive_run_refines_its_working_grid_and_keeps_snapshots_on_the_scene_grid(cli, tmp_path):
    # S1 from its modes, started at n = 128: it refines three times on the way to its
    # singularity (t0 ≈ 4.03) and ends as a confirmed blow-up; Python and the CLI agree
    sets = {"domain.n": 128, "domain.adaptive": True, "domain.n_max": 1024}
    sim = Simulation(Scene.from_toml("s1_modes", **sets)).run()
    assert sim.status == "blowup"
    assert sim.refinements == 3
    assert sim.x.shape == (1024,) and sim.fields["phi"].shape == (1024,)
    assert sim.snapshot_x.shape == (128,)
    snaps = sim.snapshots("phi")
    assert snaps.shape[1] == 128
    # the last snapshot is the working field at the starting grid's points
    assert np.allclose(snaps[-1], sim.fields["phi"][::8], rtol=0, atol=1e-12)
    verdict = sim.summary["blowup"]["verdict"]
    assert verdict["confirmed"] and verdict["n_reached"] == 1024
    sim.save(tmp_path / "py.h5")
    out = tmp_path / "cli"
    args = sum((["--set", f"{k}={str(v).lower()}"] for k, v in sets.items()), [])
    r = subprocess.run([cli, "run", "s1_modes", *args, "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 4, r.stderr
    a, _, _ = _h5(out / "run.h5")
    b, _, _ = _h5(tmp_path / "py.h5")
    assert a["diagnostics/n"][-1] == 1024
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_run_reports_progress_and_forgets_the_previous_calls_schedule():
    sim = Simulation(Scene.from_toml("s1", **S1_SMALL))
    seen = []
    sim.run(t_end=0.5, every=0.1, progress=lambda t, t_end: seen.append((t, t_end)))
    assert seen and seen[-1] == (sim.t, 0.5) and all(b == 0.5 for _, b in seen)
    assert [round(t, 12) for t, _ in seen[:-1]] == [round(0.1 * k, 12) for k in range(1, 6)]
    # a later call without `every` snapshots at the scene's output.every again
    every = float(sim.scene.info()["every"])
    n0 = len(sim.times)
    sim.run(t_end=0.5 + 4 * every)
    assert np.allclose(np.diff(sim.times[n0 - 1:]), every), sim.times[n0 - 1:]


def test_run_after_the_end_warns_why_it_does_nothing():
    sim = Simulation(Scene.from_toml("s1_modes", **{"domain.n": 256}))
    sim.run()
    assert sim.status == "blowup"
    t = sim.t
    with pytest.warns(RuntimeWarning, match="status 'blowup'"):
        sim.run(t_end=10.0)
    assert sim.t == t


def test_a_sweep_reports_progress_per_batch_and_batches_for_an_executor():
    from concurrent.futures import ThreadPoolExecutor

    spec = {"scene": "s1", "kind": "linear",
            "axis": [{"key": "params.zeta_rel", "values": [-2.0, 0.0, 2.0]}, {"key": "params.k4", "values": [0.5, 1.0, 2.0]}]}
    whole = stresslet.sweep(spec)
    seen = []
    parts = stresslet.sweep(spec, batch=4, progress=lambda d, n: seen.append((d, n)))
    _same(whole, parts)
    assert seen == [(4.0, 9.0), (8.0, 9.0), (9.0, 9.0)]

    class Counting(ThreadPoolExecutor):
        submitted = 0

        def submit(self, *a, **k):
            Counting.submitted += 1
            return super().submit(*a, **k)

    with Counting(2) as ex:
        _same(whole, stresslet.sweep(spec, executor=ex, batch=3))
    assert Counting.submitted == 3
    with pytest.raises(ValueError, match="batch"):
        stresslet.sweep(spec, batch=0)


def test_progress_true_draws_a_tqdm_bar(capsys):
    pytest.importorskip("tqdm")
    Simulation(Scene.from_toml("s1", **S1_SMALL)).run(progress=True)
    stresslet.sweep({"scene": "s1", "kind": "linear", "axis": [{"key": "params.k4", "values": [0.5, 1.0]}]},
                    progress=True)
    err = capsys.readouterr().err
    assert "s1" in err and "sweep" in err and "points" in err, err


def test_open_reads_a_cli_run_with_its_coordinates(cli, tmp_path):
    out = tmp_path / "s1"
    r = subprocess.run([cli, "run", "s1", "--set", "domain.n=128", "--set", "time.t_end=1.0", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    run = stresslet.open(out)
    f = _h5(out / "run.h5")[0]
    assert np.array_equal(run.times, f["t"][:]) and np.array_equal(run.x, f["x"][:]) and run.y is None
    assert np.array_equal(run.snapshots("phi"), f["fields/phi"][:])
    assert np.array_equal(run.diagnostics["dt"], f["diagnostics/dt"][:])
    assert run.status == "completed" and run.summary["status"] == "completed"
    assert len(Simulation(run.scene).x) == 128
    assert "completed" in repr(run)
    with pytest.raises(KeyError, match="phi"):
        run.snapshots("psi")
    with pytest.raises(KeyError, match="phi"):
        run.snapshot("psi", 0)
    assert np.array_equal(run.snapshot("rho", 0), f["fields/rho"][0])
    with pytest.raises(FileNotFoundError):
        stresslet.open(tmp_path / "nothing")
    xr = pytest.importorskip("xarray")
    ds = run.to_xarray()
    assert isinstance(ds, xr.Dataset) and ds["phi"].dims == ("t", "x")
    assert np.array_equal(ds["t"].values, run.times) and np.array_equal(ds["x"].values, run.x)
    # a plane: (t, y, x)
    sim = Simulation(Scene.from_toml("chains_2d", **{"domain.nx": 32, "domain.ny": 16, "time.t_end": 0.5}))
    sim.run()
    sim.save(str(tmp_path / "plane.h5"))
    plane = stresslet.open(tmp_path / "plane.h5")
    assert plane.snapshots("phi").shape == (len(plane.times), 16, 32)
    assert np.array_equal(plane.snapshots("phi"), sim.snapshots("phi"))
    assert plane.to_xarray()["phi"].dims == ("t", "y", "x")
    # the last state on a plane is (ny, nx), as the snapshots are
    assert _h5(tmp_path / "plane.h5")[0]["final/phi"].shape == (16, 32)
    # netCDF readers see the axes too: t, x (and y) are HDF5 dimension scales of the fields
    with h5py.File(out / "run.h5", "r") as f:
        assert f["x"].is_scale and f["t"].is_scale
        assert [list(d.keys()) for d in f["fields/phi"].dims] == [["t"], ["x"]]
        assert [list(d.keys()) for d in f["final/phi"].dims] == [["x"]]
    pytest.importorskip("h5netcdf")
    nc = xr.open_dataset(out / "run.h5", engine="h5netcdf")
    assert nc["phi"].dims == ("t", "x")
    assert np.array_equal(nc["t"].values, run.times) and np.array_equal(nc["x"].values, run.x)
    assert np.array_equal(nc["phi"].values, run.snapshots("phi"))
    assert xr.open_dataset(out / "run.h5", engine="h5netcdf", group="final")["phi"].dims == ("x",)
    pl = xr.open_dataset(tmp_path / "plane.h5", engine="h5netcdf")
    assert pl["phi"].dims == ("t", "y", "x") and pl["y"].size == 16 and pl["x"].size == 32


def test_scene_repr_on_a_plane_and_the_ill_posed_error_name_python_terms():
    r = repr(Scene.from_toml("chains_2d", **{"domain.nx": 64}))
    assert "Lx=35.0" in r and "Ly=35.0" in r and "nx=64" in r and "ny=128" in r, r
    assert "n=512" in repr(Scene.from_toml("s1"))
    with pytest.raises(ValueError) as e:
        Simulation(Scene.from_toml("s3", **{"params.eta": 0}))
    assert "allow_ill_posed=True" in str(e.value) and "--allow-ill-posed" not in str(e.value)


def test_a_sweep_into_a_directory_equals_the_cli_and_resumes(tmp_path):
    whole = stresslet.sweep(SWEEP)
    d = tmp_path / "sw"
    seen = []
    on_disk = stresslet.sweep(SWEEP, out=d, progress=lambda done, n: seen.append(done))
    _same(whole, on_disk)
    assert (d / "sweep.h5").exists() and (d / "phase_diagram.png").exists()
    assert seen and seen[-1] == 6
    # as if interrupted after three points: the resume computes the rest, same rows
    lines = (d / "points.csv").read_text().splitlines()
    (d / "points.csv").write_text("\n".join(lines[:4]) + "\n")
    _same(whole, stresslet.sweep(SWEEP, out=d, resume=True))
    # a directory holds one sweep: another one is refused, naming it
    with pytest.raises(ValueError, match="sweep"):
        stresslet.sweep({**SWEEP, "set": {"domain.n": 64, "time.t_end": 50.0}}, out=d, resume=True)
    with pytest.raises(ValueError, match="out=DIR"):
        stresslet.sweep(SWEEP, resume=True)


def test_continuation_matches_the_cli_and_starts_at_the_linear_hopf_point(cli, tmp_path):
    scene = Scene.from_toml("travelling", **{"domain.n": 64, "params.zeta_avg": 3.4})
    b = stresslet.continuation(scene, "params.zeta_avg", 3.6, hopf=5, ds=1e-4, max_points=4, out=tmp_path / "py")
    assert b["kind"] == "travelling waves" and b["stop"] == "max_points"
    p, c = b["params.zeta_avg"], b["c"]
    assert p.shape == (4,) and b["fields"]["phi"].shape == (4, 64)
    # the first wave sits at the Hopf point and turns at the linear frequency
    lam = stresslet.linear.dispersion(Scene.from_toml("travelling", **{"params.zeta_avg": b["hopf"]["p"]}), 2 * np.pi * 5 / 35.0)
    assert abs(lam[0].real) < 1e-10
    assert abs(abs(c[0]) * 2 * np.pi * 5 / 35.0 - abs(lam[0].imag)) < 1e-6
    # the CLI computes the same branch, to the digits it writes
    out = tmp_path / "cli"
    subprocess.run([cli, "continue", "travelling", "--set", "domain.n=64", "--set", "params.zeta_avg=3.4",
                    "--param", "params.zeta_avg", "--to", "3.6", "--hopf", "5", "--ds", "1e-4",
                    "--max-points", "4", "--out", str(out)], check=True, capture_output=True)
    rows = np.genfromtxt(out / "branch.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    np.testing.assert_allclose(rows["paramszeta_avg"], p, rtol=1e-11)
    np.testing.assert_allclose(rows["c"], c, rtol=1e-11)
    assert (tmp_path / "py" / "branch.h5").is_file()
    with pytest.raises(ValueError, match="exactly one start"):
        stresslet.continuation(scene, "params.zeta_avg", 3.6)
    with pytest.raises(ValueError, match="param = domain.L"):
        stresslet.continuation(scene, "domain.L", 40.0, hopf=True)
    # steady patterns: the stationary bifurcation of S1's box mode 1, c zero to round-off
    s1 = Scene.from_toml("s1", **{"domain.n": 64, "params.zeta_avg": 0.2})
    st = stresslet.continuation(s1, "params.zeta_avg", 0.4, steady=1, ds=1e-3, max_points=3)
    assert st["hopf"]["omega"] == 0.0 and np.all(np.abs(st["c"]) < 1e-12)
    lam = stresslet.linear.dispersion(Scene.from_toml("s1", **{"params.zeta_avg": st["hopf"]["p"]}), 2 * np.pi / 35.0)
    assert abs(lam[0].real) < 1e-10 and lam[0].imag == 0.0
    with pytest.raises(ValueError, match="not periodic orbits"):
        stresslet.continuation(s1, "params.zeta_avg", 0.4, steady=1, orbit=True)


def test_a_free_cell_from_python_is_the_cli_run_with_its_anchors_reactions(cli, tmp_path):
    sets = {"domain.nx": 48, "domain.ny": 48, "time.t_end": 0.2, "output.every": 0.1, "space.parallel": False}
    sim = Simulation(Scene.from_toml("cell_web", **sets)).run()
    a, out = _saved_and_cli_files(cli, tmp_path, sim, "cell_web", sets)
    assert "final/ux" in a and "final/uy" in a
    # the summary's cell entry: four anchors whose reactions sum to the substrate's friction
    # (the same state gives the same solve, from the preconditioner's answer: the same bits)
    cell = sim.summary["cell"]
    written = json.loads((out / "summary.json").read_text())["cell"]
    for key in ("anchor_forces", "anchor_force_sum", "substrate_friction"):
        assert cell[key] == written[key], key
    forces = np.array(cell["anchor_forces"])
    assert forces.shape == (4, 2)
    assert np.allclose(forces.sum(axis=0), cell["substrate_friction"], rtol=1e-6, atol=1e-9 * abs(forces).max())


# reliability, round three: the Python side of the adversary's list (crates/cli/tests/adversary3.rs
# has the rest; docs/reliability.md the table)


def _python(code, timeout=120, ulimit_kb=None):
    """Runs `code` in a fresh interpreter (a hang is caught by the timeout, an abort by the code)."""
    cmd = [sys.executable, "-c", code]
    if ulimit_kb is not None:
        cmd = ["bash", "-c", f"ulimit -v {ulimit_kb} && exec \"$0\" \"$@\"", *cmd]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def test_round3_item02_a_fifo_is_refused_not_read_forever(tmp_path):
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    for call in ("stresslet.Scene.from_toml", "stresslet.sweep"):
        r = _python(f"import stresslet\ntry:\n    {call}({str(fifo)!r})\nexcept ValueError as e:\n    print('refused:', e)\n", timeout=60)
        assert r.returncode == 0, r.stderr
        assert "refused:" in r.stdout and "FIFO" in r.stdout, r.stdout + r.stderr


def test_round3_item04_a_simulation_reads_the_address_space_limit():
    code = (
        "import stresslet\n"
        "s = stresslet.Scene.from_toml('chains_3d', **{'domain.nx': 128, 'domain.ny': 128, 'domain.nz': 128})\n"
        "try:\n    stresslet.Simulation(s)\nexcept ValueError as e:\n    print('refused:', e)\n"
    )
    # the interpreter and numpy need their own address space: 3 GB leaves too little for 128³
    r = _python(code, timeout=120, ulimit_kb=3_000_000)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "refused:" in r.stdout and "domain.nx" in r.stdout and "ulimit -v" in r.stdout, r.stdout


def test_round3_item05_run_applies_the_clis_bounds_on_output_and_memory():
    sim = Simulation(Scene.from_toml("s1", **{"domain.n": 64}))
    with pytest.raises(ValueError, match=r"every = 1e-300: .*snapshots, more than 1e7"):
        sim.run(t_end=1e300, every=1e-300)
    with pytest.raises(ValueError, match=r"t_end = 1e300: .*steps at least"):
        sim.run(t_end=1e300, every=1e299)
    # a schedule that fits still runs
    sim.run(t_end=0.1, every=0.05)
    assert sim.t == pytest.approx(0.1)


def test_round3_item13_a_run_being_written_is_named_with_its_writer(cli, tmp_path):
    out = tmp_path / "live"
    p = subprocess.Popen(
        [cli, "run", "s1", "--set", "domain.n=2048", "--set", "time.t_end=1000",
         "--set", "blowup.enabled=false", "--set", 'params.unbinding="exponential"', "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.time() + 60
        while not (out / "run.h5").exists():
            assert time.time() < deadline
            time.sleep(0.02)
        time.sleep(0.3)
        with pytest.raises(ValueError) as e:
            stresslet.open(out)
        assert "a run is writing this file" in str(e.value) and f"pid {p.pid}" in str(e.value), str(e.value)
        assert "errno = 11" not in str(e.value)
    finally:
        p.send_signal(signal.SIGINT)
        p.wait(timeout=60)


def test_round3_item14_a_corrupt_summary_warns_and_a_fifo_is_named(cli, tmp_path):
    out = tmp_path / "r"
    subprocess.run([cli, "run", "s1", "--set", "domain.n=64", "--set", "time.t_end=0.2", "--out", str(out)],
                   check=True, capture_output=True)
    (out / "summary.json").write_text('{"status": "compl')
    with pytest.warns(UserWarning, match="summary.json"):
        run = stresslet.open(out)
    assert run.summary is None and run.status == "completed" and len(run.times) > 1
    fifo = tmp_path / "pipe.h5"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="FIFO"):
        stresslet.open(fifo)


def test_round3_item15_continuation_errors_name_python_keywords_and_short_numbers():
    scene = Scene.from_toml("travelling", **{"params.zeta_avg": 3.4, "domain.n": 64})
    with pytest.raises(ValueError) as e:
        stresslet.continuation(scene, "params.zeta_avg", 1e300, hopf=5, max_points=3)
    msg = str(e.value)
    assert "1e300" in msg and len(msg) < 400, msg
    with pytest.raises(ValueError) as e:
        stresslet.continuation(scene, "params.zeta_avg", 3.4, hopf=5, max_points=3)
    msg = str(e.value)
    assert msg.startswith("to = 3.4: must be finite") and "--to" not in msg, msg
    with pytest.raises(ValueError) as e:
        stresslet.continuation(scene, "params.zeta_avg", 3.6, hopf=5, ds_max=1e-300)
    msg = str(e.value)
    assert "ds_max = 1e-300" in msg and "--ds" not in msg, msg


def test_a_moving_mesh_run_from_python_equals_the_cli_run_and_opens_on_its_nodes(cli, tmp_path):
    sets = {"space.method": "moving", "domain.n": 64, "time.t_end": 2.0, "output.every": 0.5}
    out = tmp_path / "cli"
    args = sum((["--set", f"{k}={v}"] for k, v in sets.items()), [])
    r = subprocess.run([cli, "run", "s1_modes", *args, "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    sim = Simulation(Scene.from_toml("s1_modes", **sets)).run()
    mesh = sim.mesh
    assert mesh.shape == (5, 64) and np.all(np.diff(mesh, axis=1) > 0)
    assert np.all((mesh >= 0) & (mesh < 35.0))
    # the nodes moved: the first snapshot's are not the last's
    assert np.abs(mesh[-1] - mesh[0]).max() > 1e-3
    sim.save(tmp_path / "py.h5")
    a, _, _ = _h5(out / "run.h5")
    b, _, _ = _h5(tmp_path / "py.h5")
    assert sorted(a) == sorted(b) and "mesh/x" in a
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    run = stresslet.open(out)
    assert run.moving and np.array_equal(run.mesh, mesh)
    assert np.array_equal(run.snapshots("phi"), sim.snapshots("phi"))
    assert "moving mesh of 64 nodes" in repr(run)
    xr = pytest.importorskip("xarray")
    ds = run.to_xarray()
    assert ds["phi"].dims == ("t", "node") and ds["x"].dims == ("t", "node")
    assert np.array_equal(ds["x"].values, mesh)
    # a fixed grid has no mesh
    assert Simulation(Scene.from_toml("s1", **{"domain.n": 32, "time.t_end": 0.1})).run().mesh is None
