"""The Python package against the command-line tool (bit for bit), its errors, the
identification call, the GIL and Ctrl-C."""
import _thread
import csv
import json
import os
import pathlib
import subprocess
import threading
import time

import numpy as np
import pytest

import tdfilter

ROOT = pathlib.Path(__file__).resolve().parents[3]
EXAMPLES = ROOT / "examples"


def cli():
    """The tdfilter binary of this checkout (TDFILTER_BIN, else target/{release,debug})."""
    for p in [os.environ.get("TDFILTER_BIN"), ROOT / "target/release/tdfilter", ROOT / "target/debug/tdfilter"]:
        if p and pathlib.Path(p).exists():
            return str(p)
    pytest.skip("build the CLI first (cargo build)")


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return header, np.array([[float(v) for v in r] for r in body]).reshape(len(body), len(header))


def same_bits(a, b):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


@pytest.mark.parametrize("scenario,estimator", [
    ("consistent-h1.toml", "gaussian-closure"),
    ("two-parameters.toml", "paper"),
    ("delayed-feedback.toml", "ekf"),
    ("delayed-feedback.toml", "erlang-chain"),
])
def test_simulate_equals_the_cli_bit_for_bit(tmp_path, scenario, estimator):
    out = tmp_path / "sim.csv"
    subprocess.run([cli(), "simulate", str(EXAMPLES / scenario), "--estimator", estimator, "--seed", "3",
                    "-o", str(out)], check=True, capture_output=True)
    header, table = read_csv(out)
    run = tdfilter.Scenario.load(EXAMPLES / scenario).simulate(seed=3, estimator=estimator)
    assert run.columns == header
    assert same_bits(run.as_array(), table)
    for j, name in enumerate(header):
        assert same_bits(run[name], table[:, j]), name
    assert run.loglik == table[-1, header.index("loglik")]
    assert run.failure is None


def test_filter_of_a_record_with_gaps_equals_the_cli(tmp_path):
    s = tdfilter.Scenario.load(EXAMPLES / "two-parameters.toml")
    record = EXAMPLES / "records/two-sensors.csv"
    out = tmp_path / "est.csv"
    subprocess.run([cli(), "filter", str(EXAMPLES / "two-parameters.toml"), "--observations", str(record),
                    "--estimator", "gaussian-closure", "-o", str(out)], check=True, capture_output=True)
    header, table = read_csv(out)
    # the same record as arrays: rows with times, NaN for empty / NA / NaN cells
    with open(record, newline="") as f:
        rows = list(csv.DictReader(f))
    cell = lambda v: float("nan") if v in ("", "NA", "NaN", "nan") else float(v)
    t = np.array([float(r["t"]) for r in rows])
    y = np.array([[cell(r["y1"]), cell(r["y2"])] for r in rows])
    run = s.filter(t, y, estimator="gaussian-closure")
    assert run.columns == header
    assert len(run) == 4002 == table.shape[0]  # every grid time, and the state after the last sample
    assert same_bits(run.as_array(), table)


def test_columns_are_read_only_views():
    run = tdfilter.Scenario.load(EXAMPLES / "consistent-h1.toml").simulate()
    a = run.as_array()
    assert a.dtype == np.float64 and a.shape == (len(run), len(run.columns))
    assert np.shares_memory(a, run["m_theta"])
    with pytest.raises(ValueError):
        run["t"][0] = 1.0
    with pytest.raises(KeyError, match="no column `nope`"):
        run["nope"]


def test_errors_are_scenario_errors_naming_the_field():
    text = (EXAMPLES / "consistent-h1.toml").read_text()
    with pytest.raises(tdfilter.ScenarioError, match="run.dt"):
        tdfilter.Scenario.from_toml(text.replace("dt      = 0.005", "dt      = -1.0"))
    assert issubclass(tdfilter.ScenarioError, ValueError)
    s = tdfilter.Scenario.from_toml(text)
    with pytest.raises(tdfilter.ScenarioError, match="unknown estimator `kalman`"):
        s.simulate(estimator="kalman")
    with pytest.raises(tdfilter.ScenarioError, match="not on the grid"):
        s.filter(np.array([0.0, 0.0025]), np.zeros((2, 1)))
    with pytest.raises(tdfilter.ScenarioError, match="whole number of steps"):
        s.with_delay(1.0001)


