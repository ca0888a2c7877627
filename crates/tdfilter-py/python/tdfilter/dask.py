"""Monte Carlo runs and delay profiles on a Dask cluster (``pip install tdfilter[dask]``).

The same code runs on a laptop's ``LocalCluster`` and on Slurm or PBS through
dask-jobqueue (docs/scale-out.md)::

    from distributed import Client, LocalCluster
    import tdfilter, tdfilter.dask
    client = Client(LocalCluster(n_workers=2))
    s = tdfilter.Scenario.load("examples/consistent-h1.toml")
    summary = tdfilter.dask.compare(s, 10_000, ["gaussian-closure", "ekf"], client=client)

``compare`` maps run ranges to tasks and merges their summaries: the result equals
``Scenario.compare`` on one process bit for bit (wall times excepted), whatever the chunks.
"""
from __future__ import annotations

from typing import Any, Optional, Sequence, Union

from ._tdfilter import Scenario, Summary
from .results import FitResult


def _client(client):
    if client is not None:
        return client
    from distributed import get_client

    return get_client()


def _compare_range(scenario: Scenario, first: int, count: int, estimators, seed, options) -> Summary:
    return scenario.compare(count, estimators=estimators, first_run=first, seed=seed, **options)


def compare(
    scenario: Scenario,
    runs: int,
    estimators: Optional[Sequence[str]] = None,
    client=None,
    chunk: Optional[int] = None,
    first_run: int = 0,
    seed: Optional[int] = None,
    **options: Optional[int],
) -> Summary:
    """``Scenario.compare`` over ``runs`` runs in tasks on a Dask cluster, merged exactly.

    Parameters
    ----------
    scenario : Scenario
    runs : int
        How many runs.
    estimators : sequence of str, optional
        As ``Scenario.compare``'s; default its default.
    client : distributed.Client, optional
        Default ``distributed.get_client()``.
    chunk : int, optional
        Runs per task; default about four tasks per worker.
    first_run : int, optional
        The first run's index (default 0).
    seed : int, optional
        The base seed; default the scenario's.
    **options : int
        The estimators' options (``particles=``, ``stages=``).

    Returns
    -------
    Summary
        Equal bit for bit to ``scenario.compare(runs, ...)`` on one process (wall times
        excepted), whatever the chunks.

    Examples
    --------
    >>> from distributed import Client, LocalCluster  # doctest: +SKIP
    >>> client = Client(LocalCluster(n_workers=2))  # doctest: +SKIP
    >>> s = tdfilter.Scenario.load("examples/consistent-h1.toml")  # doctest: +SKIP
    >>> tdfilter.dask.compare(s, 1000, ["ekf"], client=client).runs  # doctest: +SKIP
    """
    client = _client(client)
    if chunk is None:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        chunk = max(1, -(-runs // (4 * workers)))
    est = list(estimators) if estimators is not None else None
    futures = [
        client.submit(_compare_range, scenario, a, min(chunk, first_run + runs - a), est, seed, options,
                      pure=False)
        for a in range(first_run, first_run + runs, chunk)
    ]
    return Summary.merge(client.gather(futures))


def _fit(scenario: Scenario, t, y, delays, estimator, fit):
    return scenario.fit(t, y, delay=delays, estimator=estimator, fit=fit)


def profile(
    scenario: Scenario,
    records: Sequence[Any],
    delays: Union[str, Sequence[float]],
    estimator: Optional[str] = None,
    fit: Optional[Sequence[str]] = None,
    client=None,
) -> list[FitResult]:
    """``Scenario.fit`` of each record on a Dask cluster, one task per record.

    Parameters
    ----------
    scenario : Scenario
    records : sequence of (t, y)
        The records, each as ``Scenario.fit`` takes it.
    delays : str or sequence of float
        The candidate delays: a range ``"lo:hi[:step]"`` or explicit candidates.
    estimator : str, optional
        The likelihood's estimator; default the scenario's.
    fit : sequence of str, optional
        Constants fitted with the delay (``Scenario.fittable()``).
    client : distributed.Client, optional
        Default ``distributed.get_client()``.

    Returns
    -------
    list of FitResult
        In record order, each with its warnings kept on ``.warnings`` (the workers'
        ``warnings.warn`` does not reach this process).

    Examples
    --------
    >>> s = tdfilter.Scenario.load("examples/delayed-feedback.toml")  # doctest: +SKIP
    >>> sims = [s.simulate(seed=k) for k in range(8)]  # doctest: +SKIP
    >>> fits = tdfilter.dask.profile(s, [(r["t"], r["y1"]) for r in sims], "1.0:1.8:0.02")  # doctest: +SKIP
    """
    client = _client(client)
    futures = [
        client.submit(_fit, scenario, t, y, delays if isinstance(delays, str) else list(delays), estimator, list(fit) if fit else None, pure=False)
        for (t, y) in records
    ]
    return client.gather(futures)
