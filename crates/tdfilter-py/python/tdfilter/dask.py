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
``profile`` fits many records, one task each; ``profile_grid`` splits one record's joint
profile of two delays into blocks of rows, one task each, and assembles them.
"""
from __future__ import annotations

from typing import Any, Optional, Sequence, Union

from ._tdfilter import Scenario, ScenarioError, Summary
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


def _fit(scenario: Scenario, t, y, delays, estimator, fit, u, input_delay, time_unit, options):
    return scenario.fit(t, y, delay=delays, estimator=estimator, fit=fit, u=u, input_delay=input_delay,
                        time_unit=time_unit, **options)


def _candidates(name: str, d):
    """A delay grid as it travels to a worker: a range's text, a list of candidates, or a
    mapping of delays' names to either (several delays, profiled jointly)."""
    if d is None or isinstance(d, str):
        return d
    if isinstance(d, dict):
        return {k: _candidates(f"{name}[{k!r}]", v) for k, v in d.items()}
    try:
        import numpy as np

        return np.asarray(d, dtype=np.float64).tolist()
    except (TypeError, ValueError) as e:
        raise ScenarioError(f"{name}: expected a range such as \"1.0:1.8:0.02\" or a list of candidates ({e})") from None


def profile(
    scenario: Scenario,
    records: Sequence[Any],
    delays: Union[str, Sequence[float], None] = None,
    estimator: Optional[str] = None,
    fit: Optional[Sequence[str]] = None,
    client=None,
    u: Any = None,
    input_delay: Union[str, Sequence[float], None] = None,
    time_unit: Any = None,
    **options: Optional[int],
) -> list[FitResult]:
    """``Scenario.fit`` of each record on a Dask cluster, one task per record.

    Parameters
    ----------
    scenario : Scenario
    records : sequence of (t, y) or (t, y, u)
        The records, each as ``Scenario.fit`` takes it; a third item is that record's
        known input (what ``Scenario.read_record`` returns for a model with one).
    delays : str, sequence of float or dict, optional
        The candidate state delays (``fit``'s ``delay=``): a range ``"lo:hi[:step]"`` or
        explicit candidates; or a mapping of delays' names to theirs (``{"h": "1:3",
        "h2": "4:24"}``: the joint profile of two delays, model.md §9); default the
        scenario's delay.
    estimator : str, optional
        The likelihood's estimator; default the scenario's.
    fit : sequence of str, optional
        Constants fitted with the delay (``Scenario.fittable()``).
    client : distributed.Client, optional
        Default ``distributed.get_client()``.
    u : array_like, optional
        The known input of every record that has none of its own (``fit``'s ``u=``, for a
        model with an input term, model.md §12): the same input for each, e.g. a designed
        experiment run again. A record with its own ``u`` and ``u=`` as well is refused.
    input_delay : str or sequence of float, optional
        Candidate dead times of the input (``fit``'s ``input_delay=``); with ``delays``
        too, the joint profile over both.
    time_unit : str or datetime.timedelta, optional
        The unit of datetime or timedelta times (``Scenario.filter``'s ``time_unit=``).
    **options : int
        The estimators' options (``particles=``, ``stages=``).

    Returns
    -------
    list of FitResult
        In record order, each with its warnings kept on ``.warnings`` (the workers'
        ``warnings.warn`` does not reach this process).

    Raises
    ------
    ScenarioError
        A record that is not ``(t, y)`` or ``(t, y, u)``, or has an input and ``u=`` both;
        what ``Scenario.fit`` refuses (raised from the record's task).

    Examples
    --------
    >>> s = tdfilter.Scenario.load("examples/delayed-feedback.toml")  # doctest: +SKIP
    >>> sims = [s.simulate(seed=k) for k in range(8)]  # doctest: +SKIP
    >>> fits = tdfilter.dask.profile(s, [(r["t"], r["y1"]) for r in sims], "1.0:1.8:0.02")  # doctest: +SKIP
    >>> plant = tdfilter.Scenario.load("examples/dead-time.toml")  # doctest: +SKIP
    >>> runs = [plant.simulate(seed=k) for k in range(4)]  # doctest: +SKIP
    >>> fits = tdfilter.dask.profile(plant, [(r["t"], r["y1"], r["u1"]) for r in runs],  # doctest: +SKIP
    ...                              input_delay="1.3:1.8:0.05", fit=["a", "g"])
    """
    prepared = []
    for i, r in enumerate(records):
        if not isinstance(r, (tuple, list)) or len(r) not in (2, 3):
            what = f"a {type(r).__name__} of {len(r)}" if isinstance(r, (tuple, list)) else f"a {type(r).__name__}"
            raise ScenarioError(f"records[{i}]: expected (t, y) or (t, y, u), got {what}")
        t, y = r[0], r[1]
        own = r[2] if len(r) == 3 else None
        if own is not None and u is not None:
            raise ScenarioError(f"records[{i}] has its own input (t, y, u) and u= is given too: pass one of them")
        prepared.append((t, y, own if own is not None else u))
    if isinstance(fit, str):
        raise ScenarioError(f"fit: expected a list of names such as [{fit!r}], not the string {fit!r}")
    delays = _candidates("delays", delays)
    input_delay = _candidates("input_delay", input_delay)
    client = _client(client)
    futures = [
        client.submit(_fit, scenario, t, y, delays, estimator, list(fit) if fit else None, ui, input_delay,
                      time_unit, options, pure=False)
        for (t, y, ui) in prepared
    ]
    return client.gather(futures)


