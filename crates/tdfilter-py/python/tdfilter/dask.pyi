from typing import Any, Optional, Sequence, Union

from ._tdfilter import Scenario, Summary
from .results import FitResult

def compare(scenario: Scenario, runs: int, estimators: Optional[Sequence[str]] = None, client: Any = None,
            chunk: Optional[int] = None, first_run: int = 0, seed: Optional[int] = None,
            **options: Optional[int]) -> Summary: ...
def profile(scenario: Scenario, records: Sequence[Any], delays: Union[str, Sequence[float]], estimator: Optional[str] = None,
            fit: Optional[Sequence[str]] = None, client: Any = None) -> list[FitResult]: ...
