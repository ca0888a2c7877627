"""Arguments as NumPy and pandas users pass them, options that do not apply, explicit delay
candidates, divergence raised with the rows attached, and fork safety."""
import multiprocessing
import pathlib

import numpy as np
import pytest

import tdfilter

ROOT = pathlib.Path(__file__).resolve().parents[3]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="module")
def feedback():
    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml").with_delay(1.37)
    run = s.simulate(seed=3)
    return s, np.array(run["t"]), np.array(run["y1"])


def test_records_in_every_form_numpy_reads_give_the_same_run(feedback):
    s, t, y = feedback
    ref = s.filter(t, y.reshape(-1, 1), estimator="gaussian-closure").as_array()
    k = np.arange(len(t))  # integer times on a grid of dt = 0.01: scale them
    forms = [
        (t, y),  # 1-D y for M = 1
        (t.tolist(), y.tolist()),  # lists
        ((k * 0.01).tolist(), y.reshape(-1, 1)),
        (t, np.asfortranarray(y.reshape(-1, 1))),  # any memory layout
    ]
    for ti, yi in forms:
        np.testing.assert_array_equal(s.filter(ti, yi, estimator="gaussian-closure").as_array(), ref)
    # float32 and int64 arrays are converted (as numpy.asarray(x, float64) does), not refused
    y32 = y[:50].astype(np.float32)
    np.testing.assert_array_equal(s.filter(t[:50], y32, estimator="gaussian-closure").as_array(),
                                  s.filter(t[:50], y32.astype(np.float64), estimator="gaussian-closure").as_array())
    ints = s.with_delay(1.37)
    text = (EXAMPLES / "consistent-h1.toml").read_text().replace("dt      = 0.005", "dt      = 1.0").replace(
        "delay   = 1.0", "delay   = 2.0").replace("horizon = 20.0", "horizon = 40.0")
    yearly = tdfilter.Scenario.from_toml(text)
    r = yearly.filter(np.arange(1990, 2000, dtype=np.int64), np.arange(10, dtype=np.int64), estimator="ekf")
    assert len(r) == 11 and r["t"][-1] == 2000.0
    assert ints.delay == 1.37


def test_pandas_series_and_dataframe_columns(feedback):
    pd = pytest.importorskip("pandas")
    s, t, y = feedback
    ref = s.filter(t, y, estimator="gaussian-closure").as_array()
    df = pd.DataFrame({"t": t, "y1": y})
    np.testing.assert_array_equal(s.filter(df["t"], df["y1"], estimator="gaussian-closure").as_array(), ref)
    np.testing.assert_array_equal(s.filter(df["t"], df[["y1"]], estimator="gaussian-closure").as_array(), ref)


def test_clear_value_errors(feedback):
    s, t, y = feedback
    with pytest.raises(ValueError, match="seed: expected a whole number"):
        s.simulate(seed=-1)
    with pytest.raises(ValueError, match="seed"):
        s.with_seed(-3)
    with pytest.raises(TypeError, match=r"fit: expected a list of names such as \['theta'\], not the string 'theta'"):
        s.fit(t, y, fit="theta")
    with pytest.raises(TypeError, match="estimators: expected a list"):
        s.compare(2, estimators="ekf")
    with pytest.raises(ValueError, match="particles: only the particle filter"):
        s.simulate(estimator="ekf", particles=100)
    with pytest.raises(ValueError, match="stages: only erlang-chain"):
        s.filter(t, y, estimator="pf", stages=4)
    with pytest.raises(ValueError, match="particles"):
        s.compare(2, estimators=["ekf"], particles=10)
    with pytest.raises(ValueError, match="particles: 1 is outside 2..=10000000"):
        s.simulate(estimator="pf", particles=1)
    with pytest.raises(TypeError, match="unexpected keyword argument 'particle'.*particles, stages"):
        s.simulate(estimator="pf", particle=100)
    assert tdfilter.estimator_options()["particles"][:3] == ("pf", 1000, (2, 10_000_000))
    assert tdfilter.estimator_options()["stages"][:3] == ("erlang-chain", 10, (1, 1000))
    with pytest.raises(ValueError, match="M = 1|one row per time"):
        s.filter(t[:10], y[:11])
    two = tdfilter.Scenario.load(EXAMPLES / "two-parameters.toml")
    with pytest.raises(ValueError, match="1-D, but the scenario's observation has M = 2"):
        two.filter(t, y)
    with pytest.raises(ValueError, match="complex"):
        s.filter(t, y + 0j)
    with pytest.raises(FileNotFoundError):
        tdfilter.Scenario.load(EXAMPLES / "no-such-file.toml")


def test_delay_candidates_are_explicit_and_ranges_are_text(feedback):
    s, t, y = feedback
    three = s.fit(t, y, delay=np.array([1.2, 1.3, 1.4]), estimator="gaussian-closure").to_dict()
    assert three["delay"]["grid"] == pytest.approx([1.2, 1.3, 1.4])
    five = s.fit(t, y, delay=[1.4, 1.2, 1.3, 1.5, 1.1], estimator="gaussian-closure").to_dict()
    assert five["delay"]["grid"] == pytest.approx([1.1, 1.2, 1.3, 1.4, 1.5])  # sorted
    ranged = s.fit(t, y, delay="1.1:1.5:0.1", estimator="gaussian-closure").to_dict()
    assert ranged["delay"]["grid"] == five["delay"]["grid"]
    assert ranged["delay"]["loglik"] == five["delay"]["loglik"]
    with pytest.raises(ValueError, match="same candidate"):
        s.fit(t, y, delay=[1.2, 1.2], estimator="gaussian-closure")
    with pytest.raises(ValueError, match="whole number of steps"):
        s.fit(t, y, delay=[1.2345], estimator="gaussian-closure")
    for fit in (three, five, ranged):
        d = fit["delay"]
        lo = d["ci95"][0] if d["ci95"][0] is not None else d["grid"][0]
        hi = d["ci95"][1] if d["ci95"][1] is not None else d["grid"][-1]
        assert lo <= d["estimate"] <= hi


