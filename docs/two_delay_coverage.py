#!/usr/bin/env python3
"""The coverage study of two state delays (issue 43; docs/identification.md, "Several
delays").

Records come from docs/coarse_sim.py two-delays -- an independent simulator (numpy only, no
tdfilter code): Euler-Maruyama on 50 sub-steps a sample of

    dx = (a x(t) + b x(t - h) + c x(t - h2)) dt + s dW,   y_k = x(t_k) + v_k,   sd v_k = sigma_v,

a = -1, b = -0.8, h = 0.4, c = 0.5, h2 = 1.5, s = 1, sigma_v = 0.3, dt = 0.05, 2000 samples.
Each record is fitted with `tdfilter fit --json` as a user would, the two delays profiled
jointly with three constants:

    fit docs/data/two-delays.toml --observations REC --delay h=0.2:0.6:0.05 \
        --delay h2=1.1:1.9:0.1 --fit b,c,s

and counted: each delay's 95 % likelihood-ratio interval (the other maximised out; an open
end covers), the pair's 95 % region (the true pair's cell at or above `joint.region95`),
and each constant's interval (none -- an optimum on an edge -- does not cover). A fit that
fails is recorded with the last line of its stderr and counted as an error.

    python docs/two_delay_coverage.py [SEEDS]      # seeds 0..SEEDS-1, default 200

Environment: TDFILTER (default target/release-lto/tdfilter), SEED_START (default 0),
OUT_SUFFIX (appended to docs/data/two-delays-coverage$OUT_SUFFIX.json). The fits run two at
a time, `nice -n 10`, each with RAYON_NUM_THREADS=1.
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from multiprocessing import Pool

sys.dont_write_bytecode = True   # no docs/__pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import coarse_sim  # noqa: E402
from coarse_coverage import covers  # noqa: E402  (an open end covers a delay)

T = os.environ.get("TDFILTER", "target/release-lto/tdfilter")
SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 200
SEED_START = int(os.environ.get("SEED_START", "0"))
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data",
                   "two-delays-coverage" + os.environ.get("OUT_SUFFIX", "") + ".json")
SCENARIO = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "two-delays.toml")
GRIDS = ["h=0.2:0.6:0.05", "h2=1.1:1.9:0.1"]
FIT = "b,c,s"
P = coarse_sim.TWO_DELAYS
TRUTH = {"delay": P["h"], "delay2": P["h2"], "b": P["b"], "c": P["c"], "s": P["s"]}


def one(seed):
    out = {"seed": seed}
    with tempfile.TemporaryDirectory() as d:
        rec = os.path.join(d, "rec.csv")
        coarse_sim.simulate("two-delays", seed, rec)
        cmd = ["nice", "-n", "10", T, "fit", SCENARIO, "--observations", rec, "--fit", FIT, "--json"]
        for g in GRIDS:
            cmd += ["--delay", g]
        started = time.time()
        p = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, RAYON_NUM_THREADS="1"))
        out["seconds"] = time.time() - started
    if p.returncode != 0:
        lines = [l for l in p.stderr.strip().splitlines() if l.strip()]
        out["error"] = lines[-1] if lines else f"exit {p.returncode}"
        return out
    j = json.loads(p.stdout)
    out["delays"] = {k: {"estimate": j[k]["estimate"], "ci95": j[k]["ci95"],
                         "grid_best": j[k]["grid_best"]["delay"]} if j.get(k) else None
                     for k in ("delay", "delay2")}
    grid_h, grid_h2 = j["joint"]["delays"], j["joint"]["delay2s"]
    cell = j["joint"]["loglik"][min(range(len(grid_h2)), key=lambda i: abs(grid_h2[i] - P["h2"]))][
        min(range(len(grid_h)), key=lambda i: abs(grid_h[i] - P["h"]))]
    out["region"] = cell is not None and j["joint"]["region95"] is not None and cell >= j["joint"]["region95"]
    out["parameters"] = {k: {"estimate": v["estimate"], "se": v["se"], "ci95": v["ci95"]}
                         for k, v in j["parameters"].items()}
    out["loglik"], out["evaluations"], out["warnings"] = j["loglik"], j["evaluations"], j["warnings"]
    return out



def summarise(runs):
    ok = [r for r in runs if "error" not in r]
    n = len(ok)
    s = {"seeds": len(runs), "fits": n, "errors": len(runs) - n,
         "error_lines": sorted({r["error"] for r in runs if "error" in r}),
         "seconds_per_fit": sum(r["seconds"] for r in runs) / max(len(runs), 1),
         "region_coverage": sum(r["region"] for r in ok) / n if n else float("nan"),
         "quantities": {}}
    for q, t in TRUTH.items():
        if q.startswith("delay"):
            got = [r["delays"][q] for r in ok]
            est = [g["estimate"] for g in got if g]
            cov = [g is not None and covers(g["ci95"], t, True) for g in got]
            opens = sum(g is not None and None in g["ci95"] for g in got)
            ses = []
        else:
            est = [r["parameters"][q]["estimate"] for r in ok]
            cov = [covers(r["parameters"][q]["ci95"], t, False) for r in ok]
            ses = [r["parameters"][q]["se"] for r in ok if r["parameters"][q]["se"] is not None]
            opens = 0
        mean = sum(est) / len(est) if est else float("nan")
        sd = math.sqrt(sum((e - mean) ** 2 for e in est) / (len(est) - 1)) if len(est) > 1 else float("nan")
        s["quantities"][q] = {"truth": t, "mean": mean, "sd": sd,
                              "mean_se": sum(ses) / len(ses) if ses else None,
                              "coverage": sum(cov) / n if n else float("nan"),
                              "covered": sum(cov), "open_intervals": opens}
    return s


def main():
    seeds = list(range(SEED_START, SEED_START + SEEDS))
    with Pool(2) as pool:
        runs = pool.map(one, seeds, chunksize=1)
    s = summarise(runs)
    with open(OUT, "w") as f:
        json.dump({"summary": s, "runs": runs}, f, indent=1)
    print(f"{s['fits']} fits of {s['seeds']} seeds, {s['errors']} errors, "
          f"{s['seconds_per_fit']:.2f} s per fit; the pair's 95 % region covers "
          f"{100 * s['region_coverage']:.1f} %")
    print("| quantity | truth | mean | sd over seeds | mean se | coverage |")
    print("|---|---|---|---|---|---|")
    for q, v in s["quantities"].items():
        se = "—" if v["mean_se"] is None else f"{v['mean_se']:.4f}"
        extra = f" ({v['open_intervals']} open)" if v["open_intervals"] else ""
        print(f"| {q} | {v['truth']:g} | {v['mean']:.4f} | {v['sd']:.4f} | {se} | "
              f"{100 * v['coverage']:.1f} %{extra} |")


if __name__ == "__main__":
    main()