def test_copies_with_another_delay_or_seed():
    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml")
    assert (s.dim, s.obs_dim, s.dt, s.delay, s.names) == (2, 1, 0.01, 1.37, ["x1", "theta"])
    assert s.with_delay(1.0).delay == 1.0 and s.delay == 1.37
    a, b = s.with_seed(5).simulate(), s.simulate(seed=5)
    assert same_bits(a.as_array(), b.as_array())


def test_a_record_file_reads_as_the_cli_reads_it(tmp_path):
    s = tdfilter.Scenario.load(EXAMPLES / "two-parameters.toml")
    path = EXAMPLES / "records" / "two-sensors.csv"
    t, y = s.read_record(path)
    assert y.shape == (len(t), 2) and np.isnan(y).any()
    # filtered from the arrays: the CLI's output for the file, bit for bit
    out = tmp_path / "est.csv"
    subprocess.run([cli(), "filter", str(EXAMPLES / "two-parameters.toml"), "--observations", str(path),
                    "-o", str(out)], check=True, capture_output=True)
    header, table = read_csv(out)
    run = s.filter(t, y)
    assert run.columns == header and same_bits(run.as_array(), table)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,y1,y2\n0.0,1,2\n0.0075,1,2\n")
    with pytest.raises(tdfilter.ScenarioError, match="line 3: t = 0.0075 is not on the grid"):
        s.read_record(bad)
    with pytest.raises(FileNotFoundError):
        s.read_record(tmp_path / "none.csv")


def test_a_scenario_from_arrays_is_the_file_bit_for_bit():
    import pickle
    import tomllib
    with open(EXAMPLES / "delayed-feedback.toml", "rb") as f:
        tables = tomllib.load(f)
    # the matrices as NumPy arrays, as a user building a model in code has them
    tables["model"]["b"] = np.array(tables["model"]["b"])
    tables["observation"]["a"] = np.array(tables["observation"]["a"])
    tables["filter"]["p0"] = np.array(tables["filter"]["p0"])
    built = tdfilter.Scenario.from_dict(tables)
    loaded = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml")
    assert (built.names, built.dt, built.delay) == (loaded.names, loaded.dt, loaded.delay)
    assert same_bits(built.simulate(seed=4).as_array(), loaded.simulate(seed=4).as_array())
    assert same_bits(pickle.loads(pickle.dumps(built)).simulate(seed=4).as_array(),
                     loaded.simulate(seed=4).as_array())
    del tables["filter"]
    with pytest.raises(tdfilter.ScenarioError, match="filter"):
        tdfilter.Scenario.from_dict(tables)
    with pytest.raises(tdfilter.ScenarioError, match="not a mapping"):
        tdfilter.Scenario.from_dict({"model": object()})


def test_fit_has_the_cli_schema_and_recovers_the_delay(tmp_path):
    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml")
    run = s.simulate()
    t, y = run["t"], np.column_stack([run["y1"]])
    res = s.fit(t, y, delay="1.0:1.8:0.02", estimator="ekf")
    j = res.to_dict()
    assert set(j) == {"estimator", "loglik", "delay", "parameters", "nobs", "fitted", "aic", "bic", "start",
                      "burn_in", "profiled", "correlation", "evaluations", "seconds", "warnings", "warning_kinds"}
    assert j["fitted"] == 1 and j["start"] == "constant" and j["aic"] == 2 - 2 * j["loglik"]
    lo, hi = j["delay"]["ci95"]
    assert lo < 1.37 < hi and len(j["delay"]["grid"]) == 41
    assert j["parameters"]["theta"]["method"] == "online"
    # the CLI on the same record gives the same numbers
    rec = tmp_path / "rec.csv"
    subprocess.run([cli(), "simulate", str(EXAMPLES / "delayed-feedback.toml"), "-o", str(rec)], check=True,
                   capture_output=True)
    out = subprocess.run([cli(), "fit", str(EXAMPLES / "delayed-feedback.toml"), "--observations", str(rec),
                          "--delay", "1.0:1.8:0.02", "--estimator", "ekf", "--json"], check=True,
                         capture_output=True, text=True)
    c = json.loads(out.stdout)
    assert c["delay"] == j["delay"] and c["loglik"] == j["loglik"] and c["parameters"] == j["parameters"]
    assert (c["nobs"], c["aic"], c["bic"]) == (j["nobs"], j["aic"], j["bic"])
    m = s.fit(t, y, fit=["theta"]).to_dict()
    assert m["delay"] is None and m["parameters"]["theta"]["method"] == "mle"


