#!/usr/bin/env python3
"""Markdown tables for docs/reproduction.md from the summary CSVs of docs/reproduce.sh.

Usage: python3 docs/tables.py   (prints the tables; the report quotes them verbatim)
"""
import csv
import math
import pathlib

DATA = pathlib.Path(__file__).parent / "data"


def load(name):
    with open(DATA / f"{name}.csv") as f:
        rows = list(csv.DictReader(f))
    return rows


def g(v, digits=3):
    x = float(v)
    if math.isnan(x):
        return "–"
    if x != 0 and (abs(x) >= 1e4 or abs(x) < 1e-3):
        return f"{x:.2e}"
    return f"{x:.{digits}g}" if abs(x) >= 1 else f"{x:.{digits}f}"


def ms(seconds):
    return f"{1000 * float(seconds):.3g}"


def times(rows):
    return [k for k in rows[0] if k.startswith("rmse_t=")]


def paper_case(name, theta):
    rows = load(name)
    ts = times(rows)
    print(f"\n**{name}** (true θ = {theta}), 100 seeds\n")
    print("| filter | m3(10) mean ± sd | RMSE m3(10) | " + " | ".join(f"RMSE x1 at {t[7:]}" for t in ts) + " | "
          + " | ".join(f"RMSE x2 at {t[7:]}" for t in ts) + " | NEES(10) (N = 3) | worst Ptd ratio (median) | min eig P | ms/run |")
    print("|---" * (6 + 2 * len(ts)) + "|---|")
    for f in dict.fromkeys(r["filter"] for r in rows):
        by = {r["component"]: r for r in rows if r["filter"] == f}
        th, x1, x2 = by["theta"], by["x1"], by["x2"]
        cells = [f, f"{float(th['final_mean']):.3f} ± {float(th['final_sd']):.3f}", g(th[ts[-1]])]
        cells += [g(x1[t]) for t in ts] + [g(x2[t]) for t in ts]
        cells += [g(th["nees_final"]), g(th["ptd_bound_ratio_median"]), g(th["min_eig_p"]), ms(th["seconds_per_run"])]
        print("| " + " | ".join(cells) + " |")


def scenario(name, reference="pf"):
    rows = load(name)
    ts = times(rows)
    comps = list(dict.fromkeys(r["component"] for r in rows))
    filters = list(dict.fromkeys(r["filter"] for r in rows))
    print(f"\n**{name}**, 100 seeds; ratios are RMSE / RMSE of `{reference}`\n")
    print("| filter | component | RMSE at T | ratio | RMSE over horizon | ratio | final mean ± sd | NEES(T) | diverged | Ptd ratio > 1 (runs) | ms/run |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    ref = {r["component"]: r for r in rows if r["filter"] == reference}
    for f in filters:
        for c in comps:
            r = next(r for r in rows if r["filter"] == f and r["component"] == c)
            ratio = lambda k: f"{float(r[k]) / float(ref[c][k]):.2f}"
            cells = [f if c == comps[0] else "", c, g(r[ts[-1]]), ratio(ts[-1]), g(r["rmse_horizon"]), ratio("rmse_horizon"),
                     f"{float(r['final_mean']):.3f} ± {float(r['final_sd']):.3f}"]
            if c == comps[0]:
                viol = r["ptd_bound_violated_fraction"] if not math.isnan(float(r["ptd_bound_ratio_median"])) else "nan"
                cells += [g(r["nees_final"]), f"{100 * float(r['diverged_fraction']):.0f}%",
                          "–" if viol == "nan" else f"{100 * float(viol):.0f}%", ms(r["seconds_per_run"])]
            else:
                cells += ["", "", "", ""]
            print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    paper_case("paper-fig1", 0.1)
    paper_case("paper-fig2", -0.1)
    scenario("consistent-h1")
    scenario("two-parameters")
    scenario("known-linear", reference="ekf")
