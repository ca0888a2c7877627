"""The exact likelihood against a peer's implementation: statsmodels' state-space Kalman
filter (SARIMAX), which this project did not generate goldens from.

The scalar delayed model of examples/elnino.toml, discretised as tdfilter does (model.md
§4), `x_{k+1} = (1 + a dt) x_k + b dt x_{k-d} + s sqrt(dt) e_k`, `y_k = x_k + v_k`,
`sd v_k = sigma_v` (the noise per sample), is an AR model with the restricted lag set
{1, d + 1} observed with measurement error: `SARIMAX(order=([1, d + 1], 0, 0),
measurement_error=True)`. Both start from the stationary law (`start = "stationary"`,
`initialize_stationary()`), and statsmodels counts every sample (`loglikelihood_burn=0`).
"""
import json
import pathlib
import subprocess

import numpy as np
import pytest

from test_numpy_transcription import ROOT, tdfilter_bin

sm = pytest.importorskip("statsmodels.api")

SCENARIO = (ROOT / "examples" / "elnino.toml").read_text()


def scenario(tmp_path, values, delay, horizon=299.0):
    text = SCENARIO.replace("delay   = 6.0", f"delay   = {float(delay)!r}")
    text = text.replace("horizon = 731.0", f"horizon = {horizon!r}")
    for name, v in values.items():
        head = f"[parameters.{name}]\nvalue = "
        start = text.index(head) + len(head)
        end = text.index("\n", start)
        text = text[:start] + repr(float(v)) + text[end:]
    path = tmp_path / "model.toml"
    path.write_text(text)
    return path


def fit_json(path, record, *args):
    out = subprocess.run(
        [tdfilter_bin(), "fit", str(path), "--observations", str(record), "--json", *args],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout)


def sarimax_loglik(y, a, b, s, sigma_v, d, dt=1.0):
    model = sm.tsa.SARIMAX(
        y, order=([1, d + 1], 0, 0), measurement_error=True, trend="n",
        enforce_stationarity=False, enforce_invertibility=False, loglikelihood_burn=0,
    )
    model.initialize_stationary()
    assert model.param_names == ["ar.L1", f"ar.L{d + 1}", "var.measurement_error", "sigma2"]
    return model.loglike(np.array([1 + a * dt, b * dt, sigma_v**2, s**2 * dt]))


def simulated(tmp_path, values, d):
    path = scenario(tmp_path, values, d)
    record = tmp_path / "record.csv"
    subprocess.run([tdfilter_bin(), "simulate", str(path), "-o", str(record), "--seed", "4"],
                   check=True, capture_output=True)
    y = np.genfromtxt(record, delimiter=",", names=True)["y1"]
    return path, record, y


TRUTH = {"a": -0.3, "b": -0.2, "s": 0.5, "sigma_v": 0.3}


@pytest.mark.parametrize("d", [1, 6])
def test_the_ekf_likelihood_is_statsmodels_exact_likelihood(tmp_path, d):
    path, record, y = simulated(tmp_path, TRUTH, d)
    ours = fit_json(path, record)
    assert ours["nobs"] == len(y) == 300
    theirs = sarimax_loglik(y, TRUTH["a"], TRUTH["b"], TRUTH["s"], TRUTH["sigma_v"], d)
    assert ours["loglik"] == pytest.approx(theirs, abs=1e-8, rel=0)