def _when_started(action, done):
    """Run `action` on a thread once a call's work is under way (the package's own
    counter, not a wall clock) unless `done` is set first; return the thread."""
    def wait():
        while tdfilter._tdfilter._running() == 0:
            if done.is_set():
                return
            time.sleep(0.001)
        action()

    th = threading.Thread(target=wait)
    th.start()
    return th


def test_long_calls_release_the_gil():
    s = tdfilter.Scenario.load(EXAMPLES / "consistent-h1.toml")
    ticks = []

    def count():
        # Python code running while the call's work is under way: possible only when
        # the call released the GIL
        while tdfilter._tdfilter._running() > 0 and len(ticks) < 10:
            ticks.append(1)
            time.sleep(0.001)

    done = threading.Event()
    th = _when_started(count, done)
    s.simulate(estimator="pf", particles=3000)
    done.set()
    th.join()
    assert len(ticks) >= 1, "no Python code ran during the call: the GIL was held"


def test_ctrl_c_interrupts_a_long_call():
    s = tdfilter.Scenario.load(EXAMPLES / "consistent-h1.toml")
    # interrupt once the work has started (a call that would take minutes to finish)
    done = threading.Event()
    th = _when_started(_thread.interrupt_main, done)
    try:
        with pytest.raises(KeyboardInterrupt):
            s.simulate(estimator="pf", particles=200000)
    finally:
        done.set()
        th.join()
    assert tdfilter._tdfilter._running() == 0, "the work stopped before the call returned"


def test_ctrl_c_interrupts_a_long_fit():
    # the exact filter over thousands of candidate delays: minutes of work, each
    # candidate's state thousands of lags long
    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml")
    run = s.simulate()
    done = threading.Event()
    th = _when_started(_thread.interrupt_main, done)
    try:
        with pytest.raises(KeyboardInterrupt):
            s.fit(run["t"], run["y1"], delay="0.01:40:0.01", estimator="ekf")
    finally:
        done.set()
        th.join()
    assert tdfilter._tdfilter._running() == 0


def test_forecast_equals_the_cli_bit_for_bit(tmp_path):
    """`Scenario.forecast` on the real record with a fit's values, against `tdfilter
    forecast` with the same `--set` and `--delay`."""
    scenario = tdfilter.Scenario.load(EXAMPLES / "elnino.toml")
    record = EXAMPLES / "records" / "elnino-nino12.csv"
    t, y = scenario.read_record(record)
    values = {"a": 0.2282572472495341, "b": -0.3252095192860126}
    out = tmp_path / "forecast.csv"
    subprocess.run([cli(), "forecast", str(EXAMPLES / "elnino.toml"), "--observations", str(record),
                    "--horizon", "24", "--delay", "1",
                    "--set", ",".join(f"{k}={v!r}" for k, v in values.items()), "-o", str(out)],
                   check=True, capture_output=True)
    header, table = read_csv(out)
    f = scenario.forecast(t, y, 24.0, set=values, delay=1.0)
    assert list(f) == header
    for j, name in enumerate(header):
        assert same_bits(f[name], table[:, j]), name
    assert f["t"][0] == 732.0 and len(f["t"]) == 25
    with pytest.raises(tdfilter.ScenarioError, match="whole number of steps"):
        scenario.forecast(t, y, 2.5)


