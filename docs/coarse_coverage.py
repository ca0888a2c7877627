#!/usr/bin/env python3
"""The coverage study of coarse records (issue 42; docs/identification.md).

Records are simulated from the continuous model by docs/coarse_sim.py -- an independent
simulator (numpy only, no tdfilter code): the FOPDT exactly (zero-order hold, closed-form
Ornstein-Uhlenbeck step), the yearly delayed oscillator by Euler-Maruyama on 1000 sub-steps
a year. Each record is fitted with `tdfilter fit --json` as a user would,

    fopdt:      fit coarse-fopdt.toml      --observations REC --input-delay 2.3:2.7:0.02 --fit a,g,s,sigma_v
    oscillator: fit coarse-oscillator.toml --observations REC --delay 1.5:2.5:0.1        --fit a,b,s,sigma_v

and the coverage of every 95 % interval is counted: the delay's likelihood-ratio interval
(an open end counts as covering) and each constant's Wald interval (a constant without an
interval -- an optimum on a constraint's edge -- counts as not covering, and is counted).
A fit that fails (nonzero exit) is recorded with the last line of its stderr and counted
as an error, never dropped silently.

Run from the repository root (numpy needed; the fits run `nice -n 10`, two at a time, each
with RAYON_NUM_THREADS=1):

    python docs/coarse_coverage.py [SEEDS]            # seeds 0..SEEDS-1, default 200

Environment:
    TDFILTER        the binary (default target/release-lto/tdfilter)
    ESTIMATORS      comma list for --estimator (default ekf)
    ESTIMATOR_SEEDS fewer seeds for some estimators (a slow one), per estimator or per set
                    and estimator: gaussian-closure=20 or fopdt:gaussian-closure=20
    SETS            comma list of sets (default fopdt,oscillator)
    SEED_START      the first seed (default 0): seeds SEED_START..SEED_START+SEEDS-1
    OUT_SUFFIX      appended to the JSON names (docs/data/coarse-fopdt$OUT_SUFFIX.json)
    FOPDT_GRID      --input-delay of the FOPDT (default 2.3:2.7:0.02)
    OSC_GRID        --delay of the oscillator (default 1.5:2.5:0.1; a binary that takes
                    only whole steps of dt needs 1:3:1)
    SIMULATOR       independent (docs/coarse_sim.py, default) or tdfilter: the records from
                    `tdfilter simulate SCENARIO --seed S` (the simulate -> fit loop)
    START           the filter's start for the fit (`[filter] start`; default the
                    scenario's): `diffuse` fits with the diffuse start (p0 dropped, the
                    first sample left out of the likelihood); the records are the same

Reads the scenarios docs/data/coarse-fopdt.toml, docs/data/coarse-oscillator.toml; writes
docs/data/coarse-{fopdt,oscillator}$OUT_SUFFIX.json (per-seed results and the summary) and
prints one markdown table per set and estimator.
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

T = os.environ.get("TDFILTER", "target/release-lto/tdfilter")
SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 200
ESTIMATORS = [e for e in os.environ.get("ESTIMATORS", "ekf").split(",") if e]
ESTIMATOR_SEEDS = {k: int(v) for k, v in
                   (kv.split("=") for kv in os.environ.get("ESTIMATOR_SEEDS", "").split(",") if kv)}
SETS = [s for s in os.environ.get("SETS", "fopdt,oscillator").split(",") if s]
SUFFIX = os.environ.get("OUT_SUFFIX", "")
SEED_START = int(os.environ.get("SEED_START", "0"))
# "independent" (docs/coarse_sim.py, the default) or "tdfilter" (the simulate -> fit loop)
SIMULATOR = os.environ.get("SIMULATOR", "independent")
DATA = "docs/data"
START = os.environ.get("START", "")
# fit's warning where a constant's observed information rests on one sample (model.md §9)
ONE_SAMPLE = "rests on one sample"

# the scenarios, kept in docs/data (the ones `fit` reads; each says what it is)
def scenario(kind):
    with open(os.path.join(DATA, f"coarse-{kind}.toml")) as f:
        return f.read()


FOPDT_TOML, OSCILLATOR_TOML = scenario("fopdt"), scenario("oscillator")


def with_start(toml, start):
    """The scenario fitted with `[filter] start = START` (p0 dropped for the diffuse one)."""
    if not start:
        return toml
    lines = [l for l in toml.splitlines()
             if not (start == "diffuse" and l.replace(" ", "").startswith("p0="))]
    i = lines.index("[filter]")
    return "\n".join(lines[:i + 1] + [f'start   = "{start}"'] + lines[i + 1:]) + "\n"

SETS_SPEC = {
    "fopdt": {
        "toml": FOPDT_TOML,
        "flag": "--input-delay",
        "grid": os.environ.get("FOPDT_GRID", "2.3:2.7:0.02"),
        "fit": "a,g,s,sigma_v",
        "truth": {"delay": 2.5, "a": -0.5, "g": 0.5, "s": 0.2, "sigma_v": 0.1},
    },
    "oscillator": {
        "toml": OSCILLATOR_TOML,
        "flag": "--delay",
        "grid": os.environ.get("OSC_GRID", "1.5:2.5:0.1"),
        "fit": "a,b,s,sigma_v",
        "truth": {"delay": 2.0, "a": -0.5, "b": -0.3, "s": 1.0, "sigma_v": 0.5},
    },
}


def one(task):
    kind, est, seed = task
    spec = SETS_SPEC[kind]
    out = {"set": kind, "estimator": est, "seed": seed}
    with tempfile.TemporaryDirectory() as d:
        scen, rec = os.path.join(d, "scenario.toml"), os.path.join(d, "rec.csv")
        fitted = os.path.join(d, "fitted.toml")
        with open(scen, "w") as f:
            f.write(spec["toml"])
        with open(fitted, "w") as f:
            f.write(with_start(spec["toml"], START))
        if SIMULATOR == "tdfilter":
            # the simulate -> fit loop: tdfilter's own simulator on the same scenario
            subprocess.run([T, "simulate", scen, "--seed", str(seed), "-o", rec],
                           check=True, capture_output=True)
        else:
            coarse_sim.simulate(kind, seed, rec)
        cmd = ["nice", "-n", "10", T, "fit", fitted, "--observations", rec,
               spec["flag"], spec["grid"], "--fit", spec["fit"], "--json", "--estimator", est]
        env = dict(os.environ, RAYON_NUM_THREADS="1")
        started = time.time()
        p = subprocess.run(cmd, capture_output=True, text=True, env=env)
        out["seconds"] = time.time() - started
    if p.returncode != 0:
        lines = [l for l in p.stderr.strip().splitlines() if l.strip()]
        out["error"] = lines[-1] if lines else f"exit {p.returncode}"
        return out
    try:
        j = json.loads(p.stdout)
    except json.JSONDecodeError as e:
        out["error"] = f"unparsable JSON: {e}"
        return out
    dl = j["delay"]   # null when the grid is one candidate (the delay held there)
    out["delay"] = None if dl is None else {
        "estimate": dl["estimate"], "ci95": dl["ci95"], "coarse": dl.get("coarse"),
        "flat": dl.get("flat"), "grid_best": dl["grid_best"]["delay"]}
    out["parameters"] = {k: {"estimate": v["estimate"], "se": v["se"], "ci95": v["ci95"],
                             "boundary": v.get("boundary")}
                         for k, v in j["parameters"].items()}
    out["loglik"] = j["loglik"]
    out["evaluations"] = j.get("evaluations")
    out["warnings"] = j.get("warnings", [])
    return out


def one_sample(run):
    """Did fit warn that a constant's information rests on one sample?"""
    return any(ONE_SAMPLE in w for w in run.get("warnings", []))


