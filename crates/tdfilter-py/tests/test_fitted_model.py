"""A fit is a fitted model (issue 44, model.md §9 "The fitted model"): ``res.model`` is the
scenario at every fitted value, and the forecasts, residuals and simulations of the result
run on it — as statsmodels' ``MLEResults`` carries its model."""
import math
import pathlib
import pickle
import warnings

import numpy as np
import pytest

import tdfilter

EXAMPLES = pathlib.Path(__file__).resolve().parents[3] / "examples"


@pytest.fixture(scope="module")
def started_wrong():
    """The dead-time example's record, fitted from a scenario whose dead time is wrong
    (0.9 against the record's 1.55)."""
    right = tdfilter.Scenario.load(EXAMPLES / "dead-time.toml")
    text = (EXAMPLES / "dead-time.toml").read_text()
    assert "input_delay = 1.55" in text
    wrong = tdfilter.Scenario.from_toml(text.replace("input_delay = 1.55", "input_delay = 0.9"))
    run = right.simulate(seed=4)
    t, y, u = run["t"], run["y1"], run["u1"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tdfilter.TdfilterWarning)
        res = wrong.fit(t, y, u=u, input_delay="1.45:1.65:0.05", fit=["a", "g", "s", "sigma_v"])
    return wrong, (t, y, u), res


def test_the_fitted_model_has_the_fits_likelihood_and_every_fitted_value(started_wrong):
    _, (t, y, u), res = started_wrong
    model = res.model
    assert isinstance(model, tdfilter.Scenario)
    assert model.fit(t, y, u=u).llf == pytest.approx(res.llf, abs=1e-6)
    d = res.to_dict()
    assert d["delay"]["grid_best"]["delay"] == pytest.approx(1.55, abs=0.051)
    # refitting the fitted model from its own values finds the same optimum
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tdfilter.TdfilterWarning)
        again = model.fit(t, y, u=u, input_delay="1.45:1.65:0.05", fit=["a", "g", "s", "sigma_v"])
    assert again.llf == pytest.approx(res.llf, abs=1e-6)
    for name in ["a", "g", "s", "sigma_v"]:
        assert again.params[name] == pytest.approx(res.params[name], rel=1e-3)


def test_forecasts_and_residuals_are_the_fitted_models(started_wrong):
    wrong, (t, y, u), res = started_wrong
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tdfilter.TdfilterWarning)
        direct = res.model.forecast(t, y, horizon=5 * res.model.dt, u=u)
        mine = res.forecast(5)
        # a fit's params set every value it has, the dead time included
        by_params = wrong.forecast(t, y, horizon=5 * res.model.dt, u=u, set=res.params)
    assert np.asarray(mine) == pytest.approx(direct["m_y1"][:5], rel=1e-12)
    assert by_params["m_y1"] == pytest.approx(direct["m_y1"], rel=1e-12)
    assert list(mine.index) == pytest.approx(t[-1] + res.model.dt * np.arange(1, 6))
    frame = res.get_forecast(5).summary_frame(alpha=0.05)
    assert list(frame.columns) == ["mean", "mean_se", "mean_ci_lower", "mean_ci_upper"]
    assert frame["mean_se"].to_numpy() == pytest.approx(np.sqrt(direct["var_y1"][:5]), rel=1e-12)
    assert frame["mean_ci_upper"].to_numpy() == pytest.approx(
        frame["mean"].to_numpy() + 1.959963984540054 * frame["mean_se"].to_numpy(), rel=1e-12)
    # the residuals of the fitted model are white; the scenario's dead time with the
    # fitted constants (what `set=fit.constants` gave before) is not
    r = res.model.residuals(t, y, u=u)["components"][0]
    assert r["p_value"] > 0.01 and r["variance"] == pytest.approx(1.0, abs=0.1)
    bad = wrong.residuals(t, y, u=u, set=res.constants)["components"][0]
    assert bad["p_value"] < 1e-6 and bad["variance"] > 1.2
    # raw residuals and fitted values, indexed like the record
    assert len(res.resid) == len(t) and list(res.resid.index) == pytest.approx(t)
    assert (res.resid + res.fittedvalues).to_numpy() == pytest.approx(y, rel=1e-12, abs=1e-12)
    assert "Ljung-Box" in str(res.summary())


