"""A seeded adversarial pass over the record arguments of a model with an input (issue 40):
`t`, `y`, `u`, `time_unit` and `input_delay=` in every form a user might pass them —
lists, tuples, NumPy arrays of odd shapes and dtypes, pandas Series, DataFrames and
indexes, datetimes with and without zones, timedeltas — and broken on purpose (NaN and
infinity in `u`, wrong lengths, reversed, shuffled and repeated indexes, mixed zones).

The oracle: a form of a valid record gives the run of its plain float64 arrays bit for bit
(never another reading of it); a broken one raises a ValueError (a ScenarioError) whose
message names the argument. Anything else — another exception, a warning that is not
tdfilter's, another result — is a finding."""
import datetime as dt
import re

import numpy as np
import pytest

import tdfilter
from test_tdfilter import EXAMPLES

pd = pytest.importorskip("pandas")

ROWS = 120
START = pd.Timestamp("2023-11-05 01:30")  # a night the clocks went back in New York


@pytest.fixture(scope="module")
def plant():
    s = tdfilter.Scenario.load(EXAMPLES / "dead-time.toml")  # dt = 0.1, one input, one sample
    run = s.simulate(seed=4)
    return s, np.array(run["t"][:ROWS]), np.array(run["y1"][:ROWS]), np.array(run["u1"][:ROWS])


def names_argument(message, name):
    return re.search(rf"(^|[^A-Za-z_]){re.escape(name)}([^A-Za-z_]|$)", message) is not None


def time_forms(rng, t):
    """(a form of t, its time_unit): the same times (dt = 0.1 of the unit)."""
    k = np.rint(t / 0.1).astype(np.int64)
    unit, step = [("h", "6min"), ("s", "100ms"), ("min", "6s"), ("D", "144min"), (dt.timedelta(minutes=30), "3min")][
        int(rng.integers(0, 5))]
    stamps = START + pd.to_timedelta(k * pd.Timedelta(step).value, unit="ns")
    forms = [
        (t, None), (t.tolist(), None), (tuple(t.tolist()), None), (pd.Series(t), None), (pd.Index(t), None),
        (stamps, unit), (pd.Series(stamps), unit), (stamps.to_numpy(), unit), (list(stamps.to_pydatetime()), unit),
        (stamps.tz_localize("UTC").tz_convert("America/New_York"), unit),
        ([x.tz_localize("UTC").tz_convert(["Asia/Tokyo", "Europe/Paris", "UTC"][i % 3]) for i, x in enumerate(stamps)],
         unit),
        (stamps - stamps[0], unit), (list((stamps - stamps[0]).to_pytimedelta()), unit),
    ]
    return forms[int(rng.integers(0, len(forms)))]


def sample_forms(rng, v, name, index):
    """The same values in another form (a pandas one with `index`)."""
    forms = [
        v, v.tolist(), tuple(v.tolist()), v.reshape(-1, 1), np.asfortranarray(v.reshape(-1, 1)),
        pd.Series(v, index=index), pd.DataFrame({f"{name}1": v}, index=index), pd.Series(v, index=index, dtype="Float64"),
        v.reshape(-1, 1).tolist(),
    ]
    return forms[int(rng.integers(0, len(forms)))]


