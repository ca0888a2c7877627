"""Result objects shaped like statsmodels' ``MLEResults``: ``params``, ``bse``,
``conf_int()``, ``llf``, ``nobs``, ``aic``, ``bic``, ``summary()``.

``Scenario.fit`` returns a :class:`FitResult`; its ``to_dict()`` is the JSON object of
``tdfilter fit --json`` (the schema the command line writes, unchanged).

Types: pandas is optional, and the annotations are those of the package with pandas
installed (``pandas.Series``, ``pandas.DataFrame``; ``pandas-stubs`` gives mypy their
types). Without pandas the same members return the documented stand-ins — a
:class:`ParamSeries` for a Series (its index, values, ``[name]``), an ``ndarray`` for
``conf_int()``, a dict of two arrays for ``DelayResult.profile`` — which the annotations do
not describe: type-check with pandas installed.
"""
from __future__ import annotations

import copy
import json
import math
import warnings
from statistics import NormalDist
from typing import TYPE_CHECKING, Any, Dict, Iterator, List, Optional, Sequence, Tuple, cast

import numpy as np

if TYPE_CHECKING:  # the annotations' types (pandas-stubs)
    import pandas as pd

    from ._tdfilter import Run, Scenario

_pd: Any
try:  # pandas is optional: Series and DataFrames when it is installed
    import pandas as _pd  # type: ignore[import-untyped,no-redef,unused-ignore]
except ImportError:  # pragma: no cover - exercised where pandas is absent
    _pd = None

__all__ = [
    "FitResult",
    "Forecast",
    "DelayResult",
    "ParamSeries",
    "TdfilterWarning",
    "IdentificationWarning",
    "BoundaryWarning",
    "GridWarning",
    "ApproximationWarning",
    "MisspecificationWarning",
    "FitNotice",
]


class TdfilterWarning(UserWarning):
    """Base class of the warnings tdfilter raises (``warnings.simplefilter`` them as one)."""


class IdentificationWarning(TdfilterWarning):
    """The record does not identify a quantity: a flat profile, two quantities the data
    cannot separate (a delay and a delayed gain), a singular information matrix, a
    constant input whose dead time is then unknown."""


class BoundaryWarning(TdfilterWarning):
    """An interval open at the end of the candidate range, or an optimum on the edge of a
    constraint (the sentence names it)."""


class GridWarning(TdfilterWarning):
    """The candidate grid is too coarse to locate the profile's peak: profile a finer one."""


class ApproximationWarning(TdfilterWarning):
    """The likelihood the fit maximised is only approximate: a Theorem 1 filter's or the
    Erlang chain's where the ``ekf``'s is exact, parameters estimated online, a Monte Carlo
    estimate, moments no Gaussian law has."""


class MisspecificationWarning(TdfilterWarning):
    """The residual checks find structure the model misses (autocorrelated normalised
    innovations)."""


class FitNotice(TdfilterWarning):
    """How the fit went, not a doubt about its estimates (likelihood evaluations the
    optimiser stepped onto and the estimator refused): filter it out with
    ``warnings.simplefilter("ignore", tdfilter.FitNotice)``."""


#: The warning class of each kind of ``fit``'s warnings (the report's ``warning_kinds``).
_KINDS: Dict[str, type] = {
    "identification": IdentificationWarning,
    "boundary": BoundaryWarning,
    "grid": GridWarning,
    "approximation": ApproximationWarning,
    "misspecification": MisspecificationWarning,
    "notice": FitNotice,
}


def _category(message: str) -> type:
    """The warning class of one of ``fit``'s sentences, for a report without
    ``warning_kinds`` (one written before they were recorded)."""
    text = message.lower()
    if "not identified" in text or "confounded" in text or "singular" in text or "correlat" in text:
        return IdentificationWarning
    if "too coarse" in text or "finer grid" in text or "grid finer" in text or "resolved only" in text:
        return GridWarning
    if "open at" in text or "edge" in text or "boundary" in text or "bound " in text:
        return BoundaryWarning
    return TdfilterWarning


class ParamSeries:
    """A labelled 1-D array (what ``params`` is when pandas is not installed): the
    subset of ``pandas.Series`` that results use — ``index``, ``values``, ``[name]``,
    ``[i]``, ``items()``, ``to_dict()``, ``len()``, iteration over the values."""

    def __init__(self, values: Sequence[float], index: Sequence[str], name: Optional[str] = None):
        self.values = np.asarray(values, dtype=float)
        self.index = list(index)
        self.name = name

    def __getitem__(self, key: Any) -> float:
        if isinstance(key, str):
            return float(self.values[self.index.index(key)])
        return float(self.values[key])

    def __len__(self) -> int:
        return len(self.index)

    def __iter__(self) -> Iterator[float]:
        return iter(float(v) for v in self.values)

    def items(self) -> List[Tuple[str, float]]:
        return [(k, float(v)) for k, v in zip(self.index, self.values)]

    def to_dict(self) -> Dict[str, float]:
        return dict(self.items())

    def __repr__(self) -> str:
        width = max((len(k) for k in self.index), default=0)
        lines = [f"{k:<{width}}  {v: .6g}" for k, v in self.items()]
        if self.name:
            lines.append(f"name: {self.name}")
        return "\n".join(lines)


