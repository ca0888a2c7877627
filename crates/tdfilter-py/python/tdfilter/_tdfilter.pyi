from datetime import timedelta
from collections.abc import Callable, Iterator, Mapping, Sequence
from os import PathLike
from typing import Any, Optional, TypedDict, Union

import numpy as np
import numpy.typing as npt
import pandas as pd

from .results import FitResult

# ``time_unit=``: "ns", "us", "ms", "s", "min", "h", "D", "W" or a duration
TimeUnit = Union[str, timedelta, np.timedelta64, None]

# ``fit=``: a list (or tuple) of names. Not ``Sequence[str]``: a ``str`` is one, and
# ``fit="a"`` is a ``TypeError`` at run time (``fit=["a"]`` is meant).
Names = Union[list[str], tuple[str, ...]]

# ``set=``: values by name, a fit's ``params`` (a Series) included
Values = Union[Mapping[str, float], "pd.Series[float]"]

__version__: str

class ScenarioError(ValueError): ...
class EstimatorError(RuntimeError): ...

class DivergenceError(EstimatorError):
    """The estimator diverged: ``run`` holds the rows up to it, ``step`` and ``time`` where."""
    run: "Run"
    step: int
    time: float

class ResidualCheck(TypedDict):
    """One component's checks of its normalised innovations (``None`` where NaN)."""
    n: int
    mean: Optional[float]
    variance: Optional[float]
    ljung_box: Optional[float]
    p_value: Optional[float]

class Residuals(TypedDict):
    """What ``Scenario.residuals`` returns."""
    e: npt.NDArray[np.float64]
    fitted: npt.NDArray[np.float64]
    delay: float
    lags: int
    burn_in: int
    components: list[ResidualCheck]

def estimators() -> list[str]: ...
def estimator_options() -> dict[str, tuple[str, int, tuple[int, int], str]]: ...
def _running() -> int: ...
def _lr_interval(grid: list[float], loglik: list[float], level: float,
                 dead_time: bool) -> tuple[float | None, float | None]: ...

class Run:
    """The rows of one run: the CLI's CSV columns as read-only float64 arrays."""
    @property
    def columns(self) -> list[str]: ...
    @property
    def loglik(self) -> float:
        """The final ``loglik``: the log-likelihood ratio against no signal (model.md §9),
        not ``FitResult.llf`` (the absolute predictive log-density)."""
    @property
    def failure(self) -> Optional[str]: ...
    def __len__(self) -> int: ...
    def __getitem__(self, name: str) -> npt.NDArray[np.float64]: ...
    def __contains__(self, name: object) -> bool: ...
    def __iter__(self) -> Iterator[str]: ...
    def __array__(self, dtype: Any = None, copy: Optional[bool] = None) -> npt.NDArray[Any]: ...
    def __eq__(self, other: object) -> bool: ...
    def keys(self) -> list[str]: ...
    def as_array(self) -> npt.NDArray[np.float64]: ...
    def to_pandas(self) -> pd.DataFrame: ...

class Summary:
    """A Monte Carlo summary (the rows of `tdfilter compare -o SUMMARY.csv`)."""
    @property
    def columns(self) -> list[str]: ...
    @property
    def rows(self) -> list[list[Any]]: ...
    @property
    def runs(self) -> list[tuple[int, int]]: ...
    def to_csv(self, path: Union[str, "PathLike[str]"]) -> None: ...
    def to_pandas(self) -> pd.DataFrame: ...
    @staticmethod
    def merge(summaries: Sequence["Summary"]) -> "Summary": ...