def test_a_planned_input_is_read_past_the_record_after_its_dead_time(started_wrong):
    _, (t, y, u), res = started_wrong
    tau = res.to_dict()["delay"]["grid_best"]["delay"]
    dt = res.model.dt
    steps = 40
    hold = np.full(steps, u[-1])
    switch = -hold
    with warnings.catch_warnings():
        warnings.simplefilter("error", tdfilter.TdfilterWarning)
        held = res.forecast(steps, u=hold).to_numpy()
        switched = res.forecast(steps, u=switch).to_numpy()
    # the input switched at the record's end reaches the output only after the dead time
    lag = int(math.floor(tau / dt + 1e-9))
    assert switched[:lag] == pytest.approx(held[:lag], rel=1e-12)
    assert abs(switched[-1] - held[-1]) > 0.5
    # the same as the fitted model's forecast given the whole input
    whole = res.model.forecast(t, y, horizon=steps * dt, u=np.concatenate([u, switch]))
    assert switched == pytest.approx(whole["m_y1"][:steps], rel=1e-12)
    # no planned input: the last held, and said
    with pytest.warns(tdfilter.TdfilterWarning, match="held at its last row"):
        assert res.forecast(steps).to_numpy() == pytest.approx(held, rel=1e-12)
    with pytest.raises(ValueError, match="planned inputs"):
        res.forecast(3, u=np.zeros(4))


def test_cov_params_gives_the_delta_method_and_delays_take_any_level(started_wrong):
    _, _, res = started_wrong
    cov = res.cov_params()
    assert list(cov.index) == res.fitted_names
    for name in ["a", "g", "s", "sigma_v"]:
        assert cov.loc[name, name] == pytest.approx(res.bse[name] ** 2, rel=1e-12)
    corr = res.to_dict()["correlation"]
    i, j = corr["names"].index("a"), corr["names"].index("g")
    assert cov.loc["a", "g"] == pytest.approx(corr["matrix"][i][j] * res.bse["a"] * res.bse["g"], rel=1e-12)
    assert math.isnan(cov.loc["input_delay", "input_delay"])
    lo95, hi95 = np.asarray(res.conf_int(0.05))[-1]
    lo50, hi50 = np.asarray(res.conf_int(0.5))[-1]
    assert lo95 <= lo50 <= res.params["input_delay"] <= hi50 <= hi95


def test_datetimes_carry_to_the_forecasts_index_and_the_result_pickles(started_wrong):
    pd = pytest.importorskip("pandas")
    wrong, (t, y, u), _ = started_wrong
    when = pd.date_range("2024-01-01", periods=len(t), freq="6min")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tdfilter.TdfilterWarning)
        res = wrong.fit(pd.Series(when), y, u=u, input_delay="1.5,1.55,1.6", time_unit="h", fit=["a"])
        f = res.forecast(3, u=np.ones(3))
    assert list(f.index) == [when[-1] + pd.Timedelta(minutes=6 * k) for k in (1, 2, 3)]
    assert list(res.resid.index[-2:]) == list(when[-2:])
    back = pickle.loads(pickle.dumps(res))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tdfilter.TdfilterWarning)
        assert back.forecast(3, u=np.ones(3)).to_numpy() == pytest.approx(f.to_numpy(), rel=1e-12)
    assert back.model.fit(when, y, u=u, time_unit="h").llf == pytest.approx(res.llf, abs=1e-6)


def test_a_result_made_from_a_report_says_it_carries_no_model(started_wrong):
    _, _, res = started_wrong
    bare = tdfilter.FitResult(res.to_dict(), warn=False)
    with pytest.raises(ValueError, match="carries no fitted model"):
        bare.model
    with pytest.raises(ValueError, match="carries no record"):
        bare.forecast(2)
