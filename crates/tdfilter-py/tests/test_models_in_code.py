"""A model built in code (issue 44): no field the model does not use (``delay`` and
``a_delay`` without delayed feedback, ``a0``, ``run.horizon`` where the record gives the
length), and ``from_dict``'s errors naming the key path, not a line of generated TOML."""
import numpy as np
import pytest

import tdfilter

PLANT = {
    "model": {"a": [["a"]], "b": [[0.5]]},
    "observation": {"a": [[1.0]], "noise_std": [0.1], "samples": "point"},
    "parameters": {"a": {"value": -1.0}},
    "filter": {"m0": [0.0], "p0": np.eye(1), "variant": "ekf"},
    "run": {"dt": 0.1},
}


def with_run(**run):
    d = {k: dict(v) for k, v in PLANT.items()}
    d["run"].update(run)
    return d


def test_a_model_without_unused_fields_filters_and_fits_as_the_explicit_one():
    minimal = tdfilter.Scenario.from_dict(PLANT)
    assert minimal.steps is None
    explicit = dict(with_run(horizon=50.0, seed=3))
    # the delay a model without delayed feedback carries: one step of the record's grid
    assert minimal.delay == minimal.dt
    explicit["model"] = {**PLANT["model"], "delay": 0.1, "a0": [0.0], "a_delay": [[0.0]]}
    explicit["observation"] = {**PLANT["observation"], "a0": [0.0]}
    explicit["truth"] = {"x0": [0.0], "history": [0.0]}
    full = tdfilter.Scenario.from_dict(explicit)
    sim = full.simulate()
    a, b = minimal.filter(sim["t"], sim["y1"]), full.filter(sim["t"], sim["y1"])
    assert np.array_equal(a.as_array(), b.as_array())
    fa = minimal.fit(sim["t"], sim["y1"], fit=["a"])
    fb = full.fit(sim["t"], sim["y1"], fit=["a"])
    assert fa.params["a"] == fb.params["a"]
    assert abs(fa.params["a"] + 1.0) < 0.5


def test_a_simulation_without_a_horizon_names_run_horizon():
    s = tdfilter.Scenario.from_dict({**PLANT, "truth": {"x0": [0.0], "history": [0.0]}})
    with pytest.raises(tdfilter.ScenarioError, match=r"run\.horizon: missing field `horizon`"):
        s.simulate()


def test_a_delay_without_its_delay_names_model_delay():
    d = {**PLANT, "model": {**PLANT["model"], "a_delay": [[0.2]]}}
    with pytest.raises(tdfilter.ScenarioError, match=r"model\.delay: missing field `delay`: model\.a_delay is given"):
        tdfilter.Scenario.from_dict(d)


@pytest.mark.parametrize("change,message", [
    (lambda d: d["run"].update(horizn=1.0), r"^run\.horizn: unknown field `horizn`, expected one of"),
    (lambda d: d["model"].update(a=[[-1.0, [2.0]]]), r"^model\.a\[0\]\[1\]: invalid type"),
    (lambda d: d["filter"].update(m0="zero"), r"^filter\.m0: invalid type"),
    (lambda d: d["run"].pop("dt"), r"^run: missing field `dt`"),
    (lambda d: d.pop("observation"), r"^the scenario: missing field `observation`"),
    (lambda d: d["parameters"]["a"].update(valu=1.0), r"^parameters\.a\.valu: unknown field `valu`"),
])
def test_from_dict_errors_name_the_key_path_not_a_toml_line(change, message):
    d = {k: dict(v) for k, v in PLANT.items()}
    d["parameters"] = {"a": {"value": -1.0}}
    change(d)
    with pytest.raises(tdfilter.ScenarioError, match=message) as e:
        tdfilter.Scenario.from_dict(d)
    assert "line" not in str(e.value) and "TOML" not in str(e.value), str(e.value)


def test_a_bare_string_for_fit_is_a_type_error():
    s = tdfilter.Scenario.from_dict(PLANT)
    t = np.arange(50) * 0.1
    with pytest.raises(TypeError, match=r"fit: expected a list of names such as \['a'\], not the string 'a'"):
        s.fit(t, np.zeros(50), fit="a")
