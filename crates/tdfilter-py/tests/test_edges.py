"""The edges of issue 40 from Python: times as datetimes and timedeltas (read in the unit
the user names, refused without one), pandas objects taken in index order only where it
increases, messages in Python's words, `from_dict`'s NaN with its key, `read_record` with
the inputs and `tdfilter.dask.profile` with `u=` and `input_delay=`."""
import datetime as dt
import inspect
import subprocess

import numpy as np
import pytest

import tdfilter
from test_tdfilter import EXAMPLES, cli, read_csv, same_bits

pd = pytest.importorskip("pandas")


@pytest.fixture(scope="module")
def feedback():
    """delayed-feedback.toml (dt = 0.01) and 300 rows of a simulation, from t = 0."""
    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml")
    run = s.simulate(seed=3)
    t, y = np.array(run["t"][:300]), np.array(run["y1"][:300])
    assert t[0] == 0.0
    return s, t, y


@pytest.fixture(scope="module")
def plant():
    """dead-time.toml (dt = 0.1, one input u1) and a simulation."""
    s = tdfilter.Scenario.load(EXAMPLES / "dead-time.toml")
    run = s.simulate(seed=4)
    return s, np.array(run["t"]), np.array(run["y1"]), np.array(run["u1"])


def gc(run):
    return run.as_array()


def test_datetimes_are_read_in_the_unit_named_and_refused_without_one(feedback):
    s, t, y = feedback
    ref = gc(s.filter(t, y, estimator="gaussian-closure"))
    start = pd.Timestamp("2024-03-01 12:00")
    # dt = 0.01 of an hour = 36 s; of a second = 10 ms
    hourly = pd.date_range(start, periods=len(t), freq="36s")
    fast = pd.date_range(start, periods=len(t), freq="10ms")
    forms = {
        "DatetimeIndex": (hourly, "h"),
        "Series of datetimes": (pd.Series(hourly), "h"),
        "datetime64[s]": (hourly.to_numpy().astype("datetime64[s]"), "h"),
        "datetime64[ms] in seconds": (fast.to_numpy().astype("datetime64[ms]"), "s"),
        "DatetimeIndex in ms": (fast, "s"),
        "python datetimes": (list(hourly.to_pydatetime()), "h"),
        "time-zone aware": (hourly.tz_localize("Europe/Paris"), "h"),
        "aware, mixed zones": ([x.tz_localize("UTC").tz_convert("Asia/Kolkata" if k % 2 else "America/Lima")
                                for k, x in enumerate(hourly)], "h"),
        "TimedeltaIndex": (pd.to_timedelta(np.arange(len(t)) * 36, unit="s"), "h"),
        "python timedeltas": ([dt.timedelta(seconds=36 * k) for k in range(len(t))], "h"),
        "a duration as the unit": (hourly, dt.timedelta(hours=1)),
        "minutes": (hourly, "min"),
    }
    for name, (times, unit) in forms.items():
        expected = ref if unit != "min" else gc(s.filter(t * 60, y, estimator="gaussian-closure"))
        got = s.filter(times, y, estimator="gaussian-closure", time_unit=unit)
        assert same_bits(gc(got), expected), name
    # without a unit: refused, saying how to pass them (pandas' microseconds are no time)
    for times in (hourly, fast, pd.Series(hourly), hourly.to_numpy(), list(hourly.to_pydatetime()),
                  pd.to_timedelta(np.arange(len(t)), unit="s")):
        with pytest.raises(tdfilter.ScenarioError, match=r"t holds (datetimes|timedeltas).*time_unit="):
            s.filter(times, y, estimator="gaussian-closure")
    with pytest.raises(tdfilter.ScenarioError, match="time_unit='h' is for times that are datetimes"):
        s.filter(t, y, estimator="gaussian-closure", time_unit="h")
    with pytest.raises(tdfilter.ScenarioError, match="'m' could be minutes or months"):
        s.filter(hourly, y, time_unit="m")
    with pytest.raises(tdfilter.ScenarioError, match="no time zone"):
        s.filter([hourly[0].tz_localize("UTC")] + list(hourly[1:].to_pydatetime()), y, time_unit="h")
    with pytest.raises(tdfilter.ScenarioError, match="row 2 has no time"):
        s.filter(hourly.insert(2, pd.NaT)[:-1], y, time_unit="h")
    with pytest.raises(tdfilter.ScenarioError, match="months and years have no fixed length"):
        s.filter(np.arange(len(t)).astype("datetime64[M]"), y, time_unit="D")
    with pytest.raises(tdfilter.ScenarioError, match="y: datetimes"):
        s.filter(t, hourly.to_numpy())


