from datetime import timedelta
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

from ._tdfilter import Names, Scenario, Summary
from .results import FitResult

def compare(scenario: Scenario, runs: int, estimators: Optional[Names] = None, client: Any = None,
            chunk: Optional[int] = None, first_run: int = 0, seed: Optional[int] = None,
            **options: Optional[int]) -> Summary: ...
def profile(scenario: Scenario, records: Sequence[Any],
            delays: Union[str, Sequence[float], Mapping[str, Union[str, Sequence[float]]], None] = None,
            estimator: Optional[str] = None, fit: Optional[Names] = None, client: Any = None,
            u: Optional[npt.ArrayLike] = None, input_delay: Union[str, Sequence[float], None] = None,
            time_unit: Union[str, timedelta, np.timedelta64, None] = None,
            **options: Optional[int]) -> list[FitResult]: ...
def profile_grid(scenario: Scenario, t: npt.ArrayLike, y: npt.ArrayLike,
                 delay: Union[str, Sequence[float], Mapping[str, Union[str, Sequence[float]]], None] = None,
                 fit: Optional[Names] = None, estimator: Optional[str] = None, client: Any = None,
                 u: Optional[npt.ArrayLike] = None, input_delay: Union[str, Sequence[float], None] = None,
                 time_unit: Union[str, timedelta, np.timedelta64, None] = None, blocks: Optional[int] = None,
                 **options: Optional[int]) -> FitResult: ...