def test_at_the_mle_of_a_free_undelayed_coefficient_too(tmp_path):
    """`a` (the undelayed coefficient, which the extended state cannot hold) and the noise
    per sample fitted by tdfilter; statsmodels' likelihood at the same values, and
    statsmodels' own maximum over the same two quantities."""
    d = 6
    path, record, y = simulated(tmp_path, TRUTH, d)
    start = dict(TRUTH, a=-0.1, sigma_v=0.5)
    fitted = fit_json(scenario(tmp_path, start, d), record, "--fit", "a,sigma_v")
    a, sigma_v = (fitted["parameters"][n]["estimate"] for n in ("a", "sigma_v"))
    theirs = sarimax_loglik(y, a, TRUTH["b"], TRUTH["s"], sigma_v, d)
    assert fitted["loglik"] == pytest.approx(theirs, abs=1e-8, rel=0)

    model = sm.tsa.SARIMAX(
        y, order=([1, d + 1], 0, 0), measurement_error=True, trend="n",
        enforce_stationarity=False, enforce_invertibility=False, loglikelihood_burn=0,
    )
    model.initialize_stationary()
    with model.fix_params({f"ar.L{d + 1}": TRUTH["b"], "sigma2": TRUTH["s"] ** 2}):
        res = model.fit(start_params=[0.9, 0.25], disp=False, method="nm", maxiter=4000,
                        xtol=1e-10, ftol=1e-12)
    a_sm = res.params[0] - 1.0
    sigma_sm = np.sqrt(res.params[2])
    # two optimisers on one surface: the same optimum within their tolerances
    assert a == pytest.approx(a_sm, abs=2e-3)
    assert sigma_v == pytest.approx(sigma_sm, abs=2e-3)
    assert fitted["loglik"] >= res.llf - 1e-6
    lo, hi = fitted["parameters"]["a"]["ci95"]
    assert lo < a < hi


def test_the_residual_checks_are_statsmodels_ljung_box(tmp_path):
    """`fit --residuals`: the normalised innovations' Ljung-Box statistic and p-value
    against statsmodels' `test_serial_correlation` on its standardized forecast errors
    (the same innovations from a different filter), and their mean and variance."""
    d = 6
    path, record, y = simulated(tmp_path, TRUTH, d)
    ours = fit_json(path, record, "--residuals")["residuals"]
    assert ours["lags"] == 10 and ours["delay"] == d
    (c,) = ours["components"]

    model = sm.tsa.SARIMAX(
        y, order=([1, d + 1], 0, 0), measurement_error=True, trend="n",
        enforce_stationarity=False, enforce_invertibility=False, loglikelihood_burn=0,
    )
    model.initialize_stationary()
    a, b, s, sigma_v = (TRUTH[k] for k in ("a", "b", "s", "sigma_v"))
    res = model.filter(np.array([1 + a, b, sigma_v**2, s**2]))
    e = res.standardized_forecasts_error[0]
    assert c["n"] == len(e)
    assert c["mean"] == pytest.approx(e.mean(), abs=1e-9)
    assert c["variance"] == pytest.approx(e.var(ddof=1), rel=1e-8)
    (q, p), = res.test_serial_correlation("ljungbox", lags=10)[0].T[-1:]
    assert c["ljung_box"] == pytest.approx(q, rel=1e-8)
    assert c["p_value"] == pytest.approx(p, rel=1e-6)


def test_on_the_real_record_too():
    """The Nino 1+2 record (docs/real-data.md) at h = 1 month, every coefficient fitted:
    statsmodels' likelihood at tdfilter's estimates is tdfilter's, and statsmodels' own
    maximum of the same model (an AR(2) with measurement error) is no higher."""
    record = ROOT / "examples" / "records" / "elnino-nino12.csv"
    y = np.genfromtxt(record, delimiter=",", names=True)["y1"]
    fitted = fit_json(ROOT / "examples" / "elnino.toml", record, "--delay", "1",
                      "--fit", "a,b,s,sigma_v")
    est = {k: v["estimate"] for k, v in fitted["parameters"].items()}
    assert fitted["nobs"] == len(y) == 732 and fitted["fitted"] == 4
    theirs = sarimax_loglik(y, est["a"], est["b"], est["s"], est["sigma_v"], 1)
    assert fitted["loglik"] == pytest.approx(theirs, abs=1e-8, rel=0)
    model = sm.tsa.SARIMAX(y, order=(2, 0, 0), measurement_error=True, trend="n",
                           loglikelihood_burn=0)
    model.initialize_stationary()
    res = model.fit(disp=False, maxiter=2000)
    assert res.llf <= fitted["loglik"] + 1e-5
    assert est["a"] == pytest.approx(res.params[0] - 1, abs=1e-3)
    assert est["b"] == pytest.approx(res.params[1], abs=1e-3)