def test_every_record_call_takes_time_unit(feedback, plant):
    s, t, y = feedback
    hourly = pd.date_range("2024-03-01", periods=len(t), freq="36s")
    a = s.fit(hourly, y, delay=[1.36, 1.37, 1.38], estimator="gaussian-closure", time_unit="h").to_dict()
    b = s.fit(t, y, delay=[1.36, 1.37, 1.38], estimator="gaussian-closure").to_dict()
    assert a["delay"] == b["delay"] and a["loglik"] == b["loglik"]
    r1 = s.residuals(hourly, y, estimator="gaussian-closure", time_unit="h")
    r2 = s.residuals(t, y, estimator="gaussian-closure")
    assert same_bits(r1["e"], r2["e"])
    f1 = s.forecast(hourly, y, 0.5, estimator="gaussian-closure", time_unit="h")
    f2 = s.forecast(t, y, 0.5, estimator="gaussian-closure")
    assert all(same_bits(f1[k], f2[k]) for k in f2)
    with pytest.raises(tdfilter.ScenarioError, match="time_unit="):
        s.fit(hourly, y, delay=[1.37])
    # with an input: u by the same rows
    p, tp, yp, up = plant
    stamps = pd.date_range("2024-03-01", periods=len(tp), freq="6min")  # dt = 0.1 h
    g1 = p.fit(stamps, yp, u=up, input_delay="1.4:1.7:0.1", time_unit="h").to_dict()
    g2 = p.fit(tp, yp, u=up, input_delay="1.4:1.7:0.1").to_dict()
    assert g1["delay"] == g2["delay"]


def test_a_pandas_index_that_does_not_increase_is_refused(feedback):
    s, t, y = feedback
    ref = gc(s.filter(t, y, estimator="gaussian-closure"))
    series = pd.Series(y, index=t)
    # an increasing index, with gaps or not: read as it stands
    assert same_bits(gc(s.filter(t, series, estimator="gaussian-closure")), ref)
    assert same_bits(gc(s.filter(series.index, series, estimator="gaussian-closure")), ref)
    # reversed: its values in the order they stand would be the record backwards
    backwards = series.iloc[::-1]
    with pytest.raises(tdfilter.ScenarioError, match=r"y: the pandas Series's index does not increase \(row 1 has"):
        s.filter(t, backwards, estimator="gaussian-closure")
    frame = pd.DataFrame({"t": t, "y1": y}).sample(frac=1.0, random_state=1)
    with pytest.raises(tdfilter.ScenarioError, match=r"t: the pandas Series's index does not increase"):
        s.filter(frame["t"], frame["y1"], estimator="gaussian-closure")
    twice = pd.concat([pd.Series(y[:150]), pd.Series(y[150:])])  # the index 0..149, 0..149
    with pytest.raises(tdfilter.ScenarioError, match="row 150 has the index 0 after 149"):
        s.filter(t, twice)
    dup = pd.Series(y, index=[0] + list(range(len(y) - 1)))
    with pytest.raises(tdfilter.ScenarioError, match="row 1 repeats the index 0"):
        s.filter(t, dup)
    # sorted, or taken as it stands: accepted
    assert same_bits(gc(s.filter(t, backwards.sort_index(), estimator="gaussian-closure")), ref)
    # two pandas arguments: one index
    with pytest.raises(tdfilter.ScenarioError, match="t and y are pandas objects with different indexes"):
        s.filter(pd.Series(t), pd.Series(y, index=np.arange(len(y)) + 5))
    # a DataFrame's y1 .. yM by name, as a record file's header
    two = tdfilter.Scenario.load(EXAMPLES / "two-parameters.toml")
    sim = two.simulate(seed=2)
    frame = pd.DataFrame({"y2": sim["y2"], "y1": sim["y1"]})
    assert same_bits(gc(two.filter(sim["t"], frame)), gc(two.filter(sim["t"], np.column_stack([sim["y1"], sim["y2"]]))))
    # pandas' missing values (pd.NA of a nullable column) are missing samples
    nullable = pd.Series(y, dtype="Float64")
    nullable[5] = pd.NA
    with_nan = y.copy()
    with_nan[5] = np.nan
    assert same_bits(gc(s.filter(t, nullable, estimator="gaussian-closure")),
                     gc(s.filter(t, with_nan, estimator="gaussian-closure")))


