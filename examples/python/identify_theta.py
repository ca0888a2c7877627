"""Identify θ (online) and the delay (profile likelihood) on a simulated record, from Python.

    pip install ./crates/tdfilter-py        # (Rust needed)
    python examples/python/identify_theta.py

Draws the filtered θ and the delay profile with matplotlib if it is installed.
"""
import pathlib

import numpy as np

import tdfilter

here = pathlib.Path(__file__).resolve().parents[1]
scenario = tdfilter.Scenario.load(here / "delayed-feedback.toml")
print(scenario)

# A record from the scenario's truth (θ = -1, h = 1.37), filtered online.
run = scenario.simulate(estimator="gaussian-closure")
theta, sd = run["m_theta"], np.sqrt(run["var_theta"])
print(f"online: theta(T) = {theta[-1]:.3f} ± {1.96 * sd[-1]:.3f} (truth -1), loglik {run.loglik:.1f}")

# The delay, as if it were unknown: the exact filter's profile over 1.0..1.8.
t, y = run["t"], np.column_stack([run["y1"]])
fit = scenario.fit(t, y, delay="1.0:1.8:0.02", estimator="ekf")
print(fit.summary())
d = fit.delay
assert d is not None
print(f"delay: {d.estimate:.3f}, 95 % interval {d.ci95} (truth 1.37)")

try:
    import matplotlib.pyplot as plt
except ImportError:
    raise SystemExit(0)
fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6))
a.plot(t, theta, label="θ estimate")
a.fill_between(t, theta - 2 * sd, theta + 2 * sd, alpha=0.2)
a.axhline(-1.0, color="k", lw=1, label="truth")
a.set_xlabel("t"); a.legend()
b.plot(d.grid, d.loglik - np.nanmax(d.loglik), label="profile log-likelihood")
b.axhline(-3.84 / 2, color="gray", lw=1, label="95 % threshold")
b.axvline(1.37, color="k", lw=1, label="true h")
b.set_xlabel("delay h"); b.legend()
fig.tight_layout()
fig.savefig("identify_theta.png", dpi=120)
print("wrote identify_theta.png")
