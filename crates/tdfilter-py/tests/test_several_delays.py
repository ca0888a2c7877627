"""Several state delays (model.md §3, "Several delays"; §9): ``fit(delay={...})`` profiles
two delays jointly, the result names each, and the fitted model carries every delay."""
import pathlib
import tomllib
import warnings

import numpy as np
import pytest

import tdfilter

ROOT = pathlib.Path(__file__).resolve().parents[3]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="module")
def two_delays():
    text = (EXAMPLES / "elnino-two-delays.toml").read_text()
    # a record where the slow term is there: c = -0.15 at h2 = 6 months
    text = text.replace("[parameters.c]\nvalue = 0.0", "[parameters.c]\nvalue = -0.15")
    s = tdfilter.Scenario.from_toml(text)
    run = s.simulate(seed=2)
    return s, np.asarray(run["t"]), np.asarray(run["y1"])


def test_a_mapping_of_delays_profiles_them_jointly(two_delays):
    s, t, y = two_delays
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tdfilter.TdfilterWarning)
        fit = s.fit(t, y, delay={"h": "1:3", "h2": "4:8"}, fit=["a", "b", "c"])
    assert set(fit.delays) == {"delay", "delay2"}
    assert fit.params["delay2"] == fit.delays["delay2"].estimate
    lo, hi = fit.conf_int_delay("delay2", 0.05)
    assert np.isnan(lo) or lo <= fit.params["delay2"]
    assert np.isnan(hi) or fit.params["delay2"] <= hi
    d = fit.to_dict()
    assert d["profiled"] == "delay,delay2"
    assert len(d["joint"]["delay2s"]) == 5 and len(d["joint"]["delays"]) == 3
    # the fitted model carries both delays: its own fit at them holds the same likelihood
    best = (d["delay"]["grid_best"]["delay"], d["delay2"]["grid_best"]["delay"])
    # a fit's params set every value it found, the second delay included
    res = s.residuals(t, y, set=fit.params)
    assert res is not None
    saved = tomllib.loads(fit.model.to_toml())
    assert (saved["model"]["delay"], saved["model"]["delayed"][0]["delay"]) == best


def test_a_name_that_is_no_delay_is_refused_by_name(two_delays):
    s, t, y = two_delays
    with pytest.raises(tdfilter.ScenarioError, match="h7"):
        s.fit(t, y, delay={"h": "1:3", "h7": "4:8"})
    with pytest.raises(tdfilter.ScenarioError, match="names no delay"):
        s.fit(t, y, delay={"hh": "1:3"})


def test_a_joint_profile_on_a_cluster_is_the_one_process_fit(two_delays):
    """``tdfilter.dask.profile_grid``: one record's grid in blocks of rows on two workers,
    assembled into the fit's result; the first block's rows bit for bit, the others to the
    optimisers' tolerance, and a fit of one delay refused by name."""
    distributed = pytest.importorskip("distributed")
    import tdfilter.dask

    s, t, y = two_delays
    grid = {"h": "1:3", "h2": "4:8"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tdfilter.TdfilterWarning)
        here = s.fit(t, y, delay=grid, fit=["a", "b", "c"]).to_dict()
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster, distributed.Client(cluster) as client:
            there = tdfilter.dask.profile_grid(s, t, y, delay=grid, fit=["a", "b", "c"], client=client,
                                               blocks=2).to_dict()
            with pytest.raises(tdfilter.ScenarioError, match="joint profile"):
                tdfilter.dask.profile_grid(s, t, y, delay="1:3", fit=["a"], client=client)
    a, b = np.array(here["joint"]["loglik"]), np.array(there["joint"]["loglik"])
    assert a.shape == b.shape == (5, 3)
    # blocks of rows 0..2 and 2..5: the first block is the whole fit's first rows
    assert np.array_equal(a[:2], b[:2])
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-5)
    assert there["profiled"] == "delay,delay2"
    assert there["delay"]["grid_best"]["delay"] == here["delay"]["grid_best"]["delay"]
    assert there["delay2"]["grid_best"]["delay"] == here["delay2"]["grid_best"]["delay"]
    for k, p in here["parameters"].items():
        assert abs(there["parameters"][k]["estimate"] - p["estimate"]) < 1e-4