def test_messages_name_python_arguments_not_flags(feedback):
    s, t, y = feedback
    full = s.simulate(seed=3)
    # an interval open at the lower end of the candidates: widen delay=
    with pytest.warns(tdfilter.BoundaryWarning, match=r"widen the range of candidates \(delay=\)$"):
        fit = s.fit(full["t"], full["y1"], delay="1.40:1.60:0.02", estimator="gaussian-closure")
    assert fit.warnings and not any("--" in w for w in fit.warnings), fit.warnings
    # open at one step: the test without the delayed term is the command line's, said so
    short = s.with_delay(0.01)
    run = short.simulate(seed=3)
    with pytest.warns(tdfilter.BoundaryWarning, match="the command line's `tdfilter fit --without-delay`"):
        short.fit(run["t"], run["y1"], delay="0.01:0.3:0.01", estimator="gaussian-closure")
    # a profile of the input's dead time alone: widen input_delay=
    p = tdfilter.Scenario.load(EXAMPLES / "dead-time.toml")
    sim = p.simulate(seed=4)
    with pytest.warns(tdfilter.BoundaryWarning, match=r"widen the range of candidates \(input_delay=\)$"):
        p.fit(sim["t"], sim["y1"], u=sim["u1"], input_delay="1.0:1.4:0.1")
    with pytest.raises(tdfilter.ScenarioError, match=r"^input_delay: the model has no delayed input term") as info:
        s.fit(t, y, input_delay="0.1:0.5:0.1")
    assert "--" not in str(info.value)
    # a name where only a known constant can stand: fit it with fit=["k"]
    text = (EXAMPLES / "consistent-h1.toml").read_text()
    bad = text.replace("a0 = [0.0]\na  = [[1.0, 0.0]]", 'a0 = [0.0]\na  = [["k", 0.0]]')
    assert bad != text
    with pytest.raises(tdfilter.ScenarioError, match=r'fit it with `fit=\["k"\]`') as info:
        tdfilter.Scenario.from_toml(bad)
    assert "--" not in str(info.value)


def test_from_dict_names_the_key_of_a_nan_or_an_infinity():
    import tomllib

    tables = tomllib.loads((EXAMPLES / "consistent-h1.toml").read_text())
    tables["model"]["a"] = np.array(tables["model"]["a"], dtype=float)
    tables["model"]["a"][0][1] = np.nan
    with pytest.raises(tdfilter.ScenarioError, match=r"^model\.a\[0\]\[1\]: NaN is not a number a scenario can hold"):
        tdfilter.Scenario.from_dict(tables)
    tables["model"]["a"][0][1] = 1.0
    tables["filter"]["p0"] = [[1.0, 0.0, 0.0], [0.0, float("inf"), 0.0], [0.0, 0.0, 1.0]]
    with pytest.raises(tdfilter.ScenarioError, match=r"^filter\.p0\[1\]\[1\]: inf is not a number"):
        tdfilter.Scenario.from_dict(tables)
    tables["filter"]["p0"] = np.eye(3)
    tables["run"]["dt"] = np.float64(-np.inf)
    with pytest.raises(tdfilter.ScenarioError, match=r"^run\.dt: -inf is not a number"):
        tdfilter.Scenario.from_dict(tables)


def test_the_forecast_docstring_says_a_horizon_off_the_grid_is_refused(feedback):
    s, t, y = feedback
    doc = inspect.getdoc(tdfilter.Scenario.forecast)
    assert "rounded up" not in doc and "refused" in doc
    with pytest.raises(tdfilter.ScenarioError, match="whole number of steps"):
        s.forecast(t, y, 0.015)


