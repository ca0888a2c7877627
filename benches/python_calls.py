#!/usr/bin/env python3
"""A Python call's fixed cost and per-sample cost: `Scenario.filter` on 10 samples of
examples/delayed-feedback.toml (min over 5 x 2000 calls, after 200 warm-up calls) and on
5,000 samples (20 calls), for the gaussian-closure and the ekf.

    pip install ./crates/tdfilter-py && python3 benches/python_calls.py
"""
import pathlib
import time

import tdfilter

root = pathlib.Path(__file__).resolve().parents[1]
s = tdfilter.Scenario.load(root / "examples" / "delayed-feedback.toml")
run = s.simulate(estimator="gaussian-closure")  # the scenario's seed
t, y = run["t"][:10].copy(), run["y1"][:10].copy()
T, Y = run["t"][:5000].copy(), run["y1"][:5000].copy()
for est in ["gaussian-closure", "ekf"]:
    for _ in range(200):
        s.filter(t, y, estimator=est)
    fixed = []
    for _ in range(5):
        started = time.perf_counter()
        for _ in range(2000):
            s.filter(t, y, estimator=est)
        fixed.append((time.perf_counter() - started) / 2000)
    started = time.perf_counter()
    for _ in range(20):
        s.filter(T, Y, estimator=est)
    per = ((time.perf_counter() - started) / 20 - min(fixed)) / 5000
    print(f"{est:<17} {min(fixed) * 1e6:7.1f} us per 10-sample call   {per * 1e9:7.0f} ns per sample")
