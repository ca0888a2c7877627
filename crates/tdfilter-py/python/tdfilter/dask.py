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
    """``Scenario.compare`` over ``runs`` runs, in tasks of ``chunk`` runs on ``client``'s
    workers (default: about four tasks per worker), merged exactly. ``options`` are the
    estimators' (``particles=``, ``stages=``: ``tdfilter.estimator_options()``)."""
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
    """``Scenario.fit`` of each record ``(t, y)`` over the delay grid ``delays`` (explicit
    candidates, or a range as text ``"lo:hi[:step]"``), one task per record on ``client``'s
    workers; the results (``FitResult``, each with its warnings kept on ``.warnings``: the
    workers' ``warnings.warn`` does not reach this process) in record order."""
    client = _client(client)
    futures = [
        client.submit(_fit, scenario, t, y, delays if isinstance(delays, str) else list(delays), estimator, list(fit) if fit else None, pure=False)
        for (t, y) in records
    ]
    return client.gather(futures)