def exploding():
    """x grows as exp(5 t): the log-likelihood overflows near t = 71, the truth stays finite."""
    text = (EXAMPLES / "delayed-feedback.toml").read_text()
    text = text.replace('a       = [[0.0]]', 'a       = [[5.0]]').replace("horizon = 50.0", "horizon = 100.0")
    return tdfilter.Scenario.from_toml(text)


def test_divergence_raises_with_the_rows_up_to_it():
    s = exploding()
    with pytest.raises(tdfilter.DivergenceError) as info:
        s.simulate(estimator="gaussian-closure")
    e = info.value
    assert isinstance(e, tdfilter.EstimatorError)
    assert 0 < e.step < s.steps and e.time == pytest.approx(e.step * s.dt)
    run = e.run
    assert len(run) == s.steps + 1, "a simulation's truth goes on to the end"
    assert np.isfinite(run["x1"]).all()
    m = run["m_x1"]
    assert np.isfinite(m[: e.step + 1]).all() and np.isnan(m[e.step + 1:]).all()
    assert run.failure is not None and f"t = {round(e.time, 6):g}" in str(e)
    # a record that makes the filter diverge: the rows up to it
    with pytest.raises(tdfilter.DivergenceError) as info:
        s.filter(run["t"], run["y1"], estimator="gaussian-closure")
    assert len(info.value.run) == info.value.step + 1


def _fit_in_child(args):
    s, t, y = args
    return s.fit(t, y, delay="1.2:1.5:0.1", estimator="gaussian-closure").to_dict()["delay"]["grid"]


def test_a_fork_after_parallel_work_in_the_parent_still_works(feedback):
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("no fork on this platform")
    s, t, y = feedback
    parent = _fit_in_child((s, t, y))  # the parent's worker threads exist now
    s.compare(2, estimators=["gaussian-closure", "ekf"])
    with multiprocessing.get_context("fork").Pool(1) as pool:
        # a deadlock shows as a timeout, not as a hang of the suite
        child = pool.apply_async(_fit_in_child, ((s, t, y),)).get(timeout=300)
        summary = pool.apply_async(_compare_in_child, (s,)).get(timeout=300)
    assert child == parent
    assert summary == s.compare(2, estimators=["gaussian-closure", "ekf"]).columns


def _compare_in_child(s):
    return s.compare(2, estimators=["gaussian-closure", "ekf"]).columns


def _odd_values(rng):
    """Arguments a user (or a bug) might pass: numbers of every kind, arrays of odd shapes
    and dtypes, strings, None, nested and empty things."""
    n = int(rng.integers(0, 6))
    pool = [
        None, -1, 0, 1, 2**64, -(2**70), 3.5, float("nan"), float("inf"), "", "theta", "1:2",
        "1.2,1.3", "0.01:40:0.01", [], [[]], [1.2, "x"], {"a": 1}, object(), b"1.0",
        np.array([]), np.zeros((2, 3, 4)), np.array(["a", "b"]), np.array([1, 2], dtype=np.int8),
        np.array([1.0 + 2j]), np.arange(n, dtype=np.float32), np.full(n, np.nan), [1.37] * n,
        True, np.float64(1.37), np.int64(5),
    ]
    return pool[int(rng.integers(0, len(pool)))]


@pytest.mark.filterwarnings("ignore::tdfilter.TdfilterWarning")  # fit's own sentences, meant
@pytest.mark.filterwarnings("error")  # any other warning is a finding
def test_any_argument_is_a_result_or_a_value_or_type_error(feedback):
    # an adversarial pass over the Python arguments: 600 seeded random calls; anything
    # but success, ValueError (ScenarioError), TypeError or a DivergenceError is a finding
    s, t, y = feedback
    t, y = t[:200], y[:200]
    rng = np.random.default_rng(2026)
    allowed = (ValueError, TypeError, tdfilter.EstimatorError)
    calls = [
        lambda a: s.filter(a, y, estimator="gaussian-closure"),
        lambda a: s.filter(t, a, estimator="gaussian-closure"),
        lambda a: s.fit(t, y, delay=a, estimator="gaussian-closure"),
        lambda a: s.fit(t, y, fit=a, estimator="gaussian-closure", delay=[1.37]),
        lambda a: s.simulate(seed=a, estimator="gaussian-closure"),
        lambda a: s.filter(t, y, estimator="pf", particles=a),
        lambda a: s.compare(1, estimators=a),
        lambda a: s.compare(a, estimators=["gaussian-closure"]),
        lambda a: s.with_seed(a),
        lambda a: s.with_delay(a),
    ]
    outcomes = {"ok": 0, "refused": 0}
    for _ in range(600):
        call = calls[int(rng.integers(0, len(calls)))]
        value = _odd_values(rng)
        try:
            call(value)
            outcomes["ok"] += 1
        except allowed:
            outcomes["refused"] += 1
    assert outcomes["ok"] > 0 and outcomes["refused"] > 0, outcomes
