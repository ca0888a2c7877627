"""FitResult: statsmodels' shape (params, bse, conf_int, llf, nobs, aic, bic, summary), the
command line's JSON as to_dict(), warnings through warnings.warn."""
import math
import pathlib
import pickle
import warnings

import numpy as np
import pytest

import tdfilter
from tdfilter import results

EXAMPLES = pathlib.Path(__file__).resolve().parents[3] / "examples"


@pytest.fixture(scope="module")
def plant():
    """The dead-time example (model.md §12), its dead time profiled, a, g, s fitted."""
    s = tdfilter.Scenario.load(EXAMPLES / "dead-time.toml")
    run = s.simulate(seed=3)
    t, y, u = run["t"], run["y1"], run["u1"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tdfilter.TdfilterWarning)
        fit = s.fit(t, y, u=u, input_delay="1.45:1.65:0.02", fit=["a", "g", "s"])
    return s, (t, y, u), fit


def test_params_bse_and_intervals_are_the_reports(plant):
    _, _, fit = plant
    d = fit.to_dict()
    assert isinstance(fit, tdfilter.FitResult)
    assert fit.fitted_names == ["a", "g", "s", "input_delay"]
    for name in ["a", "g", "s"]:
        p = d["parameters"][name]
        assert fit.params[name] == p["estimate"] and fit.bse[name] == p["se"]
    assert fit.params["input_delay"] == d["delay"]["estimate"] and math.isnan(fit.bse["input_delay"])
    assert (fit.llf, fit.nobs, fit.aic, fit.bic, fit.df_model) == (d["loglik"], d["nobs"], d["aic"], d["bic"], d["fitted"])
    assert fit.aic == pytest.approx(2 * fit.df_model - 2 * fit.llf, rel=1e-12)
    # conf_int at 95 %: the report's intervals (Wald; the dead time's likelihood ratio)
    ci = np.asarray(fit.conf_int())
    for i, name in enumerate(["a", "g", "s"]):
        assert ci[i] == pytest.approx(d["parameters"][name]["ci95"], rel=1e-12)
    assert ci[3] == pytest.approx(d["delay"]["ci95"], rel=1e-12)
    assert fit.input_delay is not None and fit.delay is None
    assert fit.input_delay.ci95[0] <= fit.params["input_delay"] <= fit.input_delay.ci95[1]
    # every estimate inside its own interval, at every level
    for alpha in (0.01, 0.05, 0.32):
        c = np.asarray(fit.conf_int(alpha))
        for i in range(3):
            assert c[i, 0] < fit.params.iloc[i] < c[i, 1]
    # a narrower level gives a narrower interval; the scale s's stays positive and is
    # formed on its logarithm (the report says so): each side of the 95 % interval (the
    # profile's envelope over the dead time, model.md §9, not symmetric) scaled by z there
    wide, narrow = np.asarray(fit.conf_int(0.01)), np.asarray(fit.conf_int(0.32))
    assert np.all(wide[:3, 1] - wide[:3, 0] > narrow[:3, 1] - narrow[:3, 0])
    assert d["parameters"]["s"]["scale"] == "log" and d["parameters"]["a"]["scale"] == "linear"
    lo, hi = np.asarray(fit.conf_int(0.01))[2]
    lo95, hi95 = d["parameters"]["s"]["ci95"]
    ratio = 2.5758293035489 / 1.959963984540054
    s_hat = fit.params["s"]
    assert lo > 0 and math.log(hi / s_hat) == pytest.approx(ratio * math.log(hi95 / s_hat), rel=1e-9)
    assert math.log(s_hat / lo) == pytest.approx(ratio * math.log(s_hat / lo95), rel=1e-9)
    lo_a, hi_a = np.asarray(fit.conf_int(0.01))[0]
    lo95_a, hi95_a = d["parameters"]["a"]["ci95"]
    a_hat = fit.params["a"]
    assert hi_a - a_hat == pytest.approx(ratio * (hi95_a - a_hat), rel=1e-9)
    assert a_hat - lo_a == pytest.approx(ratio * (a_hat - lo95_a), rel=1e-9)
    # the dead time's at another level: the likelihood ratio's cut there (issue 44), inside
    # the 95 % one and holding the estimate
    lo90, hi90 = np.asarray(fit.conf_int(0.10))[3]
    assert ci[3][0] <= lo90 < fit.params["input_delay"] < hi90 <= ci[3][1]
    assert (lo90, hi90) == fit.conf_int_delay("input_delay", 0.10)
    with pytest.raises(ValueError, match="alpha"):
        fit.conf_int(1.5)