class Scenario:
    """A scenario (the CLI's TOML format), validated."""
    @staticmethod
    def from_toml(text: str) -> "Scenario": ...
    @staticmethod
    def from_dict(scenario: Mapping[str, Any]) -> "Scenario": ...
    @staticmethod
    def load(path: Union[str, "PathLike[str]"]) -> "Scenario": ...
    def read_record(self, path: Union[str, "PathLike[str]"]) -> tuple[npt.NDArray[np.float64], ...]:
        """``(t, y)``, or ``(t, y, u)`` for a model with a known input (model.md §12)."""
    @property
    def names(self) -> list[str]: ...
    @property
    def dim(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def delay(self) -> float: ...
    @property
    def seed(self) -> int: ...
    @property
    def steps(self) -> Optional[int]: ...
    def to_toml(self) -> str: ...
    def fittable(self) -> dict[str, str]: ...
    def __eq__(self, other: object) -> bool: ...
    def with_delay(self, h: float) -> "Scenario": ...
    def with_seed(self, s: int) -> "Scenario": ...
    def simulate(
        self,
        seed: Optional[int] = None,
        estimator: Optional[str] = None,
        **options: Optional[int],
    ) -> Run: ...
    def filter(
        self,
        t: npt.ArrayLike,
        y: npt.ArrayLike,
        estimator: Optional[str] = None,
        seed: Optional[int] = None,
        u: Optional[npt.ArrayLike] = None,
        time_unit: TimeUnit = None,
        **options: Optional[int],
    ) -> Run: ...
    def compare(
        self,
        runs: int,
        estimators: Optional[Names] = None,
        first_run: Optional[int] = None,
        seed: Optional[int] = None,
        **options: Optional[int],
    ) -> Summary: ...
    def fit(
        self,
        t: npt.ArrayLike,
        y: npt.ArrayLike,
        delay: Union[str, npt.ArrayLike, Mapping[str, Union[str, npt.ArrayLike]], None] = None,
        fit: Optional[Names] = None,
        estimator: Optional[str] = None,
        u: Optional[npt.ArrayLike] = None,
        input_delay: Union[str, npt.ArrayLike, None] = None,
        time_unit: TimeUnit = None,
        progress: Optional[Callable[[int, int], object]] = None,
        **options: Optional[int],
    ) -> FitResult: ...
    def _joint_rows(
        self,
        t: npt.ArrayLike,
        y: npt.ArrayLike,
        rows: tuple[int, int],
        delay: Union[str, npt.ArrayLike, Mapping[str, Union[str, npt.ArrayLike]], None] = None,
        fit: Optional[Names] = None,
        estimator: Optional[str] = None,
        u: Optional[npt.ArrayLike] = None,
        input_delay: Union[str, npt.ArrayLike, None] = None,
        time_unit: TimeUnit = None,
        **options: Optional[int],
    ) -> str: ...
    def _joint_row_count(
        self,
        t: npt.ArrayLike,
        y: npt.ArrayLike,
        delay: Union[str, npt.ArrayLike, Mapping[str, Union[str, npt.ArrayLike]], None] = None,
        fit: Optional[Names] = None,
        estimator: Optional[str] = None,
        u: Optional[npt.ArrayLike] = None,
        input_delay: Union[str, npt.ArrayLike, None] = None,
        time_unit: TimeUnit = None,
        **options: Optional[int],
    ) -> int: ...
    def _fit_from_rows(
        self,
        t: npt.ArrayLike,
        y: npt.ArrayLike,
        blocks: Sequence[str],
        delay: Union[str, npt.ArrayLike, Mapping[str, Union[str, npt.ArrayLike]], None] = None,
        fit: Optional[Names] = None,
        estimator: Optional[str] = None,
        u: Optional[npt.ArrayLike] = None,
        input_delay: Union[str, npt.ArrayLike, None] = None,
        time_unit: TimeUnit = None,
        **options: Optional[int],
    ) -> FitResult: ...
    def residuals(
        self,
        t: npt.ArrayLike,
        y: npt.ArrayLike,
        set: Optional[Values] = None,
        delay: Optional[float] = None,
        estimator: Optional[str] = None,
        u: Optional[npt.ArrayLike] = None,
        lags: Optional[int] = None,
        time_unit: TimeUnit = None,
        **options: Optional[int],
    ) -> Residuals: ...
    def forecast(
        self,
        t: npt.ArrayLike,
        y: npt.ArrayLike,
        horizon: float,
        set: Optional[Values] = None,
        delay: Optional[float] = None,
        estimator: Optional[str] = None,
        u: Optional[npt.ArrayLike] = None,
        time_unit: TimeUnit = None,
        **options: Optional[int],
    ) -> dict[str, npt.NDArray[np.float64]]: ...