def broken(rng, t, y, u):
    """(t, y, u, keywords, the argument the refusal must name)."""
    n = len(t)
    i = int(rng.integers(1, n - 1))
    stamps = START + pd.to_timedelta(np.arange(n) * 6, unit="min")
    reversed_index = np.arange(n)[::-1]
    shuffled = rng.permutation(n)
    bad_u = u.copy()
    bad_u[i] = [np.nan, np.inf, -np.inf][int(rng.integers(0, 3))]
    cases = [
        (t, y, bad_u, {}, "u"),
        (t, y, bad_u.tolist(), {}, "u"),
        (t, y, pd.Series(bad_u), {}, "u"),
        (t, y, u[:-1], {}, "u"),
        (t, y, np.append(u, 1.0), {}, "u"),
        (t, y, np.column_stack([u, u]), {}, "u"),
        (t, y, u.reshape(1, -1), {}, "u"),
        (t, y, u.reshape(-1, 1, 1), {}, "u"),
        (t, y, "u1", {}, "u"),
        (t, y, [1.0, [2.0]], {}, "u"),
        (t, y, u + 1j, {}, "u"),
        (t, y, stamps.to_numpy(), {}, "u"),
        (t, y, None, {}, "u"),
        (t, y, pd.Series(u, index=reversed_index), {}, "u"),
        (t, y, pd.Series(u).sample(frac=1.0, random_state=int(rng.integers(0, 99))), {}, "u"),
        (t, pd.Series(y, index=reversed_index), u, {}, "y"),
        (t, pd.Series(y, index=np.r_[0, np.arange(n - 1)]), u, {}, "y"),
        (t, pd.DataFrame({"y1": y}, index=shuffled), u, {}, "y"),
        (t, y[:-1], u, {}, "y"),
        (t, np.column_stack([y, y]), u, {}, "y"),
        (t, stamps, u, {}, "y"),
        (t, pd.Series(stamps), u, {}, "y"),
        (t, pd.Series(y), pd.Series(u, index=np.arange(n) + 1), {}, "u"),
        (t[::-1], y, u, {}, "t"),
        (np.r_[t[:i], t[i - 1:-1]], y, u, {}, "t"),
        (t + np.r_[0, np.full(n - 1, 0.05)], y, u, {}, "t"),  # off the grid
        (pd.Series(t, index=reversed_index), y, u, {}, "t"),
        (pd.Series(t).sample(frac=1.0, random_state=3), pd.Series(y).sample(frac=1.0, random_state=3), u, {}, "t"),
        (stamps, y, u, {}, "time_unit"),
        (pd.Series(stamps), y, u, {}, "time_unit"),
        (list(stamps.to_pydatetime()), y, u, {}, "time_unit"),
        (stamps, y, u, {"time_unit": "m"}, "time_unit"),
        (stamps, y, u, {"time_unit": "hours"}, "time_unit"),
        (stamps, y, u, {"time_unit": 3600}, "time_unit"),
        (stamps, y, u, {"time_unit": dt.timedelta(0)}, "time_unit"),
        (stamps, y, u, {"time_unit": np.timedelta64(-1, "h")}, "time_unit"),
        (t, y, u, {"time_unit": "h"}, "time_unit"),
        (stamps[::-1], y, u, {"time_unit": "h"}, "t"),
        (stamps.insert(i, pd.NaT)[:-1], y, u, {"time_unit": "h"}, "t"),
        ([stamps[0].tz_localize("UTC")] + list(stamps[1:].to_pydatetime()), y, u, {"time_unit": "h"}, "t"),
        (list(stamps[:i].to_pydatetime()) + list(t[i:]), y, u, {"time_unit": "h"}, "t"),
        (np.arange(n).astype("datetime64[M]"), y, u, {"time_unit": "D"}, "t"),
        (stamps.tz_localize("UTC").tz_convert("America/New_York").tz_localize(None), y, u, {"time_unit": "h"}, "t"),
        (np.r_[np.nan, t[1:]], y, u, {}, "t"),
        ([None] + list(t[1:]), y, u, {}, "t"),
        ([str(x) for x in stamps], y, u, {"time_unit": "h"}, "t"),
        (pd.Series([str(x) for x in stamps]), y, u, {"time_unit": "h"}, "t"),
        (pd.period_range("2020-01", periods=n, freq="M"), y, u, {"time_unit": "D"}, "t"),
        (pd.period_range("2020-01", periods=n, freq="M"), y, u, {}, "t"),
        (stamps, y, u, {"time_unit": np.timedelta64(1)}, "time_unit"),
        (np.arange(0, n * 40000, 40000).astype("datetime64[D]"), y, u, {"time_unit": "ns"}, "t"),
        (np.array(["1700-01-01", "2200-01-01"] + ["2201-01-01"] * (n - 2), dtype="datetime64[ns]"), y, u,
         {"time_unit": "ns"}, "t"),
    ]
    return cases[int(rng.integers(0, len(cases)))]