def _series(values: Sequence[float], index: Sequence[str], name: str) -> Any:
    if _pd is not None:
        return _pd.Series(np.asarray(values, dtype=float), index=list(index), name=name)
    return ParamSeries(values, index, name)


def _nan(v: Optional[float]) -> float:
    return float("nan") if v is None else float(v)


class DelayResult:
    """A profiled delay (the state's ``h`` or the input's dead time ``τ``): its estimate,
    its 95 % likelihood-ratio interval and the profile it comes from.

    Attributes
    ----------
    name : str
        ``"delay"`` or ``"input_delay"``.
    estimate : float
        The best candidate, refined by a parabola where the grid resolves the peak.
    ci95 : tuple of (float or None, float or None)
        The 95 % likelihood-ratio interval ``{h : 2 (llf - l(h)) <= 3.84}``; ``None`` at an
        end where it reaches the end of the candidate range.
    grid, loglik : numpy.ndarray
        The candidates and the profile log-likelihood (the constants maximised out) at each.
    flat : bool
        Whether the whole range lies within the threshold: the delay is not identified.
    coarse : bool
        Whether the grid is too coarse to locate the peak.
    """

    def __init__(self, name: str, d: Dict[str, Any]):
        self.name = name
        self.estimate = float(d["estimate"])
        lo, hi = d["ci95"]
        self.ci95: Tuple[Optional[float], Optional[float]] = (lo, hi)
        self.grid = np.asarray(d.get("grid", []), dtype=float)
        self.loglik = np.asarray([_nan(v) for v in d.get("loglik", [])], dtype=float)
        self.flat = bool(d.get("flat", False))
        self.coarse = bool(d.get("coarse", False))

    @property
    def profile(self) -> pd.DataFrame:
        """The profile log-likelihood over the candidates.

        Returns
        -------
        pandas.DataFrame or dict
            Columns ``delay`` and ``loglik`` (a ``pandas.DataFrame`` when pandas is
            installed, else a dict of two arrays).

        Examples
        --------
        >>> s = Scenario.load("examples/delayed-feedback.toml")
        >>> sim = s.simulate(seed=1)
        >>> fit = s.fit(sim["t"], sim["y1"], delay="1.0:1.8:0.02")
        >>> list(fit.delay.profile.columns)
        ['delay', 'loglik']
        """
        if _pd is not None:
            return cast("pd.DataFrame", _pd.DataFrame({"delay": self.grid, "loglik": self.loglik}))
        return cast("pd.DataFrame", {"delay": self.grid, "loglik": self.loglik})  # the stand-in

    def __repr__(self) -> str:
        lo, hi = (("open" if v is None else f"{v:.6g}") for v in self.ci95)
        return f"DelayResult({self.name}={self.estimate:.6g}, 95% LR interval [{lo}, {hi}], {len(self.grid)} candidates)"


