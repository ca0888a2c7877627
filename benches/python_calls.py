#!/usr/bin/env python3
"""A Python call's fixed cost and per-sample cost: `Scenario.filter` on 1, 10 and 100
samples of examples/delayed-feedback.toml (min over 5 x 2000 calls, after 200 warm-up
calls) and on 5,000 samples (min over 5 x 20 calls), for the gaussian-closure and the ekf.
The fixed cost is the 1-sample call less one sample at the 5,000-sample call's rate (the
EKF's first steps cost more than its later ones, so a 10-sample call less ten later steps
would understate it).

    pip install ./crates/tdfilter-py && python3 benches/python_calls.py
"""
import pathlib
import time

import tdfilter

root = pathlib.Path(__file__).resolve().parents[1]
s = tdfilter.Scenario.load(root / "examples" / "delayed-feedback.toml")
run = s.simulate(estimator="gaussian-closure")  # the scenario's seed


def per_call(n, est, calls, repeats=5):
    t, y = run["t"][:n].copy(), run["y1"][:n].copy()
    for _ in range(min(calls, 200)):
        s.filter(t, y, estimator=est)
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        for _ in range(calls):
            s.filter(t, y, estimator=est)
        best = min(best, (time.perf_counter() - started) / calls)
    return best


print(f"{'':<17} {'1 sample':>9} {'10':>9} {'100':>9}   per sample   fixed")
for est in ["gaussian-closure", "ekf"]:
    one, ten, hundred = (per_call(n, est, 2000) for n in (1, 10, 100))
    per = per_call(5000, est, 20) / 5000
    fixed = one - per
    print(f"{est:<17} {one * 1e6:6.1f} us {ten * 1e6:6.1f} us {hundred * 1e6:6.1f} us"
          f"   {per * 1e9:7.0f} ns   {fixed * 1e6:5.1f} us")
