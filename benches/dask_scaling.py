"""Dask scale-out of `tdfilter.dask.compare`, measured: runs per second in one process
(rayon on every core) and on LocalClusters of 1 and 2 single-threaded workers
(RAYON_NUM_THREADS=1 in each, so a worker is one core), and the overhead per task.

    pip install ./crates/tdfilter-py[dask]; python benches/dask_scaling.py
"""
import os
import pathlib
import time

import distributed

import tdfilter
import tdfilter.dask

ROOT = pathlib.Path(__file__).resolve().parents[1]
s = tdfilter.Scenario.load(ROOT / "examples/consistent-h1.toml")
EST = ["gaussian-closure", "ekf"]
RUNS = 64


def timed(f):
    t = time.perf_counter()
    out = f()
    return out, time.perf_counter() - t


def main():
    _, one = timed(lambda: s.compare(RUNS, estimators=EST))
    print(f"one process (rayon, {os.cpu_count()} cores): {RUNS / one:.1f} runs/s")
    for workers in (1, 2):
        with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                                      env={"RAYON_NUM_THREADS": "1"}) as cluster, distributed.Client(cluster) as c:
            tdfilter.dask.compare(s, 2, EST, client=c, chunk=1)  # warm the workers
            _, wall = timed(lambda: tdfilter.dask.compare(s, RUNS, EST, client=c, chunk=4))
            print(f"LocalCluster, {workers} worker(s): {RUNS / wall:.1f} runs/s ({RUNS // 4} tasks of 4 runs)")
            if workers == 2:
                # overhead per task: tasks of one tiny run against the same runs in one task
                tiny = s.with_delay(0.005)
                _, many = timed(lambda: tdfilter.dask.compare(tiny, 40, ["gaussian-closure"], client=c, chunk=1))
                _, few = timed(lambda: tdfilter.dask.compare(tiny, 40, ["gaussian-closure"], client=c, chunk=20))
                print(f"overhead per task: {(many - few) / (40 - 2) * 1e3:.1f} ms (40 one-run tasks {many:.2f} s, 2 tasks {few:.2f} s)")


if __name__ == "__main__":
    main()