def delay_forms(rng):
    """(an input_delay= value, its number of candidates or None where it is invalid)."""
    valid = [("1.5:1.6:0.1", 2), ([1.5, 1.6], 2), ((1.5,), 1), (np.array([1.55, 1.6]), 2),
             (pd.Series([1.5, 1.55]), 2), ("0:0.2:0.1", 3), ([0.0], 1)]
    bad = [[-0.1], [np.nan], [np.inf], "abc", np.zeros((2, 2)), [], [1.5, 1.5], "1.6:1.5:0.1", "1:2:0", [1e300],
           "nan:1:0.1", [1.5, "x"], {"a": 1}, 1 + 2j, "0:1e9:1e-3", True, np.array([True]), "None"]
    if rng.random() < 0.5:
        return valid[int(rng.integers(0, len(valid)))]
    return bad[int(rng.integers(0, len(bad)))], None


@pytest.mark.filterwarnings("ignore::tdfilter.TdfilterWarning")  # fit's own sentences, meant
@pytest.mark.filterwarnings("error")  # any other warning is a finding
def test_record_arguments_are_read_exactly_or_refused_naming_the_argument(plant):
    s, t, y, u = plant
    rng = np.random.default_rng(40)
    seen = {"same": 0, "refused": 0, "fits": 0}
    cache = {}

    def reference(y_values):
        key = y_values.tobytes()
        if key not in cache:
            cache[key] = s.filter(t, y_values, u=u, estimator="ekf").as_array()
        return cache[key]

    for trial in range(500):
        if rng.random() < 0.5:
            # a valid record in some form: the run of its plain arrays, bit for bit
            yv = y.copy()
            if rng.random() < 0.3:
                yv[rng.integers(0, len(yv), size=5)] = np.nan  # missing samples
            tf, unit = time_forms(rng, t)
            index = tf.index if isinstance(tf, pd.Series) else pd.RangeIndex(len(t))
            yf = sample_forms(rng, yv, "y", index)
            uf = sample_forms(rng, u, "u", index)
            keywords = {} if unit is None else {"time_unit": unit}
            got = s.filter(tf, yf, u=uf, estimator="ekf", **keywords).as_array()
            assert np.array_equal(got.view(np.uint64), reference(yv).view(np.uint64)), (trial, type(tf), unit,
                                                                                          type(yf), type(uf))
            seen["same"] += 1
        elif rng.random() < 0.75:
            tb, yb, ub, keywords, name = broken(rng, t, y, u)
            with pytest.raises(ValueError) as info:
                s.filter(tb, yb, u=ub, estimator="ekf", **keywords)
            message = str(info.value)
            assert names_argument(message, name), (trial, name, message)
            assert "--" not in message, message
            seen["refused"] += 1
        else:
            d, count = delay_forms(rng)
            if count is not None:
                f = s.fit(t, y, u=u, input_delay=d, estimator="ekf").to_dict()
                # one candidate is held fixed (no profile), more are profiled
                assert (f["delay"] is None) if count == 1 else len(f["delay"]["grid"]) == count, (d, f["delay"])
                seen["fits"] += 1
            else:
                with pytest.raises(ValueError) as info:
                    s.fit(t, y, u=u, input_delay=d, estimator="ekf")
                message = str(info.value)
                assert names_argument(message, "input_delay"), (d, message)
                assert "--" not in message, message
                seen["refused"] += 1
    assert min(seen.values()) > 10, seen