class FitResult:
    """What ``Scenario.fit`` finds: the fitted constants and profiled delays with their
    uncertainty, shaped like statsmodels' ``MLEResults``.

    Attributes
    ----------
    params : pandas.Series or ParamSeries
        The estimates: each constant fitted (``fit=``), each parameter estimated online
        by the filter, and the profiled delay(s) (``delay``, ``input_delay``).
    bse : pandas.Series or ParamSeries
        Standard errors from the observed information — where a delay is profiled, the
        half-width over 1.96 of the constant's profile-likelihood interval over the delay
        (model.md §9) — NaN for a delay, whose interval is the likelihood ratio's, and for
        a constant on a boundary or flat.
    llf : float
        The log-likelihood of the record at the estimates: the samples' Gaussian
        predictive density (docs/model.md §9), ``fit --json``'s ``loglik`` — the one
        convention of this name in the package.
    nobs : int
        The samples that count (observed, after the burn-in).
    df_model : int
        The quantities counted by the criteria (constants and profiled delays).
    aic, bic : float
        ``2 k - 2 llf`` and ``k ln(nobs) - 2 llf``.
    delay, input_delay : DelayResult or None
        The profiled state delay ``h`` and the input's dead time.
    delays : dict of str to DelayResult
        Every profiled delay by name (``delay``, ``input_delay``, ``delay2``, ...: a
        further state delay of the scenario's ``[[model.delayed]]``).
    warnings : list of str
        ``fit``'s sentences about what the record does not identify; each was also raised
        through ``warnings.warn`` as a :class:`TdfilterWarning` subclass.
    estimator : str
        The estimator the likelihood is computed with.

    Notes
    -----
    ``model.b`` and ``observation.b`` are noise *factors* (the matrices multiplying the
    Wiener increments; docs/model.md §1): fitting a name that stands in them estimates that
    factor, not a variance.
    """

    def __init__(self, report: Dict[str, Any], *, warn: bool = True):
        self._report = report
        self.estimator: str = report.get("estimator", "")
        self.llf = float(report["loglik"]) if not isinstance(report.get("loglik"), list) else float("nan")
        self.nobs = int(report["nobs"])
        self.df_model = int(report["fitted"])
        self.aic = float(report["aic"])
        self.bic = float(report["bic"])
        self.warnings: List[str] = list(report.get("warnings", []))
        # the profiled delays by column (`profiled`: "delay", "input_delay", "delay2",
        # "delay,delay2", ...): the first's estimate is the JSON's `delay`, a joint
        # profile's second's is under its own column
        profiled = [c for c in str(report.get("profiled") or "delay").split(",") if c]
        #: Each profiled delay by name (``delay``, ``input_delay``, ``delay2``, ...).
        self.delays: Dict[str, DelayResult] = {}
        for i, column in enumerate(profiled):
            d = report.get("delay" if i == 0 else column)
            if d:
                self.delays[column] = DelayResult(column, d)
        self.delay = self.delays.get("delay")
        self.input_delay = self.delays.get("input_delay")
        names, est, se, lo, hi, scale, method = [], [], [], [], [], [], []
        for name, p in report.get("parameters", {}).items():
            names.append(name)
            est.append(float(p["estimate"]))
            se.append(_nan(p.get("se")))
            ci = p.get("ci95") or [None, None]
            lo.append(_nan(ci[0]))
            hi.append(_nan(ci[1]))
            scale.append(p.get("scale", "linear"))
            method.append(p.get("method", "mle"))
        for d in self.delays.values():
            if d is not None:
                names.append(d.name)
                est.append(d.estimate)
                se.append(float("nan"))
                lo.append(_nan(d.ci95[0]))
                hi.append(_nan(d.ci95[1]))
                scale.append("profile")
                method.append("profile")
        self._names, self._scale, self._method = names, scale, method
        self._ci95 = np.column_stack([lo, hi]) if names else np.zeros((0, 2))
        self._est, self._se = np.asarray(est, dtype=float), np.asarray(se, dtype=float)
        self.params: pd.Series[float] = _series(est, names, "params")
        self.bse: pd.Series[float] = _series(se, names, "bse")
        kinds = report.get("warning_kinds") or []
        #: The class of each warning of :attr:`warnings`, in order.
        self.warning_categories: List[type] = [
            _KINDS.get(kinds[i], TdfilterWarning) if i < len(kinds) else _category(w)
            for i, w in enumerate(self.warnings)
        ]
        self._model: Any = None
        self._record: Optional[Tuple[Any, Any, Any, Any]] = None
        self._innovations: Any = None  # model.residuals of the record, once asked for
        if warn:
            for w, category in zip(self.warnings, self.warning_categories):
                warnings.warn(w, category, stacklevel=2)

    # -- statsmodels' API --------------------------------------------------------------

    @property
    def constants(self) -> Dict[str, float]:
        """The constants fitted by maximum likelihood, by name: what ``Scenario.forecast``
        and ``Scenario.residuals`` take as ``set=``."""
        return {n: float(v) for n, v, m in zip(self._names, self._est, self._method) if m == "mle"}

    @property
    def fitted_names(self) -> List[str]:
        """The names of ``params``, in order."""
        return list(self._names)

    def conf_int(self, alpha: float = 0.05) -> pd.DataFrame:
        """Confidence intervals at level ``1 - alpha``: rows ``params``' names, columns
        ``0`` (lower) and ``1`` (upper), a ``pandas.DataFrame`` when pandas is installed,
        else an ``(k, 2)`` array.

        A constant's is the Wald interval on its own scale (a scale or an intensity is
        fitted on the logarithm: ``exp(ln v ± z se_ln)``, always positive); where a delay
        is profiled, the profile-likelihood envelope over the delay (model.md §9), which
        may be asymmetric: each side is scaled by ``z / z_0.975`` at another ``alpha`` (an
        approximation of the envelope at that level, exact where the likelihood is
        Gaussian); a parameter
        estimated online, the filter's ``mean ± z sd``. A delay's is the profile
        likelihood-ratio interval at that level, from its profile
        (``delay.profile``, :meth:`conf_int_delay`); NaN where an end is open.

        Parameters
        ----------
        alpha : float, default 0.05
            One minus the level, in (0, 1).

        Returns
        -------
        pandas.DataFrame or numpy.ndarray

        Examples
        --------
        >>> s = Scenario.load("examples/delayed-feedback.toml")
        >>> sim = s.simulate(seed=1)
        >>> fit = s.fit(sim["t"], sim["y1"], delay="1.0:1.8:0.02", fit=["theta"])
        >>> ci = fit.conf_int()
        >>> bool(ci.loc["theta", 0] < fit.params["theta"] < ci.loc["theta", 1])
        True
        """
        if not 0.0 < alpha < 1.0:
            raise ValueError(f"alpha = {alpha}: expected 0 < alpha < 1")
        z95 = NormalDist().inv_cdf(0.975)
        z = NormalDist().inv_cdf(1.0 - alpha / 2.0)
        out = np.full((len(self._names), 2), np.nan)
        for i, name in enumerate(self._names):
            lo, hi = self._ci95[i]
            est = float(self._est[i])
            if self._scale[i] == "profile":
                out[i] = (lo, hi) if math.isclose(alpha, 0.05) else self.conf_int_delay(name, alpha)
            elif math.isclose(alpha, 0.05):
                out[i] = (lo, hi)
            elif self._scale[i] == "log" and est > 0 and lo > 0:
                # each side scaled on the log scale (the interval may be asymmetric there:
                # a constant's with a profiled delay, model.md §9)
                out[i] = (est * (lo / est) ** (z / z95), est * (hi / est) ** (z / z95))
            else:
                out[i] = (est - (est - lo) / z95 * z, est + (hi - est) / z95 * z)
        if _pd is not None:
            return cast("pd.DataFrame", _pd.DataFrame(out, index=self._names, columns=[0, 1]))
        return cast("pd.DataFrame", out)  # the stand-in without pandas

    @property
    def tvalues(self) -> pd.Series[float]:
        """The z statistics ``params / bse`` (NaN where there is no standard error).

        Returns
        -------
        pandas.Series or ParamSeries
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            return cast("pd.Series[float]", _series(self._est / self._se, self._names, "tvalues"))

    @property
    def pvalues(self) -> pd.Series[float]:
        """Two-sided p-values of the z statistics ``tvalues`` (the Wald test of 0).

        Returns
        -------
        pandas.Series or ParamSeries
            NaN where there is no standard error (a delay, a constant on a boundary).
        """
        n = NormalDist()
        with np.errstate(divide="ignore", invalid="ignore"):
            z = self._est / self._se
        return cast("pd.Series[float]",
                    _series([2.0 * (1.0 - n.cdf(abs(t))) if math.isfinite(t) else float("nan") for t in z],
                            self._names, "pvalues"))

    def summary(self) -> "FitSummary":
        """A table like statsmodels' ``summary()``.

        Returns
        -------
        FitSummary
            Printable (``print(fit.summary())``, ``as_text()``): the estimator, the
            record's figures (``nobs``, ``llf``, ``aic``, ``bic``), each estimate with its
            standard error, z, p-value and 95 % interval, then the warnings.

        Examples
        --------
        >>> s = Scenario.load("examples/delayed-feedback.toml")
        >>> sim = s.simulate(seed=1)
        >>> fit = s.fit(sim["t"], sim["y1"], delay="1.0:1.8:0.02")
        >>> print(fit.summary())  # doctest: +SKIP
        """
        return FitSummary(self)

    # -- the command line's schema ------------------------------------------------------

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object of ``tdfilter fit --json``.

        Returns
        -------
        dict
            A copy: changing it does not change the result.

        Examples
        --------
        >>> s = Scenario.load("examples/delayed-feedback.toml")
        >>> sim = s.simulate(seed=1)
        >>> d = s.fit(sim["t"], sim["y1"], delay="1.0:1.8:0.02").to_dict()
        >>> "delay" in d and "loglik" in d
        True
        """
        return copy.deepcopy(self._report)

    def to_json(self, **kwargs: Any) -> str:
        """``to_dict()`` as JSON text.

        Parameters
        ----------
        **kwargs
            Passed to ``json.dumps`` (``indent=2``, say).

        Returns
        -------
        str

        Examples
        --------
        >>> s = Scenario.load("examples/delayed-feedback.toml")
        >>> sim = s.simulate(seed=1)
        >>> text = s.fit(sim["t"], sim["y1"], delay="1.0:1.8:0.02").to_json(indent=2)
        >>> text.startswith("{")
        True
        """
        return json.dumps(self._report, **kwargs)

    def __repr__(self) -> str:
        est = ", ".join(f"{k}={v:.4g}" for k, v in zip(self._names, self._est))
        return f"<FitResult {self.estimator}: {est}; llf={self.llf:.6g}, nobs={self.nobs}>"

    # -- the fitted model carried forward (model.md §9, "The fitted model") ---------------

    def _carry(self, model: Any, record: Tuple[Any, Any, Any, Any]) -> None:
        """Keep the fitted model and the record it was fitted to (``Scenario.fit`` calls
        it): what ``model``, ``forecast``, ``resid`` and the rest run on."""
        self._model = model
        self._record = record
        self._innovations = None

    @property
    def model(self) -> "Scenario":
        """The fitted model: the scenario at every value the fit found (the delays at the
        best candidates, each constant, the estimator), with the fit's uncertainty in its
        ``[fit]`` table — the file ``tdfilter fit --save`` writes (model.md §9, "The
        fitted model"). ``filter``, ``forecast``, ``simulate`` and ``fit`` run on it as on
        any scenario; its log-likelihood on the record is ``llf``.

        Returns
        -------
        Scenario

        Examples
        --------
        >>> s = Scenario.load("examples/dead-time.toml")
        >>> sim = s.simulate(seed=2)
        >>> fit = s.fit(sim["t"], sim["y1"], u=sim["u1"], input_delay="1.4:1.7:0.05", fit=["a", "g"])
        >>> again = fit.model.fit(sim["t"], sim["y1"], u=sim["u1"])
        >>> bool(abs(again.llf - fit.llf) < 1e-6)
        True
        """
        model = self._model
        if model is None:
            raise ValueError("this result carries no fitted model (it was made from a report: FitResult(dict)); "
                             "Scenario.fit's results do")
        return cast("Scenario", model)

    def _carried(self) -> Tuple[Any, Any, Any, Any]:
        record = self._record
        if record is None:
            raise ValueError("this result carries no record (it was made from a report: FitResult(dict)); "
                             "Scenario.fit's results do")
        return record

    def _times(self) -> Tuple[Any, np.ndarray, Any]:
        """The record's index as given, its times in the model's unit, and the unit of
        datetime times (None for numbers)."""
        from . import _records
        t, _, _, time_unit = self._carried()
        if _pd is not None and isinstance(t, _pd.Index):
            index: Any = t
        elif _pd is not None and isinstance(t, _pd.Series):
            index = _pd.Index(t.to_numpy())
        else:
            index = np.asarray(t)
        floats = np.asarray(_records.times(t, time_unit, self.model.dt), dtype=float)
        return index, floats, (_records._unit(time_unit) if time_unit is not None else None)

    def _one_step(self) -> Any:
        if self._innovations is None:
            t, y, u, time_unit = self._carried()
            self._innovations = self.model.residuals(t, y, u=u, time_unit=time_unit)
        return self._innovations

    def _record_rows(self) -> Tuple[Any, np.ndarray, np.ndarray]:
        """The record's rows the likelihood counts (after the burn-in): their index
        labels, their grid rows in ``residuals``' tables, and the samples."""
        _, y, _, _ = self._carried()
        from . import _records
        index, floats, _ = self._times()
        r = self._one_step()
        m = self.model.obs_dim
        samples = np.asarray(_records.values(y, "y", "y", m), dtype=float).reshape(len(floats), m)
        k = np.rint((floats - floats[0]) / self.model.dt).astype(np.int64) - int(r["burn_in"])
        keep = k >= 0
        labels = index[keep] if _pd is not None and isinstance(index, _pd.Index) else np.asarray(index)[keep]
        return labels, k[keep], samples[keep]

    def _one_step_fitted(self) -> Tuple[Any, np.ndarray, np.ndarray]:
        """The counted rows' index labels, their samples and the fitted model's one-step
        predictions of them (``residuals``' ``fitted``)."""
        labels, rows, samples = self._record_rows()
        fitted = np.asarray(self._one_step()["fitted"], dtype=float)[rows]
        return labels, samples, fitted

    @property
    def fittedvalues(self) -> "pd.Series[float] | pd.DataFrame":
        """The one-step predictions of the record's samples under the fitted model,
        ``E[y_k | y_0 .. y_{k-1}]`` (the ``ekf``'s, or the fit's estimator's), indexed like
        the record from the end of the burn-in.

        Returns
        -------
        pandas.Series or pandas.DataFrame, or dict of numpy.ndarray
            A Series ``y1`` for one observed component, a DataFrame ``y1 .. yM`` for more
            (a dict without pandas).

        Examples
        --------
        >>> s = Scenario.load("examples/dead-time.toml")
        >>> sim = s.simulate(seed=2)
        >>> fit = s.fit(sim["t"], sim["y1"], u=sim["u1"], fit=["a"])
        >>> len(fit.fittedvalues) == len(sim["t"])
        True
        """
        labels, _, fitted = self._one_step_fitted()
        return _per_component(fitted, labels)

    @property
    def resid(self) -> "pd.Series[float] | pd.DataFrame":
        """The one-step residuals ``y_k − E[y_k | y_0 .. y_{k-1}]`` of the record under the
        fitted model (NaN where a sample is missing), indexed like the record from the end
        of the burn-in; ``model.residuals`` gives them normalised, with their checks.

        Returns
        -------
        pandas.Series or pandas.DataFrame, or dict of numpy.ndarray

        Examples
        --------
        >>> s = Scenario.load("examples/dead-time.toml")
        >>> sim = s.simulate(seed=2)
        >>> fit = s.fit(sim["t"], sim["y1"], u=sim["u1"], fit=["a"])
        >>> bool(abs(float(fit.resid.mean())) < 0.05)
        True
        """
        labels, samples, fitted = self._one_step_fitted()
        return _per_component(samples - fitted, labels)

    def cov_params(self) -> "pd.DataFrame":
        """The covariance of the estimates: ``bse_i bse_j corr_ij`` over ``params`` (the
        correlations of the report; where a delay is profiled, those of the constants
        with it profiled, model.md §9), the delta method's on each constant's own scale.
        NaN in a row without a standard error (a delay, whose uncertainty is its
        likelihood-ratio interval; a constant on an edge).

        Returns
        -------
        pandas.DataFrame or numpy.ndarray
            Rows and columns ``params``' names.

        Examples
        --------
        >>> s = Scenario.load("examples/dead-time.toml")
        >>> sim = s.simulate(seed=2)
        >>> fit = s.fit(sim["t"], sim["y1"], u=sim["u1"], fit=["a", "g"])
        >>> cov = fit.cov_params()
        >>> bool(abs(cov.loc["a", "a"] - fit.bse["a"] ** 2) < 1e-12)
        True
        """
        names = self._names
        k = len(names)
        corr = np.full((k, k), np.nan)
        np.fill_diagonal(corr, 1.0)
        c = self._report.get("correlation") or {}
        given = list(c.get("names") or [])
        matrix = c.get("matrix") or []
        for i, a in enumerate(given):
            for j, b in enumerate(given):
                if a in names and b in names and matrix[i][j] is not None:
                    corr[names.index(a), names.index(b)] = float(matrix[i][j])
        cov = corr * np.outer(self._se, self._se)
        if _pd is not None:
            return cast("pd.DataFrame", _pd.DataFrame(cov, index=names, columns=names))
        return cast("pd.DataFrame", cov)  # the stand-in without pandas

    def get_forecast(self, steps: int = 1, u: Any = None) -> "Forecast":
        """The forecast of the next ``steps`` samples past the record under the fitted
        model (statsmodels' ``get_forecast``): means, standard errors and bands.

        Parameters
        ----------
        steps : int, default 1
            Samples ahead: the first at the time after the record's last, one ``dt`` apart.
        u : array_like, optional
            A model with a known input: its planned values over those ``steps`` samples
            (shape ``(steps,)`` or ``(steps, L)``, e.g. a set-point schedule); without it,
            or past its last row, the record's last input is held, with a warning.

        Returns
        -------
        Forecast
            ``predicted_mean``, ``se_mean``, ``conf_int(alpha)``, ``summary_frame(alpha)``,
            indexed from the time after the record's last (datetimes where the record's
            times were).

        Examples
        --------
        >>> s = Scenario.load("examples/dead-time.toml")
        >>> sim = s.simulate(seed=2)
        >>> fit = s.fit(sim["t"], sim["y1"], u=sim["u1"], fit=["a"])
        >>> frame = fit.get_forecast(5, u=[1.0] * 5).summary_frame()
        >>> list(frame.columns)
        ['mean', 'mean_se', 'mean_ci_lower', 'mean_ci_upper']
        """
        if isinstance(steps, bool) or int(steps) != steps or steps < 1:
            raise ValueError(f"steps = {steps!r}: expected a whole number of samples >= 1")
        steps = int(steps)
        t, y, u0, time_unit = self._carried()
        model = self.model
        full = u0
        if u is not None:
            if u0 is None:
                raise ValueError("u: the fitted model has no known input (bu, bu_delay or du, model.md §12)")
            given = np.asarray(u0, dtype=float)
            ahead = np.asarray(u, dtype=float)
            width = given.shape[1] if given.ndim == 2 else 1
            if ahead.ndim > 2 or ahead.size % width or ahead.size // width > steps:
                raise ValueError(f"u: expected at most {steps} rows of {width} planned inputs, got shape {ahead.shape}")
            full = np.concatenate([given.reshape(-1, width), ahead.reshape(-1, width)])
            if given.ndim == 1:
                full = full.ravel()
        f = model.forecast(t, y, horizon=steps * model.dt, u=full, time_unit=time_unit)
        index, floats, unit = self._times()
        last = np.asarray(index)[-1]
        if unit is not None:
            # one dt in nanoseconds: a timedelta64 in the unit itself would truncate dt
            step = float(unit / np.timedelta64(1, "ns")) * model.dt
            offsets = [np.timedelta64(int(round((j + 1) * step)), "ns") for j in range(steps)]
            labels: Any = np.asarray([np.datetime64(last) + a if np.asarray(index).dtype.kind == "M"
                                      else np.timedelta64(last) + a for a in offsets])
            if _pd is not None:
                labels = _pd.Index(labels)
        else:
            labels = floats[-1] + model.dt * np.arange(1, steps + 1)
        m = model.obs_dim
        mean = {f"y{i + 1}": np.asarray(f[f"m_y{i + 1}"][:steps]) for i in range(m)}
        var = {f"y{i + 1}": np.asarray(f[f"var_y{i + 1}"][:steps]) for i in range(m)}
        return Forecast(mean, var, labels)

    def forecast(self, steps: int = 1, u: Any = None) -> "pd.Series[float] | pd.DataFrame":
        """The predicted means of the next ``steps`` samples under the fitted model
        (statsmodels' ``forecast``): ``get_forecast(steps, u).predicted_mean``.

        Parameters
        ----------
        steps : int, default 1
        u : array_like, optional
            The planned input over the horizon (see ``get_forecast``).

        Returns
        -------
        pandas.Series or pandas.DataFrame, or dict of numpy.ndarray

        Examples
        --------
        >>> s = Scenario.load("examples/dead-time.toml")
        >>> sim = s.simulate(seed=2)
        >>> fit = s.fit(sim["t"], sim["y1"], u=sim["u1"], fit=["a"])
        >>> len(fit.forecast(3, u=[0.0, 0.0, 0.0]))
        3
        """
        return cast("pd.Series[float] | pd.DataFrame", self.get_forecast(steps, u).predicted_mean)

    def simulate(self, seed: Optional[int] = None, **options: Optional[int]) -> "Run":
        """A record simulated from the fitted model (``model.simulate``): its ``[truth]``
        at the fitted values, over the scenario's horizon.

        Parameters
        ----------
        seed : int, optional
            Default the scenario's.
        **options : int
            As ``Scenario.simulate``.

        Returns
        -------
        Run

        Examples
        --------
        >>> s = Scenario.load("examples/dead-time.toml")
        >>> sim = s.simulate(seed=2)
        >>> fit = s.fit(sim["t"], sim["y1"], u=sim["u1"], fit=["a"])
        >>> len(fit.simulate(seed=3)["t"]) == len(sim["t"])
        True
        """
        return self.model.simulate(seed=seed, **options)  # type: ignore[arg-type]

    def conf_int_delay(self, name: str, alpha: float) -> Tuple[float, float]:
        """The likelihood-ratio interval of the profiled delay ``name`` at level
        ``1 - alpha``, from its profile (``{h : 2 (llf - l(h)) <= χ²₁(1 - alpha)}``);
        NaN at an end open at the candidate range.

        Parameters
        ----------
        name : str
            ``"delay"``, ``"input_delay"`` or ``"delay2"``, ... (a key of :attr:`delays`).
        alpha : float

        Returns
        -------
        tuple of float

        Examples
        --------
        >>> s = Scenario.load("examples/delayed-feedback.toml")
        >>> sim = s.simulate(seed=1)
        >>> fit = s.fit(sim["t"], sim["y1"], delay="1.0:1.8:0.02")
        >>> lo, hi = fit.conf_int_delay("delay", 0.5)
        >>> bool(lo < fit.params["delay"] < hi)
        True
        """
        from ._tdfilter import _lr_interval
        d = self.delays.get(name)
        if d is None:
            raise ValueError(f"{name!r}: not a profiled delay of this fit ({', '.join(self.delays) or 'none'})")
        lo, hi = _lr_interval([float(v) for v in d.grid], [float(v) for v in d.loglik], 1.0 - alpha,
                              name == "input_delay")
        return (_nan(lo), _nan(hi))