def test_pandas_when_installed_and_the_same_api_without(plant, monkeypatch):
    pd = pytest.importorskip("pandas")
    _, _, fit = plant
    assert isinstance(fit.params, pd.Series) and isinstance(fit.conf_int(), pd.DataFrame)
    assert list(fit.conf_int().columns) == [0, 1]
    assert list(fit.input_delay.profile.columns) == ["delay", "loglik"]
    monkeypatch.setattr(results, "_pd", None)
    bare = tdfilter.FitResult(fit.to_dict(), warn=False)
    assert isinstance(bare.params, results.ParamSeries)
    assert bare.params["a"] == fit.params["a"] and bare.params.index == list(fit.params.index)
    assert bare.params.to_dict() == fit.params.to_dict()
    assert np.asarray(bare.conf_int()) == pytest.approx(np.asarray(fit.conf_int()), rel=0, abs=0, nan_ok=True)
    assert set(bare.input_delay.profile) == {"delay", "loglik"}


def test_warnings_are_raised_as_tdfilter_warnings_and_kept(plant):
    s, (t, y, u), _ = plant
    # a constant input: the dead time is not identified
    with pytest.warns(tdfilter.IdentificationWarning, match="not identified") as caught:
        fit = s.fit(t, y, u=np.ones_like(u), input_delay="1.0:2.0:0.5", fit=["a"])
    assert all(issubclass(w.category, tdfilter.TdfilterWarning) for w in caught)
    assert fit.warnings and all(str(w.message) in fit.warnings for w in caught)
    assert "Warnings:" in str(fit.summary())
    # a grid too coarse for the peak: a GridWarning, and the interval reaches the neighbours
    with pytest.warns(tdfilter.GridWarning):
        coarse = s.fit(t, y, u=u, input_delay="1.0:2.0:0.5")
    assert coarse.input_delay.coarse and coarse.input_delay.ci95 == (1.0, 2.0)


def test_summary_is_a_statsmodels_like_table(plant):
    _, _, fit = plant
    text = fit.summary().as_text()
    lines = text.splitlines()
    assert lines[0].strip() == "tdfilter fit results"
    assert set(lines[1]) == {"="} and len(lines[1]) == 78
    assert "Log-likelihood:" in text and f"{fit.llf:.3f}" in text and "No. observations:" in text
    header = next(line for line in lines if "coef" in line)
    assert header.split() == ["coef", "std", "err", "z", "P>|z|", "[0.025", "0.975]"]
    rows = {line.split()[0]: line.split() for line in lines if line.split() and line.split()[0] in fit.fitted_names}
    assert set(rows) == set(fit.fitted_names)
    assert float(rows["a"][1]) == pytest.approx(fit.params["a"], abs=5e-5)
    assert rows["input_delay"][2] == "nan"
    assert str(fit.summary()) == text


def test_a_result_pickles_and_keeps_the_cli_schema(plant):
    _, _, fit = plant
    back = pickle.loads(pickle.dumps(fit))
    assert back.to_dict() == fit.to_dict() and back.fitted_names == fit.fitted_names
    assert tdfilter.FitResult(fit.to_dict(), warn=False).to_json(sort_keys=True) == fit.to_json(sort_keys=True)
    assert "FitResult ekf" in repr(fit)