def covers(ci, truth, open_ok):
    """Does the interval hold the truth? An open end (None) covers for the delay."""
    if ci is None:
        return False
    lo, hi = ci
    if not open_ok and (lo is None or hi is None):
        return False
    return (lo is None or lo <= truth) and (hi is None or truth <= hi)


def summarise(runs, truth):
    ok = [r for r in runs if "error" not in r]
    n = len(ok)
    s = {"seeds": len(runs), "fits": n, "errors": len(runs) - n,
         "error_lines": sorted({r["error"] for r in runs if "error" in r}),
         "seconds_per_fit": sum(r["seconds"] for r in runs) / max(len(runs), 1),
         "one_sample_warned": sum(one_sample(r) for r in ok),
         "quantities": {}}
    rest = [not one_sample(r) for r in ok]
    for q, t in truth.items():
        if q == "delay" and not any(r["delay"] for r in ok):
            continue      # one candidate: the delay was held, not estimated
        if q == "delay":
            est = [r["delay"]["estimate"] for r in ok]
            ses = []
            cov = [covers(r["delay"]["ci95"], t, True) for r in ok]
            no_ci = 0
            opens = sum(None in r["delay"]["ci95"] for r in ok)
            widths = [r["delay"]["ci95"][1] - r["delay"]["ci95"][0] for r in ok
                      if None not in r["delay"]["ci95"]]
        else:
            est = [r["parameters"][q]["estimate"] for r in ok]
            ses = [r["parameters"][q]["se"] for r in ok if r["parameters"][q]["se"] is not None]
            cov = [covers(r["parameters"][q]["ci95"], t, False) for r in ok]
            no_ci = sum(r["parameters"][q]["ci95"] is None for r in ok)
            opens, widths = 0, []
        mean = sum(est) / n if n else float("nan")
        sd = math.sqrt(sum((e - mean) ** 2 for e in est) / (n - 1)) if n > 1 else float("nan")
        s["quantities"][q] = {
            "truth": t, "mean": mean, "sd": sd,
            "mean_se": sum(ses) / len(ses) if ses else None,
            "coverage": sum(cov) / n if n else float("nan"),
            "covered": sum(cov), "no_interval": no_ci, "open_intervals": opens,
            # among the fits without the one-sample warning
            "coverage_unwarned": (sum(c for c, r in zip(cov, rest) if r) / sum(rest)
                                  if sum(rest) else float("nan")),
            "mean_width": sum(widths) / len(widths) if widths else None,
        }
    return s