def _per_sample(columns: Dict[str, np.ndarray], index: Any) -> Any:
    """Columns ``y1 ..`` over ``index``: a Series for one, a DataFrame for more (a dict of
    arrays without pandas) — the shape of a fit's residuals, fitted values and forecasts."""
    if _pd is None:
        return dict(columns)
    if len(columns) == 1:
        (name, values), = columns.items()
        return _pd.Series(values, index=index, name=name)
    return _pd.DataFrame(columns, index=index)


def _per_component(values: np.ndarray, index: Any) -> "pd.Series[float] | pd.DataFrame":
    """The columns of a ``(rows, M)`` array as ``y1 ..`` over ``index`` (``_per_sample``)."""
    return cast("pd.Series[float] | pd.DataFrame",
                _per_sample({f"y{i + 1}": values[:, i] for i in range(values.shape[1])}, index))


class Forecast:
    """What :meth:`FitResult.get_forecast` gives, shaped like statsmodels'
    ``PredictionResults``: the predicted means of the samples and their standard errors
    (the observation noise of one sample included), indexed from the time after the
    record's last.

    Attributes
    ----------
    predicted_mean : pandas.Series or pandas.DataFrame, or dict of numpy.ndarray
    se_mean : pandas.Series or pandas.DataFrame, or dict of numpy.ndarray
    var_pred_mean : pandas.Series or pandas.DataFrame, or dict of numpy.ndarray
    """

    def __init__(self, mean: Dict[str, np.ndarray], var: Dict[str, np.ndarray], index: Any):
        self._mean, self._var, self.index = mean, var, index
        se = {k: np.sqrt(np.maximum(v, 0.0)) for k, v in var.items()}
        self._se = se
        self.predicted_mean = _per_sample(mean, index)
        self.var_pred_mean = _per_sample(var, index)
        self.se_mean = _per_sample(se, index)

    def conf_int(self, alpha: float = 0.05) -> "pd.DataFrame":
        """The ``1 - alpha`` bands ``mean ± z se`` of each sample.

        Parameters
        ----------
        alpha : float, default 0.05

        Returns
        -------
        pandas.DataFrame or dict of numpy.ndarray
            Columns ``lower y1``, ``upper y1``, … (statsmodels' names).

        Examples
        --------
        >>> s = Scenario.load("examples/dead-time.toml")
        >>> sim = s.simulate(seed=2)
        >>> fit = s.fit(sim["t"], sim["y1"], u=sim["u1"], fit=["a"])
        >>> list(fit.get_forecast(2).conf_int().columns)
        ['lower y1', 'upper y1']
        """
        if not 0.0 < alpha < 1.0:
            raise ValueError(f"alpha = {alpha}: expected 0 < alpha < 1")
        z = NormalDist().inv_cdf(1.0 - alpha / 2.0)
        out: Dict[str, np.ndarray] = {}
        for k in self._mean:
            out[f"lower {k}"] = self._mean[k] - z * self._se[k]
            out[f"upper {k}"] = self._mean[k] + z * self._se[k]
        if _pd is None:
            return cast("pd.DataFrame", out)  # the stand-in without pandas
        return cast("pd.DataFrame", _pd.DataFrame(out, index=self.index))

    def summary_frame(self, alpha: float = 0.05, endog: int = 0) -> "pd.DataFrame":
        """One sample's forecast as statsmodels' ``summary_frame``: ``mean``, ``mean_se``,
        ``mean_ci_lower``, ``mean_ci_upper``.

        Parameters
        ----------
        alpha : float, default 0.05
        endog : int, default 0
            Which observed component (``y1`` is 0).

        Returns
        -------
        pandas.DataFrame or dict of numpy.ndarray

        Examples
        --------
        >>> s = Scenario.load("examples/dead-time.toml")
        >>> sim = s.simulate(seed=2)
        >>> fit = s.fit(sim["t"], sim["y1"], u=sim["u1"], fit=["a"])
        >>> f = fit.get_forecast(3).summary_frame(alpha=0.1)
        >>> bool((f["mean_ci_lower"] < f["mean"]).all())
        True
        """
        if not 0.0 < alpha < 1.0:
            raise ValueError(f"alpha = {alpha}: expected 0 < alpha < 1")
        key = f"y{endog + 1}"
        if key not in self._mean:
            raise ValueError(f"endog = {endog}: the model observes {len(self._mean)} components")
        z = NormalDist().inv_cdf(1.0 - alpha / 2.0)
        mean, se = self._mean[key], self._se[key]
        out = {"mean": mean, "mean_se": se, "mean_ci_lower": mean - z * se, "mean_ci_upper": mean + z * se}
        if _pd is None:
            return cast("pd.DataFrame", out)  # the stand-in without pandas
        return cast("pd.DataFrame", _pd.DataFrame(out, index=self.index))

    def __repr__(self) -> str:
        return f"<Forecast of {len(next(iter(self._mean.values())))} samples of {', '.join(self._mean)}>"


