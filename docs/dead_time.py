#!/usr/bin/env python3
"""The dead-time study of docs/identification.md (and docs/data/dead-time.json).

For each seed: simulate examples/dead-time.toml (a first-order plant with dead time driven
by a PRBS, model.md §12; the true dead time 1.55 lies between two samples) with that seed,
then fit it as a user would: locate the dead time on a grid of whole steps, then profile a
grid of 0.01 around the best candidate,

    tdfilter fit examples/dead-time.toml --observations REC --input-delay 0.5:3.0:0.1 \\
        --fit a,g,s,sigma_v --json
    tdfilter fit examples/dead-time.toml --observations REC --input-delay LO:HI:0.01 \\
        --fit a,g,s,sigma_v --json            # LO, HI: the best candidate -+ 0.2

and count how often each 95 % interval holds the truth: the dead time's likelihood-ratio
interval, the Wald intervals of a and g, and those of the static gain K = -g/a and the
time constant T = -1/a by the delta method with the fit's correlation matrix.
Run from the repository root after `cargo build --profile release-lto`:

    python3 docs/dead_time.py [SEEDS]        # default 200 seeds; ~10 min on 2 cores
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from multiprocessing import Pool

T = os.environ.get("TDFILTER", "target/release-lto/tdfilter")  # the binary
SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 200
SCENARIO = "examples/dead-time.toml"
TRUTH = {"tau": 1.55, "a": -0.5, "g": 0.5, "K": 1.0, "T": 2.0}
GRID = "0.5:3.0:0.1"
FINE = 0.01   # the second grid's step, over the best candidate -+ 0.2


def one(seed):
    with tempfile.TemporaryDirectory() as d:
        rec = os.path.join(d, "rec.csv")
        subprocess.run([T, "simulate", SCENARIO, "--seed", str(seed), "-o", rec],
                       check=True, capture_output=True)
        def fit(grid):
            out = subprocess.run([T, "fit", SCENARIO, "--observations", rec, "--input-delay", grid,
                                  "--fit", "a,g,s,sigma_v", "--json"],
                                 check=True, capture_output=True, text=True)
            return json.loads(out.stdout)
        started = time.time()
        coarse = fit(GRID)
        best = coarse["delay"]["grid_best"]["delay"]
        lo, hi = max(0.0, best - 0.2), best + 0.2
        j = fit(f"{lo:.2f}:{hi:.2f}:{FINE}")
        seconds = time.time() - started
    p = j["parameters"]
    a, g = p["a"]["estimate"], p["g"]["estimate"]
    sa, sg = p["a"]["se"], p["g"]["se"]
    names = j["correlation"]["names"]
    r = j["correlation"]["matrix"][names.index("a")][names.index("g")]
    # delta method: K = -g/a, T = -1/a
    K, Tc = -g / a, -1.0 / a
    dK = [g / a**2, -1.0 / a]            # dK/da, dK/dg
    var_K = (dK[0] * sa) ** 2 + (dK[1] * sg) ** 2 + 2 * dK[0] * dK[1] * r * sa * sg
    se_K, se_T = math.sqrt(max(var_K, 0.0)), sa / a**2
    lo, hi = j["delay"]["ci95"]
    return {
        "seed": seed,
        "tau": j["delay"]["estimate"], "tau_ci": [lo, hi],
        "tau_coarse": coarse["delay"]["estimate"], "tau_coarse_ci": coarse["delay"]["ci95"],
        "a": a, "a_ci": p["a"]["ci95"], "g": g, "g_ci": p["g"]["ci95"],
        "K": K, "K_se": se_K, "T": Tc, "T_se": se_T,
        "warnings": j["warnings"], "seconds": seconds,
    }


def inside(ci, truth):
    lo, hi = ci
    return (lo is None or lo <= truth) and (hi is None or truth <= hi)


def main():
    started = time.time()
    with Pool(2) as pool:
        runs = pool.map(one, range(1, SEEDS + 1))
    n = len(runs)
    cover = {
        "tau": sum(inside(x["tau_ci"], TRUTH["tau"]) for x in runs),
        "a": sum(inside(x["a_ci"], TRUTH["a"]) for x in runs),
        "g": sum(inside(x["g_ci"], TRUTH["g"]) for x in runs),
        "K": sum(abs(x["K"] - TRUTH["K"]) <= 1.96 * x["K_se"] for x in runs),
        "T": sum(abs(x["T"] - TRUTH["T"]) <= 1.96 * x["T_se"] for x in runs),
    }
    mean = {k: sum(x[k] for x in runs) / n for k in ["tau", "a", "g", "K", "T"]}
    sd = {k: math.sqrt(sum((x[k] - mean[k]) ** 2 for x in runs) / (n - 1)) for k in mean}
    se = {"K": sum(x["K_se"] for x in runs) / n, "T": sum(x["T_se"] for x in runs) / n}
    summary = {
        "seeds": n, "truth": TRUTH, "grid": GRID, "fine_step": FINE,
        "coverage": {k: v / n for k, v in cover.items()},
        "mean": mean, "sd": sd, "mean_se": se,
        "tau_coarse_coverage": sum(inside(x["tau_coarse_ci"], TRUTH["tau"]) for x in runs) / n,
        "tau_ci_width": sum(x["tau_ci"][1] - x["tau_ci"][0] for x in runs
                            if None not in x["tau_ci"]) / n,
        "seconds_per_fit": sum(x["seconds"] for x in runs) / n,
        "wall_seconds": time.time() - started,
    }
    os.makedirs("docs/data", exist_ok=True)
    with open("docs/data/dead-time.json", "w") as f:
        json.dump({"summary": summary, "runs": runs}, f, indent=1)
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