def test_read_record_returns_the_inputs_of_a_model_with_one(tmp_path):
    path = EXAMPLES / "dead-time.toml"
    rec = tmp_path / "rec.csv"
    subprocess.run([cli(), "simulate", str(path), "--seed", "4", "-o", str(rec)], check=True, capture_output=True)
    s = tdfilter.Scenario.load(path)
    out = s.read_record(rec)
    assert len(out) == 3
    t, y, u = out
    header, table = read_csv(rec)
    assert u.shape == (len(t), 1) and same_bits(u[:, 0], table[:, header.index("u1")])
    # filtered from the arrays: the CLI's output for the file, bit for bit
    est = tmp_path / "est.csv"
    subprocess.run([cli(), "filter", str(path), "--observations", str(rec), "-o", str(est)], check=True,
                   capture_output=True)
    header, table = read_csv(est)
    run = s.filter(t, y, u=u)
    assert run.columns == header and same_bits(run.as_array(), table)
    # the reader's rules: samples may be missing, the input and grid times not
    (tmp_path / "gap.csv").write_text("t,y1,u1\n0.0,0.1,1\n0.1,,1\n0.3,0.2,0\n")
    with pytest.raises(tdfilter.ScenarioError, match="line 4: t = 0.3 leaves grid times without a row"):
        s.read_record(tmp_path / "gap.csv")
    (tmp_path / "hole.csv").write_text("t,y1,u1\n0.0,0.1,1\n0.1,0.2,\n")
    with pytest.raises(tdfilter.ScenarioError, match="line 3, column `u1`: missing"):
        s.read_record(tmp_path / "hole.csv")
    (tmp_path / "none.csv").write_text("t,y1\n0.0,0.1\n")
    with pytest.raises(tdfilter.ScenarioError, match="missing column `u1`"):
        s.read_record(tmp_path / "none.csv")
    # a model without an input: (t, y) as before
    assert len(tdfilter.Scenario.load(EXAMPLES / "two-parameters.toml").read_record(
        EXAMPLES / "records" / "two-sensors.csv")) == 2


def test_dask_profile_takes_an_input_and_its_dead_time(plant):
    distributed = pytest.importorskip("distributed")
    import tdfilter.dask

    s = tdfilter.Scenario.load(EXAMPLES / "dead-time.toml")
    runs = [s.simulate(seed=k) for k in (4, 5)]
    records = [(r["t"], r["y1"], r["u1"]) for r in runs]
    grid = "1.4:1.7:0.1"
    with pytest.raises(tdfilter.ScenarioError, match=r"records\[0\] has its own input"):
        tdfilter.dask.profile(s, records, u=runs[0]["u1"], input_delay=grid, client=object())
    with pytest.raises(tdfilter.ScenarioError, match=r"records\[1\]: expected \(t, y\) or \(t, y, u\)"):
        tdfilter.dask.profile(s, [records[0], (runs[1]["t"],)], input_delay=grid, client=object())
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        fits = tdfilter.dask.profile(s, records, input_delay=grid, fit=["a"], client=client)
        same_u = tdfilter.dask.profile(s, [(r["t"], r["y1"]) for r in runs[:1]], u=runs[0]["u1"],
                                       input_delay=[1.4, 1.5, 1.6, 1.7], client=client)
        joint = tdfilter.dask.profile(s, records[:1], "0.1:0.2:0.1", input_delay=grid, client=client)
    for (t, y, u), f in zip(records, fits):
        d = f.to_dict()
        assert d["profiled"] == "input_delay"
        assert d["delay"] == s.fit(t, y, u=u, input_delay=grid, fit=["a"]).to_dict()["delay"]
    assert same_u[0].to_dict()["delay"]["grid"] == s.fit(*records[0][:2], u=records[0][2],
                                                          input_delay=grid).to_dict()["delay"]["grid"]
    assert joint[0].to_dict()["profiled"] == "delay,input_delay"