def table(kind, est, s, grid):
    name = {"fopdt": "dead time τ", "oscillator": "delay h"}[kind]
    lines = [f"**{kind}, `{est}`** ({s['fits']} fits of {s['seeds']} seeds, {s['errors']} errors; "
             f"grid `{grid}`; {s['seconds_per_fit']:.2f} s per fit; "
             f"{s['one_sample_warned']} warned that a constant rests on one sample)", "",
             "| quantity | truth | mean | sd over seeds | mean se | coverage | without the warning |",
             "|---|---|---|---|---|---|---|"]
    for q, v in s["quantities"].items():
        se = "—" if v["mean_se"] is None else f"{v['mean_se']:.4f}"
        extra = []
        if v["no_interval"]:
            extra.append(f"{v['no_interval']} without interval")
        if v["open_intervals"]:
            extra.append(f"{v['open_intervals']} open")
        cov = f"{100 * v['coverage']:.1f} %" + (f" ({', '.join(extra)})" if extra else "")
        lines.append(f"| {name if q == 'delay' else q} | {v['truth']:g} | {v['mean']:.4f} | "
                     f"{v['sd']:.4f} | {se} | {cov} | {100 * v['coverage_unwarned']:.1f} % |")
    return "\n".join(lines)


def main():
    os.makedirs(DATA, exist_ok=True)
    tasks = [(kind, est, SEED_START + seed) for kind in SETS for est in ESTIMATORS
             for seed in range(min(SEEDS, ESTIMATOR_SEEDS.get(f"{kind}:{est}",
                                                            ESTIMATOR_SEEDS.get(est, SEEDS))))]
    # the slow estimators first, so that the two workers end together
    slow = {"gaussian-closure": 0, "paper": 0, "paper-held-ptd": 0, "pf": 1}
    tasks.sort(key=lambda t: (slow.get(t[1], 2), t[0] != "fopdt"))
    started = time.time()
    with Pool(2) as pool:
        runs = list(pool.imap_unordered(one, tasks))
    wall = time.time() - started
    for kind in SETS:
        spec = SETS_SPEC[kind]
        result = {"set": kind, "binary": T, "grid": spec["grid"], "flag": spec["flag"],
                  "fit": spec["fit"], "truth": spec["truth"], "wall_seconds": wall,
                  "summary": {}, "runs": {}}
        for est in ESTIMATORS:
            rs = sorted((r for r in runs if r["set"] == kind and r["estimator"] == est),
                        key=lambda r: r["seed"])
            s = summarise(rs, spec["truth"])
            result["summary"][est] = s
            result["runs"][est] = rs
            print(table(kind, est, s, spec["grid"]))
            for line in s["error_lines"]:
                print(f"\nerror: {line}")
            print()
        path = os.path.join(DATA, f"coarse-{kind}{SUFFIX}.json")
        with open(path, "w") as f:
            json.dump(result, f, indent=1)
        print(f"wrote {path}\n")
    print(f"{len(tasks)} fits in {wall:.0f} s wall")


if __name__ == "__main__":
    main()