def _joint_rows(scenario: Scenario, t, y, rows, delays, estimator, fit, u, input_delay, time_unit, options) -> str:
    return scenario._joint_rows(t, y, rows, delay=delays, fit=fit, estimator=estimator, u=u,
                                input_delay=input_delay, time_unit=time_unit, **options)


def profile_grid(
    scenario: Scenario,
    t: Any,
    y: Any,
    delay: Any = None,
    fit: Optional[Sequence[str]] = None,
    estimator: Optional[str] = None,
    client=None,
    u: Any = None,
    input_delay: Union[str, Sequence[float], None] = None,
    time_unit: Any = None,
    blocks: Optional[int] = None,
    **options: Optional[int],
) -> FitResult:
    """``Scenario.fit``'s joint profile of two delays of one record on a Dask cluster: the
    grid's rows (the second delay's candidates) in ``blocks`` of consecutive rows, one task
    each, assembled on the client into the ``FitResult`` ``Scenario.fit`` gives.

    Within a block each row's cells start from the row before's optima (model.md §9,
    "Several delays"); a block's first row starts afresh, so the grid agrees with the
    one-process fit's to the optimisers' tolerance (docs/scale-out.md gives a measured
    case). The blocks travel as text that keeps every number's bits; the grid's
    consistency pass and the test of a delayed term, if asked for, run on the client.

    Parameters
    ----------
    scenario : Scenario
    t, y : array_like
        The record, as ``Scenario.fit`` takes it.
    delay : dict or str or sequence of float
        ``fit``'s ``delay=``: a mapping of two delays' names to their candidates
        (``{"h": "1:21", "h2": "4:24"}``), or the state delay's candidates with
        ``input_delay`` for the joint profile over ``(h, τ)``.
    fit : sequence of str, optional
        Constants fitted at every pair (``Scenario.fittable()``).
    estimator : str, optional
        The likelihood's estimator; default the scenario's (``fit``'s choice).
    client : distributed.Client, optional
        Default ``distributed.get_client()``.
    u : array_like, optional
        The record's known input, for a model with an input term.
    input_delay : str or sequence of float, optional
        The input's candidate dead times (``fit``'s ``input_delay=``).
    time_unit : str or datetime.timedelta, optional
        The unit of datetime or timedelta times.
    blocks : int, optional
        How many tasks the rows are split into (at most one per row); default the
        cluster's worker threads. Fewer blocks start fewer rows afresh.
    **options : int
        The estimators' options.

    Returns
    -------
    FitResult
        The joint profile's result, as ``Scenario.fit`` returns it.

    Raises
    ------
    ScenarioError
        What ``Scenario.fit`` refuses; a fit that is not a joint profile of two delays.

    Examples
    --------
    >>> s = tdfilter.Scenario.load("examples/elnino-two-delays.toml")  # doctest: +SKIP
    >>> t, y = s.read_record("examples/records/elnino-nino12.csv")  # doctest: +SKIP
    >>> r = tdfilter.dask.profile_grid(s, t, y, delay={"h": "1:3", "h2": "2:24"},  # doctest: +SKIP
    ...                                fit=["a", "b", "c", "s", "sigma_v"])
    """
    if isinstance(fit, str):
        raise ScenarioError(f"fit: expected a list of names such as [{fit!r}], not the string {fit!r}")
    fit = list(fit) if fit else None
    delays = _candidates("delay", delay)
    input_delay = _candidates("input_delay", input_delay)
    client = _client(client)
    # the rows: the second delay's candidates, as the library sorts the two (model.md §9)
    rows = _row_count(scenario, t, y, delays, fit, estimator, u, input_delay, time_unit, options)
    if blocks is None:
        blocks = max(1, sum(client.nthreads().values()))
    if not isinstance(blocks, int) or isinstance(blocks, bool) or blocks < 1:
        raise ScenarioError(f"blocks: expected a positive whole number, got {blocks!r}")
    blocks = min(blocks, rows)
    edges = [rows * k // blocks for k in range(blocks + 1)]
    futures = [
        client.submit(_joint_rows, scenario, t, y, (a, b), delays, estimator, fit, u, input_delay, time_unit,
                      options, pure=False)
        for a, b in zip(edges, edges[1:])
    ]
    texts = client.gather(futures)
    return scenario._fit_from_rows(t, y, texts, delay=delays, fit=fit, estimator=estimator, u=u,
                                   input_delay=input_delay, time_unit=time_unit, **options)


def _row_count(scenario: Scenario, t, y, delays, fit, estimator, u, input_delay, time_unit, options) -> int:
    """The joint grid's rows, from the fit prepared on the client (which refuses what
    ``Scenario.fit`` refuses before any task runs)."""
    return scenario._joint_row_count(t, y, delay=delays, fit=fit, estimator=estimator, u=u,
                                     input_delay=input_delay, time_unit=time_unit, **options)