def test_a_fit_notice_is_not_an_identification_warning():
    """The warnings' classes come from the report's kinds: the notice of refused
    evaluations is a FitNotice (not an IdentificationWarning, so that
    simplefilter("error", IdentificationWarning) keeps ordinary fits alive); an approximate
    likelihood is an ApproximationWarning."""
    report = {
        "estimator": "ekf", "loglik": -1.0, "nobs": 10, "fitted": 1, "aic": 4.0, "bic": 4.3,
        "delay": None, "parameters": {"a": {"estimate": -0.5, "se": 0.1, "ci95": [-0.7, -0.3]}},
        "warnings": ["12 likelihood evaluations of the optimiser were refused or diverged (counted as infinitely unlikely), first: the delay is not identified",
                     "the paper filter's likelihood is approximate and biased for identification"],
        "warning_kinds": ["notice", "approximation"],
    }
    with pytest.warns(tdfilter.TdfilterWarning) as caught:
        r = tdfilter.FitResult(report)
    assert [w.category for w in caught] == [tdfilter.FitNotice, tdfilter.ApproximationWarning]
    assert r.warning_categories == [tdfilter.FitNotice, tdfilter.ApproximationWarning]
    assert not issubclass(tdfilter.FitNotice, tdfilter.IdentificationWarning)


def test_a_stationary_fit_survives_identification_warnings_as_errors(plant):
    """A stationary fit whose simplex steps onto unstable models (refused, a notice) runs
    with IdentificationWarning raised as an error: started at a = -0.05, its first simplex
    has a vertex at a = +0.05."""
    import warnings as w
    s, t, y, u = plant
    text = (open(EXAMPLES / "dead-time.toml").read()
            .replace('variant = "ekf"', 'variant = "ekf"\nstart = "stationary"')
            .replace("m0      = [0.0]\np0      = [[1.0]]\n", "")
            .replace("[parameters.a]\nvalue = -0.5", "[parameters.a]\nvalue = -0.05"))
    st = tdfilter.Scenario.from_toml(text)
    with w.catch_warnings(record=True) as caught:
        w.simplefilter("always")
        w.simplefilter("error", tdfilter.IdentificationWarning)
        fit = st.fit(t[:400], y[:400], u=u[:400], fit=["a", "g", "s"])
    notices = [c for c in caught if issubclass(c.category, tdfilter.FitNotice)]
    assert any("refused" in str(c.message) for c in notices), [str(c.message) for c in caught]
    assert fit.params["a"] < 0


def test_fit_uses_the_exact_filter_where_the_scenario_names_none(plant):
    s, t, y, u = plant
    text = open(EXAMPLES / "dead-time.toml").read().replace('variant = "ekf"', "")
    bare = tdfilter.Scenario.from_toml(text)
    fit = bare.fit(t[:300], y[:300], u=u[:300], fit=["a", "g"])
    assert fit.estimator == "ekf"
    assert not any(issubclass(c, tdfilter.ApproximationWarning) for c in fit.warning_categories)
    with pytest.warns(tdfilter.ApproximationWarning, match='the ekf is exact for this model \\(estimator="ekf"\\)'):
        bare.fit(t[:300], y[:300], u=u[:300], fit=["a", "g"], estimator="gaussian-closure")


def test_fit_reports_its_progress_and_an_exception_there_stops_it(plant):
    s, t, y, u = plant
    calls = []
    fit = s.fit(t, y, u=u, input_delay="1.3:1.8:0.05", fit=["a", "g"], progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1] == (11, 11), calls
    assert all(total == 11 and 0 <= done <= 11 for done, total in calls)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)
    assert fit.input_delay is not None
    with pytest.raises(TypeError, match="progress: expected a callable"):
        s.fit(t, y, u=u, progress=3)

    class Stop(Exception):
        pass

    def stop(done, total):
        raise Stop()

    with pytest.raises(Stop):
        s.fit(t, y, u=u, input_delay="0.5:3.0:0.01", fit=["a", "g", "s", "sigma_v"], progress=stop)


def test_a_forecast_too_long_to_keep_is_refused_not_an_abort(plant):
    s, t, y, u = plant
    with pytest.raises(tdfilter.EstimatorError, match="a forecast of 1000000000 steps needs .* above the limit"):
        s.forecast(t, y, u=u, horizon=1e8)