def test_a_known_input_goes_in_as_u_and_its_dead_time_is_fitted(tmp_path):
    """model.md §12 from Python: `simulate` writes the CLI's table with its `u1` column (bit
    for bit), `filter(t, y, u=)` gives simulate's estimates, `fit(..., u=, input_delay=)`
    the CLI's report; a model with an input refuses a record without one."""
    path = EXAMPLES / "dead-time.toml"
    out = tmp_path / "sim.csv"
    subprocess.run([cli(), "simulate", str(path), "--seed", "4", "-o", str(out)],
                   check=True, capture_output=True)
    header, table = read_csv(out)
    s = tdfilter.Scenario.load(path)
    run = s.simulate(seed=4)
    assert run.columns == header and "u1" in header
    assert same_bits(run.as_array(), table)
    t, y, u = run["t"], run["y1"], run["u1"]
    f = s.filter(t, y, u=u)
    n = len(t)
    assert same_bits(f["m_x1"][:n], run["m_x1"]) and same_bits(f["loglik"][:n], run["loglik"])
    with pytest.raises(tdfilter.ScenarioError, match="pass u="):
        s.filter(t, y)
    with pytest.raises(tdfilter.ScenarioError, match="cannot be missing"):
        s.filter(t, y, u=u[:-1])
    j = s.fit(t, y, u=u, input_delay="1.4:1.7:0.02", fit=["a", "g"]).to_dict()
    cli_json = subprocess.run([cli(), "fit", str(path), "--observations", str(out), "--input-delay",
                               "1.4:1.7:0.02", "--fit", "a,g", "--json"],
                              check=True, capture_output=True, text=True).stdout
    c = json.loads(cli_json)
    assert j["profiled"] == c["profiled"] == "input_delay"
    assert j["delay"]["ci95"] == c["delay"]["ci95"] and j["loglik"] == c["loglik"]
    lo, hi = j["delay"]["ci95"]
    assert lo <= 1.55 <= hi  # the dead time between samples (model.md §12)
    # the joint (h, τ) profile: the CLI's report
    with pytest.warns(tdfilter.IdentificationWarning, match="not identified"):  # a_delay = 0: h is not
        joint = s.fit(t, y, u=u, delay="0.1:0.3:0.1", input_delay="1.3:1.7:0.1")
    j = joint.to_dict()
    c = json.loads(subprocess.run([cli(), "fit", str(path), "--observations", str(out), "--delay", "0.1:0.3:0.1",
                                   "--input-delay", "1.3:1.7:0.1", "--json"],
                                  check=True, capture_output=True, text=True).stdout)
    assert j["profiled"] == c["profiled"] == "delay,input_delay"
    assert j["joint"] == c["joint"] and j["input_delay"]["ci95"] == c["input_delay"]["ci95"]


@pytest.mark.parametrize("scenario,estimator", [
    ("consistent-h1.toml", "gaussian-closure"),
    ("paper-fig1.toml", "paper"),
    ("delayed-feedback.toml", "gaussian-closure"),
    ("dead-time.toml", "gaussian-closure"),
    ("delayed-feedback.toml", "ekf"),
    ("dead-time.toml", "ekf"),
    ("two-parameters.toml", "erlang-chain"),
    ("consistent-h1.toml", "pf"),
])
def test_a_scenarios_reused_estimator_gives_a_fresh_ones_runs(scenario, estimator):
    # `filter` keeps the estimator it built and restarts it (a Theorem 1 filter), or a copy
    # of it made when it was new (the others), for the next call with the same spec and
    # grid: every call must equal the same call on a scenario never used before
    path = EXAMPLES / scenario
    s = tdfilter.Scenario.load(path)
    kw = lambda run: {"u": run["u1"]} if "u1" in run else {}
    records = [s.simulate(seed=seed, estimator=estimator) for seed in (1, 2)]
    ys = lambda r: np.column_stack([r[c] for c in r if c[0] == "y" and c[1:].isdigit()])
    calls = [(r["t"][:300], ys(r)[:300], kw(r), r) for r in records]
    calls += [(t[:120], y[:120], {k: v[:120] for k, v in extra.items()}, r) for t, y, extra, r in calls]
    for t, y, extra, _ in calls + calls[::-1]:
        extra = {k: v[: len(t)] for k, v in extra.items()}
        try:
            got = s.filter(t, y, estimator=estimator, **extra)
        except tdfilter.DivergenceError as e:
            got = e.run
        try:
            want = tdfilter.Scenario.load(path).filter(t, y, estimator=estimator, **extra)
        except tdfilter.DivergenceError as e:
            want = e.run
        assert got == want, f"{scenario} {estimator}: {len(t)} samples"


def test_concurrent_calls_on_one_scenario_equal_sequential_ones():
    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml")
    runs = [s.simulate(seed=seed, estimator="gaussian-closure") for seed in range(4)]
    records = [(r["t"][:200], r["y1"][:200]) for r in runs]
    want = [tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml").filter(t, y) for t, y in records]
    got = [[None] * 30 for _ in records]

    def work(i):
        for j in range(30):
            got[i][j] = s.filter(*records[(i + j) % 4])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for i in range(4):
        for j in range(30):
            assert got[i][j] == want[(i + j) % 4]