class FitSummary:
    """The text of :meth:`FitResult.summary` (``str()`` or ``as_text()``)."""

    def __init__(self, result: FitResult):
        self._r = result

    def as_text(self) -> str:
        r = self._r
        width = 78
        rule, thin = "=" * width, "-" * width
        left = [("Estimator:", r.estimator), ("Profiled:", ", ".join(r.delays) or "none"),
                ("No. observations:", str(r.nobs)), ("Fitted quantities:", str(r.df_model))]
        right = [("Log-likelihood:", f"{r.llf:.3f}"), ("AIC:", f"{r.aic:.3f}"), ("BIC:", f"{r.bic:.3f}"),
                 ("Start:", str(r._report.get("start", "")))]
        lines = ["tdfilter fit results".center(width), rule]
        for (a, b), (c, d) in zip(left, right):
            lines.append(f"{a:<20}{b:>18} {c:<20}{d:>18}")
        lines.append(rule)
        name_w = max([10] + [len(n) for n in r.fitted_names])
        lines.append(f"{'':<{name_w}} {'coef':>10} {'std err':>10} {'z':>8} {'P>|z|':>8} {'[0.025':>10} {'0.975]':>10}")
        lines.append(thin)
        ci = np.asarray(r.conf_int())
        with np.errstate(divide="ignore", invalid="ignore"):
            z = r._est / r._se
        p = np.asarray(r.pvalues.values if hasattr(r.pvalues, "values") else list(r.pvalues), dtype=float)

        def fmt(v: float, w: int, digits: int) -> str:
            return f"{v:>{w}.{digits}f}" if math.isfinite(v) else f"{'nan':>{w}}"

        for i, name in enumerate(r.fitted_names):
            lines.append(f"{name:<{name_w}} {fmt(r._est[i], 10, 4)} {fmt(r._se[i], 10, 3)} {fmt(z[i], 8, 3)}"
                         f" {fmt(p[i], 8, 3)} {fmt(ci[i][0], 10, 3)} {fmt(ci[i][1], 10, 3)}")
        lines.append(rule)
        if any(m == "profile" for m in r._method):
            lines.append("A delay's interval is the profile likelihood ratio's (95 %); its std err is not defined.")
        if r._record is not None:
            # the residual checks of the fitted model, as statsmodels prints its diagnostics
            checks = r._one_step()
            for k, check in enumerate(checks["components"]):
                lines.append(f"y{k + 1}: Ljung-Box (L{checks['lags']}) (Q): {check['ljung_box']:.2f}   Prob(Q): "
                             f"{check['p_value']:.3f}   innovations' mean {check['mean']:.3f}, variance "
                             f"{check['variance']:.3f} (0 and 1 for a right model)")
            lines.append(rule)
        if r.warnings:
            lines.append("Warnings:")
            lines.extend(f"[{k}] {w}" for k, w in enumerate(r.warnings, 1))
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.as_text()

    __repr__ = __str__


def _summary_frame(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> pd.DataFrame:
    """``Summary.to_pandas()``: the rows of ``tdfilter compare -o`` in long form, one row per
    estimator, component, quantity and time (``rmse_t=1.5`` is quantity ``rmse`` at time
    1.5; ``rmse_horizon`` is quantity ``rmse_horizon``, time NaN)."""
    if _pd is None:
        raise ImportError("Summary.to_pandas needs pandas (pip install pandas)")
    records = []
    for row in rows:
        estimator, component = row[0], row[1]
        for name, value in zip(columns[2:], row[2:]):
            quantity, time = name, float("nan")
            if "_t=" in name:
                quantity, _, at = name.partition("_t=")
                time = float(at)
            records.append((estimator, component, quantity, time, float(value)))
    return cast("pd.DataFrame",
                _pd.DataFrame.from_records(records, columns=["estimator", "component", "quantity", "time", "value"]))