def test_a_run_is_a_table_of_named_columns_like_a_dataframe():
    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml")
    run = s.simulate(estimator="gaussian-closure")
    assert run.keys() == run.columns == list(run)
    assert "t" in run and "m_theta" in run and "nope" not in run and 3 not in run
    a = np.asarray(run)
    assert a.shape == (len(run), len(run.columns)) and a.dtype == np.float64
    assert np.shares_memory(a, run.as_array())  # a view, no copy
    assert np.asarray(run, dtype=np.float32).dtype == np.float32
    # equal by value, pickled by value
    again = s.simulate(estimator="gaussian-closure")
    assert run == again and run is not again and run != s.simulate(estimator="gaussian-closure", seed=2)
    back = pickle.loads(pickle.dumps(run))
    assert back == run and back.loglik == run.loglik and not back.as_array().flags.writeable
    pd = pytest.importorskip("pandas")
    frame = run.to_pandas()
    assert isinstance(frame, pd.DataFrame) and frame.index.name == "t"
    assert list(frame.columns) == run.columns[1:]
    assert np.array_equal(frame["m_theta"].to_numpy(), run["m_theta"])


def test_the_package_has_a_version():
    assert tdfilter.__version__ == "0.1.0"


def test_a_scenario_round_trips_through_toml_and_compares_by_value():
    text = (EXAMPLES / "delayed-feedback.toml").read_text()
    s = tdfilter.Scenario.from_toml(text)
    assert s.to_toml() == text  # unchanged: the text itself, comments kept
    assert s == tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml") and s != "a string"
    changed = s.with_delay(1.2).with_seed(7)
    assert changed != s
    back = tdfilter.Scenario.from_toml(changed.to_toml())
    assert back == changed and back.delay == 1.2 and back.seed == 7
    assert back.simulate(estimator="gaussian-closure") == changed.simulate(estimator="gaussian-closure")
    r = repr(s)
    assert "states=['x1']" in r.replace('"', "'") and "parameters=['theta']" in r.replace('"', "'")
    assert "delay=1.37" in r and "dt=0.01" in r


def test_a_summary_is_a_tidy_frame():
    pd = pytest.importorskip("pandas")
    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml")
    m = s.compare(3, estimators=["gaussian-closure", "ekf"])
    f = m.to_pandas()
    assert isinstance(f, pd.DataFrame)
    assert list(f.columns) == ["estimator", "component", "quantity", "time", "value"]
    assert set(f["estimator"]) == {"gaussian-closure", "ekf"} and set(f["component"]) == {"x1", "theta"}
    rmse = f[(f.quantity == "rmse") & (f.estimator == "ekf") & (f.component == "theta")]
    assert sorted(rmse["time"]) == [1.37, 50.0]
    row = next(r for r in m.rows if r[0] == "ekf" and r[1] == "theta")
    assert rmse.set_index("time").loc[1.37, "value"] == row[m.columns.index("rmse_t=1.37")]
    assert len(f) == len(m.rows) * (len(m.columns) - 2)


def test_residual_checks_at_the_truth_and_the_worked_example_runs(tmp_path):
    s = tdfilter.Scenario.load(EXAMPLES / "dead-time.toml")
    run = s.simulate(seed=5)
    r = s.residuals(run["t"], run["y1"], u=run["u1"], set={"a": -0.5, "g": 0.5})
    (c,) = r["components"]
    n = c["n"]
    assert r["e"].shape == (n, 1) and n == len(run["t"]) - r["burn_in"]
    assert abs(c["mean"]) < 3 / math.sqrt(n) and abs(c["variance"] - 1) < 3 * math.sqrt(2 / n)
    assert 0 <= c["p_value"] <= 1 and r["lags"] == 10
    # the notebook-style example: record -> fit -> summary -> forecast -> residual checks
    import subprocess
    import sys
    out = subprocess.run([sys.executable, str(EXAMPLES / "python" / "worked_example.py")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "tdfilter fit results" in out.stdout and "innovations: mean" in out.stdout


@pytest.mark.parametrize("name", ["dead-time", "delayed-feedback"])
def test_summary_text_is_the_snapshot(name):
    # the exact text of summary() for two stored `fit --json` reports (tests/data/*-fit.json,
    # made by Scenario.fit on the scenario's simulation): three constants and a dead time;
    # a constant, a delay open at one end and its warning
    import json
    data = pathlib.Path(__file__).parent / "data"
    report = json.loads((data / f"{name}-fit.json").read_text())
    expected = (data / f"{name}-summary.txt").read_text()
    fit = tdfilter.FitResult(report, warn=False)
    assert str(fit.summary()) + "\n" == expected
