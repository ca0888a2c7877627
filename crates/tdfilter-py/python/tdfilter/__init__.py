"""tdfilter: optimal filtering and delay identification for linear stochastic time-delay
systems (Basin, Shi and Calderon-Alvarez), on a Rust core.

>>> import numpy as np, tdfilter
>>> s = tdfilter.Scenario.load("examples/delayed-feedback.toml")
>>> run = s.simulate()
>>> fit = s.fit(run["t"], run["y1"], delay="1.0:1.8:0.02", estimator="ekf")
>>> fit.delay.ci95  # doctest: +SKIP
(1.23..., 1.56...)
>>> print(fit.summary())  # doctest: +SKIP

``fit`` returns a :class:`~tdfilter.results.FitResult` shaped like statsmodels' results
(``params``, ``bse``, ``conf_int()``, ``llf``, ``nobs``, ``aic``, ``bic``, ``summary()``;
``to_dict()`` is the command line's JSON); what the record does not identify is raised
through ``warnings.warn`` as a :class:`~tdfilter.results.TdfilterWarning` subclass.

Records are anything ``numpy.asarray`` reads as float64 (lists, integer arrays, pandas
Series); ``y`` may be 1-D when the observation has one component. A delay grid is explicit
candidates (``[1.2, 1.3, 1.4]``, an array) or a range as text (``"1.0:1.8:0.02"``). An
estimator that diverges raises ``DivergenceError`` with the rows up to it as ``.run``.

Long calls release the GIL and stop on Ctrl-C (KeyboardInterrupt); each process (a
``fork``-ed child included) has its own worker threads. ``tdfilter.dask``
(``pip install tdfilter[dask]``) spreads Monte Carlo runs and delay profiles over a cluster.
"""

from ._tdfilter import __version__
from ._tdfilter import DivergenceError, EstimatorError, Run, Scenario, ScenarioError, Summary, estimator_options, estimators
from .results import (ApproximationWarning, BoundaryWarning, DelayResult, FitNotice, FitResult, Forecast, GridWarning,
                      IdentificationWarning, MisspecificationWarning, TdfilterWarning)

__all__ = ["__version__", "Scenario", "Run", "Summary", "FitResult", "Forecast", "DelayResult", "ScenarioError", "EstimatorError",
           "DivergenceError", "TdfilterWarning", "IdentificationWarning", "BoundaryWarning", "GridWarning",
           "ApproximationWarning", "MisspecificationWarning", "FitNotice",
           "estimators", "estimator_options"]
