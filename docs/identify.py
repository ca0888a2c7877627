#!/usr/bin/env python3
"""Regenerates the validation tables of docs/identification.md (and docs/data/identify-*.json).

For each scenario and seed: simulate a record with that seed (`tdfilter simulate --seed`),
then `tdfilter fit --json` it with each estimator — the delay's profile over a grid, theta
online (the estimator's filtered value at T) or, for an estimator named `NAME/fit`, by
maximum likelihood at each candidate (`--fit theta`: the profile likelihood, theta's MLE at
the best delay), and theta by maximum likelihood at the true delay.
Run from the repository root after `cargo build --profile release-lto`:

    python3 docs/identify.py [SEEDS]        # default 200 seeds; ~15 min on 2 cores
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from multiprocessing import Pool

T = "target/release-lto/tdfilter"
SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 200

# name, scenario, true delay, dt, delay grid, parameter, its truth, estimators for the profile
SCENARIOS = [
    ("delayed feedback (h identified)", "examples/delayed-feedback.toml", 1.37, 0.01,
     "1.0:1.8:0.02", "theta", -1.0,
     ["gaussian-closure", "ekf", "erlang-chain:5", "erlang-chain:10", "erlang-chain:20",
      "gaussian-closure/fit", "ekf/fit"]),
    ("paper's structure, growing (confounded)", "examples/paper-structure.toml", 5.0, 0.01,
     "3:7:0.1", "theta", 0.1, ["gaussian-closure", "erlang-chain:10"]),
    ("two parameters", "examples/two-parameters.toml", 0.5, 0.005,
     "0.25:0.75:0.01", "beta", -0.5, ["gaussian-closure", "erlang-chain:10"]),
]
MLE = ["gaussian-closure", "ekf"]


def fit(scenario, record, estimator, extra):
    name, *stages = estimator.split(":")
    if name.endswith("/fit"):
        name = name[: -len("/fit")]
        extra = extra + ["--fit", next(s[5] for s in SCENARIOS if s[1] == scenario)]
    args = [T, "fit", scenario, "--observations", record, "--estimator", name, "--json"] + extra
    if stages:
        args += ["--stages", stages[0]]
    out = subprocess.run(args, capture_output=True, text=True)
    if out.returncode != 0:
        return {"error": out.stderr.strip().splitlines()[-1] if out.stderr else "failed"}
    j = json.loads(out.stdout)
    j["warnings"] = [l for l in out.stderr.splitlines() if l.startswith("warning:")]
    return j


def one(job):
    si, seed = job
    _, scenario, _, _, grid, _, _, estimators = SCENARIOS[si]
    with tempfile.TemporaryDirectory() as d:
        record = os.path.join(d, "rec.csv")
        sim = subprocess.run([T, "simulate", scenario, "--seed", str(seed), "--estimator",
                              "gaussian-closure", "-o", record], capture_output=True, text=True)
        if sim.returncode != 0:
            # (a diverged estimator would have cut the record short)
            return si, seed, {"error": sim.stderr}
        res = {"profile": {}, "mle": {}}
        for e in estimators:
            res["profile"][e] = fit(scenario, record, e, ["--delay", grid])
        parameter = SCENARIOS[si][5]
        for e in MLE:
            if e == "ekf" and si != 0:
                continue  # the EKF's cost at these sizes: the first scenario only
            res["mle"][e] = fit(scenario, record, e, ["--fit", parameter])
        return si, seed, res


def main():
    jobs = [(si, seed) for si in range(len(SCENARIOS)) for seed in range(SEEDS)]
    start = time.time()
    with Pool(os.cpu_count() or 2) as pool:
        results = pool.map(one, jobs, chunksize=4)
    wall = time.time() - start
    os.makedirs("docs/data", exist_ok=True)
    lines = []
    out = lines.append
    for si, (title, scenario, h, dt, grid, parameter, truth, estimators) in enumerate(SCENARIOS):
        rs = [r for (s, _, r) in results if s == si and "error" not in r]
        lost = sum(1 for (s, _, r) in results if s == si and "error" in r)
        with open(f"docs/data/identify-{si + 1}.json", "w") as f:
            json.dump(rs, f)
        out(f"### {si + 1}. {title}: `{scenario}`, h = {h}, {parameter} = {truth}\n")
        out(f"{len(rs)} seeds" + (f" ({lost} more whose simulation failed)" if lost else "") +
            f", delay grid `{grid}` (dt = {dt}).\n")
        out("| estimator | delay bias | delay RMSE | \\|ĥ − h\\| ≤ 2 dt | 95 % interval covers h | ĥ in its own interval | open-ended | flat-profile warning | "
            f"{parameter} RMSE | {parameter} coverage | s per fit | evaluations |")
        out("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for e in estimators:
            fits = [r["profile"][e] for r in rs]
            ok = [f for f in fits if "error" not in f and f.get("delay")]
            est = [f["delay"]["estimate"] for f in ok]
            err = [x - h for x in est]
            cov = [(f["delay"]["ci95"][0] is None or f["delay"]["ci95"][0] <= h) and
                   (f["delay"]["ci95"][1] is None or h <= f["delay"]["ci95"][1]) for f in ok]
            opened = [f["delay"]["ci95"][0] is None or f["delay"]["ci95"][1] is None for f in ok]
            inside = [(f["delay"]["ci95"][0] is None or f["delay"]["ci95"][0] <= f["delay"]["estimate"]) and
                      (f["delay"]["ci95"][1] is None or f["delay"]["estimate"] <= f["delay"]["ci95"][1]) for f in ok]
            flat = [any("not identified" in w for w in f["warnings"]) for f in ok]
            p = [f["parameters"][parameter] for f in ok if parameter in f["parameters"]]
            perr = [q["estimate"] - truth for q in p]
            pcov = [q["ci95"][0] <= truth <= q["ci95"][1] for q in p]
            secs = [f["seconds"] for f in ok]
            evals = [f["evaluations"] for f in ok]
            n = max(len(ok), 1)
            rmse = lambda v: math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")
            out(f"| {e} | {sum(err) / n:+.4f} | {rmse(err):.4f} | {sum(abs(x) <= 2 * dt + 1e-12 for x in err) / n:.0%} | "
                f"{sum(cov) / n:.1%} | {sum(inside) / n:.0%} | {sum(opened) / n:.0%} | {sum(flat) / n:.0%} | {rmse(perr):.4f} | "
                f"{(sum(pcov) / len(pcov)) if pcov else float('nan'):.1%} | {sum(secs) / n:.3f} | {sum(evals) / n:.0f} |"
                + ("" if len(ok) == len(fits) else f" ({len(fits) - len(ok)} failed)"))
        if any(e.endswith("/fit") for e in estimators):
            out(f"\n`{parameter}` columns: its online estimate at T (the filtered mean ±1.96 sd), or, for "
                f"`NAME/fit` (`--fit {parameter}` at every candidate: the profile likelihood), its MLE at the "
                f"best candidate with its Wald interval.\n")
        else:
            out("")
        if any(r["mle"] for r in rs):
            out(f"{parameter} at the true delay, maximum likelihood (`--fit {parameter}`, Wald interval):\n")
            out(f"| estimator | {parameter} MLE bias | RMSE | 95 % coverage | no standard error | s per fit | evaluations |")
            out("|---|---|---|---|---|---|---|")
            for e in MLE:
                fits = [r["mle"].get(e) for r in rs if r["mle"].get(e)]
                if not fits:
                    continue
                ok = [f for f in fits if "error" not in f]
                p = [f["parameters"][parameter] for f in ok]
                err = [q["estimate"] - truth for q in p]
                have_se = [q for q in p if q["ci95"] is not None]
                cov = [q["ci95"][0] <= truth <= q["ci95"][1] for q in have_se]
                n = max(len(ok), 1)
                rmse = math.sqrt(sum(x * x for x in err) / len(err)) if err else float("nan")
                out(f"| {e} | {sum(err) / n:+.4f} | {rmse:.4f} | {(sum(cov) / len(cov)) if cov else float('nan'):.1%} | "
                    f"{(len(p) - len(have_se)) / n:.0%} | {sum(f['seconds'] for f in ok) / n:.3f} | "
                    f"{sum(f['evaluations'] for f in ok) / n:.0f} |")
            out("")
    out(f"Wall time of this report: {wall:.0f} s on {os.cpu_count()} cores.")
    text = "\n".join(lines) + "\n"
    path = "docs/identification.md"
    doc = open(path).read()
    begin, end = "<!-- identify.py: begin -->", "<!-- identify.py: end -->"
    i, j = doc.index(begin) + len(begin), doc.index(end)
    open(path, "w").write(doc[:i] + "\n" + text + doc[j:])
    print(text)


if __name__ == "__main__":
    main()
