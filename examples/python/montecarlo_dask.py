# %% [markdown]
# # A Monte Carlo study on Dask
#
# 2,000 independent records of the consistent example, the gaussian-closure and the exact
# augmented Kalman filter on each, spread over a local cluster; the merged summary equals
# the one-process `Scenario.compare` bit for bit (wall times excepted).
#
#     pip install "./crates/tdfilter-py[dask]"
#     python examples/python/montecarlo_dask.py
#
# On a Slurm or PBS cluster replace the LocalCluster by dask-jobqueue's (docs/scale-out.md).

# %%
import pathlib

import distributed

import tdfilter
import tdfilter.dask


def main() -> None:
    here = pathlib.Path(__file__).resolve().parents[1]
    s = tdfilter.Scenario.load(here / "consistent-h1.toml")

    # %% a cluster of single-core workers
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, env={"RAYON_NUM_THREADS": "1"},
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        summary = tdfilter.dask.compare(s, 2000, ["gaussian-closure", "ekf"], client=client, chunk=100)

    # %% the table of `tdfilter compare -o`
    cols = summary.columns
    j = cols.index("rmse_horizon")
    for row in summary.rows:
        print(f"{row[0]:>17} {row[1]:>6}  RMSE over the horizon {row[j]:.4f}   final mean {row[j + 1]:+.4f}")
    summary.to_csv("montecarlo.csv")
    print("runs:", summary.runs[0][0], "to", summary.runs[-1][1], "- wrote montecarlo.csv")


if __name__ == "__main__":
    main()
