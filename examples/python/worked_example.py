# %% [markdown]
# # A plant with a dead time, from record to forecast
#
# The first-order plant of `examples/dead-time.toml` (model.md §12), driven by a PRBS: a
# record, the fit of its gain, time constant and dead time, the summary, the dead time's
# profile, a forecast with its bands and the residual checks — with the public API only.
#
#     pip install ./crates/tdfilter-py        # matplotlib optional, for the figures
#     python examples/python/worked_example.py

# %%
import pathlib
import warnings

import numpy as np

import tdfilter

here = pathlib.Path(__file__).resolve().parents[1]
scenario = tdfilter.Scenario.load(here / "dead-time.toml")
print(scenario)

# %% A record: the plant simulated (its truth: a = -0.5, g = 0.5, dead time 1.55)
run = scenario.simulate(seed=11)
t, y, u = run["t"], run["y1"], run["u1"]

# %% Locate the dead time on whole steps, then profile it between samples; fit a and g
with warnings.catch_warnings():
    warnings.simplefilter("ignore", tdfilter.GridWarning)  # the coarse grid's, expected
    coarse = scenario.fit(t, y, u=u, input_delay="0.5:3.0:0.1", fit=["a", "g"])
assert coarse.input_delay is not None
best = coarse.input_delay.estimate
fit = scenario.fit(t, y, u=u, input_delay=f"{max(best - 0.2, 0):.2f}:{best + 0.2:.2f}:0.01", fit=["a", "g"])
print(fit.summary())

# %% The quantities an engineer reads: the static gain K = -g/a and the time constant T = -1/a
a, g = fit.params["a"], fit.params["g"]
lo, hi = fit.conf_int().loc["input_delay"].to_numpy(dtype=float)
print(f"K = {-g / a:.3f}, T = {-1 / a:.3f}, dead time {fit.params['input_delay']:.3f} in [{lo:.3f}, {hi:.3f}]")

# %% A forecast 20 time units past the record (the last input held), with 95 % bands
future = scenario.forecast(t, y, 20.0, set=fit.constants, u=u)
mean, sd = future["m_y1"], np.sqrt(future["var_y1"])
print(f"forecast at t = {future['t'][-1]:.1f}: {mean[-1]:.3f} ± {1.96 * sd[-1]:.3f}")

# %% Residual checks: normalised innovations should be white with mean 0 and variance 1
checks = scenario.residuals(t, y, set=fit.constants, u=u)
for c in checks["components"]:
    print(f"innovations: mean {c['mean']:+.3f}, variance {c['variance']:.3f}, "
          f"Ljung-Box p = {c['p_value']:.2f} over {checks['lags']} lags")

# %% Figures, when matplotlib is installed
try:
    import matplotlib.pyplot as plt
except ImportError:
    raise SystemExit(0)
profile = fit.input_delay.profile if fit.input_delay is not None else None
fig, (top, mid, low) = plt.subplots(3, 1, figsize=(8, 9))
top.plot(t, y, lw=0.6, label="record y")
top.plot(future["t"], mean, label="forecast")
top.fill_between(future["t"], mean - 1.96 * sd, mean + 1.96 * sd, alpha=0.3, label="95 % band")
top.set_xlim(t[-1] - 40, future["t"][-1])
top.legend()
if profile is not None:
    mid.plot(profile["delay"], profile["loglik"] - np.nanmax(profile["loglik"]), label="profile log-likelihood")
    mid.axhline(-3.84 / 2, color="gray", lw=1, label="95 % threshold")
    mid.axvline(1.55, color="k", lw=1, label="true dead time")
    mid.set_xlabel("dead time")
    mid.legend()
low.plot(checks["e"][:, 0], lw=0.5)
low.set_title("normalised innovations")
fig.tight_layout()
fig.savefig("worked_example.png", dpi=120)
print("wrote worked_example.png")
