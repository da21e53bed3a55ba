"""The cost of leaving the machine: a sweep run here, on a Dask local cluster one point per
task, and on the same cluster in batches (stresslet.sweep's default, 32 tasks).

    python python/benchmarks/dask_sweep.py [--points-per-axis 9]

Prints the wall time of each and the ratios; the three results are checked to be equal.
"""

import argparse
import time

import numpy as np

import stresslet


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    import distributed

    spec = {
        "scene": "s3",
        "kind": "nonlinear",
        "set": {"domain.n": 64, "time.t_end": 100.0},
        "axis": [
            {"key": "params.B", "linspace": [2.0, 10.0, 9]},
            {"key": "params.zeta_avg", "linspace": [1.0, 5.0, 17]},
        ],
    }
    t = time.perf_counter()
    local = stresslet.sweep(spec, progress=False)
    t_local = time.perf_counter() - t
    with distributed.LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            ex = client.get_executor()
            stresslet.sweep({**spec, "axis": spec["axis"][:1]}, executor=ex, progress=False)  # warm the workers
            t = time.perf_counter()
            one = stresslet.sweep(spec, executor=ex, batch=1, progress=False)
            t_one = time.perf_counter() - t
            t = time.perf_counter()
            batched = stresslet.sweep(spec, executor=ex, progress=False)
            t_batched = time.perf_counter() - t
    for other in (one, batched):
        for k in local:
            if k != "wall_seconds":
                assert np.array_equal(local[k], other[k], equal_nan=local[k].dtype.kind == "f"), k
    n = len(local["id"])
    print(f"{n} points: local {t_local:.2f} s; Dask, one point per task {t_one:.2f} s "
          f"({t_one / t_local:.2f}x local); Dask, 32 batches {t_batched:.2f} s ({t_batched / t_local:.2f}x local)")


if __name__ == "__main__":
    main()
