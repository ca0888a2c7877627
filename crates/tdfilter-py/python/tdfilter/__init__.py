"""tdfilter: optimal filtering and delay identification for linear stochastic time-delay
systems (Basin, Shi and Calderon-Alvarez), on a Rust core.

>>> import numpy as np, tdfilter
>>> s = tdfilter.Scenario.load("examples/delayed-feedback.toml")
>>> run = s.simulate()
>>> y = np.column_stack([run["y1"]])
>>> fit = s.fit(run["t"], y, delay=(1.0, 1.8, 0.02), estimator="ekf")
>>> fit["delay"]["ci95"]  # doctest: +SKIP
[1.23..., 1.56...]

Long calls release the GIL and stop on Ctrl-C (KeyboardInterrupt). ``tdfilter.dask``
(``pip install tdfilter[dask]``) spreads Monte Carlo runs and delay profiles over a cluster.
"""

from ._tdfilter import EstimatorError, Run, Scenario, ScenarioError, Summary, estimators

__all__ = ["Scenario", "Run", "Summary", "ScenarioError", "EstimatorError", "estimators"]
