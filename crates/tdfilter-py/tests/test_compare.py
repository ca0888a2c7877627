"""Scenario.compare against `tdfilter compare`, exact merges, pickling, and the Dask
scale-out on a LocalCluster of two workers."""
import csv
import pathlib
import pickle
import subprocess

import numpy as np
import pytest

import tdfilter
from test_tdfilter import EXAMPLES, cli

TIMING = "seconds_per_run"


def numbers(summary):
    """The rows without the wall-time column (the only one that may differ)."""
    j = summary.columns.index(TIMING)
    return [[v for i, v in enumerate(r) if i != j] for r in summary.rows]


def bits(rows):
    return [[np.float64(v).view(np.uint64) if isinstance(v, float) else v for v in r] for r in rows]


def test_compare_equals_the_cli_summary(tmp_path):
    s = tdfilter.Scenario.load(EXAMPLES / "consistent-h1.toml")
    out = tmp_path / "summary.csv"
    subprocess.run([cli(), "compare", str(EXAMPLES / "consistent-h1.toml"), "--runs", "6", "--filters",
                    "gaussian-closure,ekf", "-o", str(out)], check=True, capture_output=True)
    with open(out, newline="") as f:
        table = list(csv.reader(f))
    summary = s.compare(6, estimators=["gaussian-closure", "ekf"])
    assert summary.columns == table[0]
    j = table[0].index(TIMING)
    assert len(summary.rows) == len(table) - 1
    for mine, theirs in zip(summary.rows, table[1:]):
        assert mine[:2] == theirs[:2]
        for i, (a, b) in enumerate(zip(mine[2:], theirs[2:]), start=2):
            if i != j:
                assert np.float64(a).view(np.uint64) == np.float64(float(b)).view(np.uint64), (mine[:2], table[0][i])
    # the same writer: the file is the CLI's, character for character, but the timing
    summary.to_csv(tmp_path / "py.csv")
    with open(tmp_path / "py.csv", newline="") as f:
        written = list(csv.reader(f))
    assert [r[:j] + r[j + 1:] for r in written] == [r[:j] + r[j + 1:] for r in table]


@pytest.mark.parametrize("split", [[3, 3], [1, 5], [2, 1, 3], [5, 1]])
def test_merged_summaries_are_the_summary_of_the_union_bit_for_bit(split):
    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml")
    whole = s.compare(6, estimators=["gaussian-closure", "pf"], particles=200)
    parts, first = [], 0
    for count in split:
        parts.append(s.compare(count, estimators=["gaussian-closure", "pf"], particles=200, first_run=first))
        first += count
    merged = tdfilter.Summary.merge(list(reversed(parts)))
    assert merged.runs == [(a, a + c) for a, c in zip(np.cumsum([0] + split[:-1]), split)]
    assert bits(numbers(merged)) == bits(numbers(whole))


def test_merge_refuses_overlaps_and_other_studies():
    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml")
    a = s.compare(2, estimators=["gaussian-closure"])
    with pytest.raises(tdfilter.ScenarioError, match="overlap"):
        tdfilter.Summary.merge([a, s.compare(2, estimators=["gaussian-closure"], first_run=1)])
    with pytest.raises(tdfilter.ScenarioError, match="different studies"):
        tdfilter.Summary.merge([a, s.compare(2, estimators=["ekf"], first_run=2)])


def test_scenarios_and_summaries_pickle(tmp_path):
    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml").with_delay(1.0).with_seed(9)
    back = pickle.loads(pickle.dumps(s))
    assert (back.delay, back.seed) == (1.0, 9)
    a = s.compare(3, estimators=["gaussian-closure"])
    b = pickle.loads(pickle.dumps(a))
    assert bits(numbers(a)) == bits(numbers(b)) and b.runs == a.runs
    a.to_csv(tmp_path / "a.csv")
    assert (tmp_path / "a.csv").read_text().splitlines()[0] == ",".join(a.columns)


def test_dask_compare_and_profile_on_a_local_cluster():
    distributed = pytest.importorskip("distributed")
    import tdfilter.dask

    s = tdfilter.Scenario.load(EXAMPLES / "delayed-feedback.toml")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        summary = tdfilter.dask.compare(s, 8, ["gaussian-closure", "erlang-chain"], client=client, chunk=3)
        assert summary.runs == [(0, 3), (3, 6), (6, 8)]
        one = s.compare(8, estimators=["gaussian-closure", "erlang-chain"])
        assert bits(numbers(summary)) == bits(numbers(one))
        runs = [s.simulate(seed=k) for k in range(3)]
        records = [(r["t"], np.column_stack([r["y1"]])) for r in runs]
        fits = tdfilter.dask.profile(s, records, "1.0:1.8:0.1", estimator="gaussian-closure", client=client)
        fits = [f.to_dict() for f in fits]
        assert [f["delay"]["grid"] for f in fits] == [fits[0]["delay"]["grid"]] * 3
        for (t, y), f in zip(records, fits):
            assert f["delay"] == s.fit(t, y, delay="1.0:1.8:0.1", estimator="gaussian-closure").to_dict()["delay"]
