"""The joint profile of two delays on one record through Dask (issue 43), measured against
the same fit in one process: `Scenario.fit` (rayon on every core) and
`tdfilter.dask.profile_grid` on a LocalCluster of two single-threaded workers
(RAYON_NUM_THREADS=1 in each, so a worker is one core), the grid's 21 rows in two blocks.

The record is benches/two_delays.sh's: examples/elnino-two-delays.toml simulated for 6,000
months at a = 0.2, b = -0.3 (h = 1), c = -0.15 (h2 = 6), seed 1; `fit=["a", "b", "c"]`,
`delay={"h": "1:21", "h2": "4:24"}` (441 pairs). Each way runs three times; the median wall
time is printed, with the largest difference of the two grids' log-likelihoods.

    pip install "./crates/tdfilter-py[dask]"; python benches/two_delays_dask.py
"""
import os
import pathlib
import statistics
import time
import warnings

import numpy as np

import tdfilter
import tdfilter.dask

ROOT = pathlib.Path(__file__).resolve().parents[1]
TEXT = (ROOT / "examples/elnino-two-delays.toml").read_text()
TEXT = TEXT.replace("horizon = 731.0", "horizon = 5999.0").replace(
    "history = [0.0]", "history = [0.0]\nparameters = { a = 0.2, b = -0.3, c = -0.15 }")
GRID = {"h": "1:21", "h2": "4:24"}
FIT = ["a", "b", "c"]
REPEATS = 3


def timed(f):
    walls, out = [], None
    for _ in range(REPEATS):
        t = time.perf_counter()
        out = f()
        walls.append(time.perf_counter() - t)
    return out, statistics.median(walls), walls


def main():
    s = tdfilter.Scenario.from_toml(TEXT)
    run = s.simulate(seed=1)
    t, y = np.asarray(run["t"]), np.asarray(run["y1"])
    warnings.simplefilter("ignore", tdfilter.TdfilterWarning)
    here, one, walls1 = timed(lambda: s.fit(t, y, delay=GRID, fit=FIT).to_dict())
    print(f"one process (rayon, {os.cpu_count()} cores): {one:.2f} s  (runs {', '.join(f'{w:.2f}' for w in walls1)})")
    os.environ["RAYON_NUM_THREADS"] = "1"    # the workers' processes inherit it
    import distributed
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        there, two, walls2 = timed(lambda: tdfilter.dask.profile_grid(
            s, t, y, delay=GRID, fit=FIT, client=client, blocks=2).to_dict())
    a, b = np.array(here["joint"]["loglik"], float), np.array(there["joint"]["loglik"], float)
    print(f"Dask, 2 workers x 1 thread, 2 blocks of rows: {two:.2f} s  (runs {', '.join(f'{w:.2f}' for w in walls2)})")
    print(f"ratio Dask / one process: {two / one:.2f}; max |dl| over the grid {np.nanmax(np.abs(a - b)):.2e}; "
          f"evaluations {here['evaluations']} / {there['evaluations']}")


if __name__ == "__main__":
    main()
