#!/usr/bin/env python3
"""The fitted model carried forward, measured (issue 44; docs/identification.md, "The
fitted model").

Records: the coarse first-order plant of docs/coarse_sim.py -- simulated exactly (zero-order
hold, closed-form Ornstein-Uhlenbeck step) by numpy code that shares nothing with tdfilter:

    dx = (a x + g u(t - tau)) dt + s dW,   y_k = x(t_k) + v_k,   a = -0.5, g = 0.5,
    s = 0.2, tau = 2.5, sigma_v = 0.1, dt = 1, 2001 samples, a PRBS input.

Each record is fitted from Python as a user would, starting from a *wrong* dead time
(the scenario's input_delay = 1.0):

    res = Scenario.from_toml(wrong).fit(t, y, u=u, input_delay="2.3:2.7:0.02", fit=["a", "g", "s", "sigma_v"])

and per record it checks and counts:

* the fitted model's log-likelihood: res.model.fit(t, y, u=u).llf - res.llf (must be ~0);
* the static gain K = -g/a by the delta method from res.cov_params():
  se_K^2 = grad' C grad, grad = (g/a^2, -1/a); its 95 % interval K +- 1.96 se_K covering 1;
* the residual checks of the fitted model (res.model.residuals): Ljung-Box p-value;
* the same checks of the *wrong* scenario with the fitted constants but its own dead time
  (what `forecast --set` / `set=` gave before the fitted model existed).

Run from the repository root with the package installed (numpy, pandas):

    python docs/fitted_model.py [SEEDS]        # default 200; writes docs/data/fitted-model.json
"""
import json
import math
import os
import sys
import time
import warnings

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import coarse_sim  # noqa: E402
import numpy as np  # noqa: E402

import tdfilter  # noqa: E402

SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 200
SCENARIO = "docs/data/coarse-fopdt.toml"
GRID = "2.3:2.7:0.02"


def main():
    text = open(SCENARIO).read()
    assert "input_delay = 2.5" in text
    wrong = tdfilter.Scenario.from_toml(text.replace("input_delay = 2.5", "input_delay = 1.0"))
    runs = []
    started = time.time()
    for seed in range(SEEDS):
        rec = coarse_sim.simulate_fopdt(seed)
        t, u, y = rec["t"], rec["u1"], rec["y1"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", tdfilter.TdfilterWarning)
            t0 = time.time()
            res = wrong.fit(t, y, u=u, input_delay=GRID, fit=["a", "g", "s", "sigma_v"])
            seconds = time.time() - t0
            again = res.model.fit(t, y, u=u)
            fitted_checks = res.model.residuals(t, y, u=u)["components"][0]
            wrong_checks = wrong.residuals(t, y, u=u, set=res.constants)["components"][0]
        a, g = res.params["a"], res.params["g"]
        cov = res.cov_params()
        grad = np.array([g / a ** 2, -1.0 / a])
        c = np.array([[cov.loc["a", "a"], cov.loc["a", "g"]], [cov.loc["g", "a"], cov.loc["g", "g"]]])
        k = -g / a
        se_k = math.sqrt(float(grad @ c @ grad))
        runs.append({
            "seed": seed, "seconds": seconds, "tau": float(res.params["input_delay"]),
            "llf": res.llf, "llf_model_minus_fit": again.llf - res.llf,
            "K": k, "se_K": se_k, "K_covers": bool(abs(k - 1.0) <= 1.96 * se_k),
            "ljung_box_p_fitted": fitted_checks["p_value"], "variance_fitted": fitted_checks["variance"],
            "ljung_box_p_wrong_tau": wrong_checks["p_value"], "variance_wrong_tau": wrong_checks["variance"],
        })
    n = len(runs)
    ks = np.array([r["K"] for r in runs])
    summary = {
        "records": n,
        "largest |llf(model) - llf(fit)|": max(abs(r["llf_model_minus_fit"]) for r in runs),
        "K mean": float(ks.mean()), "K sd over records": float(ks.std(ddof=1)),
        "K mean se (delta method)": float(np.mean([r["se_K"] for r in runs])),
        "K covered": sum(r["K_covers"] for r in runs) / n,
        "fitted model: Ljung-Box p < 0.05": sum(r["ljung_box_p_fitted"] < 0.05 for r in runs) / n,
        "fitted model: mean innovation variance": float(np.mean([r["variance_fitted"] for r in runs])),
        "scenario's tau with the fitted constants: Ljung-Box p < 0.05":
            sum(r["ljung_box_p_wrong_tau"] < 0.05 for r in runs) / n,
        "scenario's tau with the fitted constants: mean innovation variance":
            float(np.mean([r["variance_wrong_tau"] for r in runs])),
        "mean seconds per fit": float(np.mean([r["seconds"] for r in runs])),
        "wall seconds": time.time() - started,
    }
    out = {"scenario": SCENARIO, "wrong_input_delay": 1.0, "grid": GRID, "summary": summary, "runs": runs}
    with open("docs/data/fitted-model.json", "w") as f:
        json.dump(out, f, indent=1)
    for k_, v in summary.items():
        print(f"{k_}: {v}")


if __name__ == "__main__":
    main()
