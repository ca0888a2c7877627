"""Records as users pass them (NumPy, pandas, datetimes, lists) made into what the core
reads: float64 times in the model's time unit and float64 samples and inputs, or a
``ScenarioError`` naming the argument. Called by ``Scenario.filter``, ``fit``,
``residuals`` and ``forecast`` (``tdfilter.dask.profile`` through ``fit``) before the
record is put on the grid; ``finite_tables`` by ``Scenario.from_dict``.

The rules (the docstrings of ``Scenario.filter`` and ``fit`` say them to users):

* times that are datetimes (``numpy.datetime64``, a pandas ``DatetimeIndex`` or Series of
  datetimes, ``datetime.datetime``, ``datetime.date``; time-zone aware ones on UTC) become
  the time since the first row in ``time_unit``; timedeltas become their length in
  ``time_unit``. Without ``time_unit`` they are refused (pandas' integer nanoseconds or
  microseconds are no model's time), and ``time_unit`` with times that are numbers is
  refused too;
* a pandas Series or DataFrame is read in the order its rows stand, which is its index's
  order only where that index increases: one that does not (reversed, shuffled, repeated)
  is refused, and two pandas arguments must have the same index;
* a DataFrame whose columns are named ``y1 .. yM`` (``u1 .. uL``) is read by name, as the
  command line reads a record's header; other columns are read in their order;
* datetimes are not samples or inputs: refused in ``y`` and ``u``.
"""
from __future__ import annotations

import datetime as _dt
import math
from typing import Any, Optional, Tuple, cast

import numpy as np

from ._tdfilter import ScenarioError

# time_unit's names and numpy's codes for them (numpy's "m" is a minute, pandas' "m" was
# one and "M" a month: "m" is refused as ambiguous)
UNITS = {"ns": "ns", "us": "us", "µs": "us", "ms": "ms", "s": "s", "min": "m", "h": "h", "D": "D", "W": "W"}
_UNIT_LIST = ", ".join(repr(u) for u in UNITS if u != "µs")


def _is_pandas(obj: Any) -> bool:
    return type(obj).__module__.split(".")[0] == "pandas"


def _has_rows_index(obj: Any) -> bool:
    """A pandas Series or DataFrame (rows that carry an index), not an Index."""
    return _is_pandas(obj) and hasattr(obj, "index") and hasattr(obj, "iloc")


def _show(v: Any) -> str:
    try:
        return str(v)
    except Exception:  # pragma: no cover - a value without a str
        return repr(type(v))


def _index_problem(index: Any) -> Optional[str]:
    """Why `index` is not strictly increasing, or None where it is."""
    try:
        if index.is_monotonic_increasing and index.is_unique:
            return None
    except Exception:
        pass
    values = list(index)
    for k in range(1, len(values)):
        a, b = values[k - 1], values[k]
        try:
            if b == a:
                return f"row {k} repeats the index {_show(b)}"
            if not b > a:
                return f"row {k} has the index {_show(b)} after {_show(a)}"
        except Exception:
            return f"row {k}: the index {_show(b)} cannot be compared with {_show(a)}"
    return "it is not increasing"  # pragma: no cover - pandas and the loop disagree


def _check_index(obj: Any, name: str) -> None:
    problem = _index_problem(obj.index)
    if problem is not None:
        kind = type(obj).__name__
        raise ScenarioError(
            f"{name}: the pandas {kind}'s index does not increase ({problem}): its rows would be read in the "
            f"order they stand, not in the index's; sort it ({name}.sort_index()), or pass "
            f"{name}.reset_index(drop=True) or {name}.to_numpy() to take the rows in the order they stand")


def _timedelta(count: int, code: str) -> np.timedelta64:
    """`np.timedelta64(count, code)` for a unit code known only at run time (numpy's stubs
    take the codes as literals)."""
    make: Any = np.timedelta64
    return cast(np.timedelta64, make(count, code))


def _unit(time_unit: Any) -> np.timedelta64:
    """`time_unit` as a numpy timedelta64 of one unit."""
    if isinstance(time_unit, str):
        code = UNITS.get(time_unit)
        if code is None:
            hint = " ('m' could be minutes or months: 'min' is a minute)" if time_unit in ("m", "M") else ""
            raise ScenarioError(f"time_unit: {time_unit!r} is not a unit{hint}; use one of {_UNIT_LIST}, or a "
                                "datetime.timedelta")
        return _timedelta(1, code)
    if isinstance(time_unit, (_dt.timedelta, np.timedelta64)) and not isinstance(time_unit, bool):
        try:
            unit = np.timedelta64(time_unit)
            if np.isnat(unit):
                raise ValueError
            base = np.datetime_data(unit.dtype)[0]
            if base in ("Y", "M"):
                raise ScenarioError(f"time_unit: {time_unit!r} has no fixed length (months, years)")
            if base == "generic":
                raise ScenarioError(f"time_unit: {time_unit!r} has no unit (a numpy timedelta64 needs one, "
                                    "e.g. numpy.timedelta64(1, 'h'))")
            positive = bool(unit > np.timedelta64(0, "ns"))
        except ScenarioError:
            raise
        except Exception:
            positive = False
        if not positive:
            raise ScenarioError(f"time_unit: {time_unit!r} is not a positive duration")
        return unit
    raise ScenarioError(f"time_unit: expected a unit such as 'h' (one of {_UNIT_LIST}) or a datetime.timedelta, "
                        f"got {type(time_unit).__name__}")


def _kind(x: Any) -> str:
    """'M' (a datetime), 'm' (a timedelta), 'x' (a missing time) or 'n' (anything else)."""
    if x is None:
        return "x"
    if isinstance(x, np.datetime64):
        return "x" if np.isnat(x) else "M"
    if isinstance(x, np.timedelta64):
        return "x" if np.isnat(x) else "m"
    if type(x).__name__ == "NaTType":
        return "x"
    if isinstance(x, (_dt.datetime, _dt.date)):
        return "M"
    if isinstance(x, _dt.timedelta):
        return "m"
    return "n"


def _datetime64(x: Any, aware: bool) -> np.datetime64:
    if isinstance(x, np.datetime64):
        return x
    if isinstance(x, _dt.datetime):
        if aware:
            x = x.astimezone(_dt.timezone.utc).replace(tzinfo=None)
        to64 = getattr(x, "to_datetime64", None)  # a pandas Timestamp keeps its nanoseconds
        return to64() if to64 is not None else np.datetime64(x, "us")
    return np.datetime64(x, "D")  # a datetime.date


def _timedelta64(x: Any) -> np.timedelta64:
    if isinstance(x, np.timedelta64):
        return x
    to64 = getattr(x, "to_timedelta64", None)
    return to64() if to64 is not None else np.timedelta64(x, "us")


def _object_times(a: np.ndarray, name: str) -> Optional[np.ndarray]:
    """An object array of datetimes or timedeltas as a datetime64/timedelta64 array (None
    when it holds neither)."""
    kinds = [_kind(x) for x in a]
    found = {k for k in kinds if k in "Mm"}
    if not found:
        return None
    if "x" in kinds:
        k = kinds.index("x")
        raise ScenarioError(f"{name}: row {k} has no time ({a[k]!r}): every row needs one")
    if len(found) == 2 or "n" in kinds:
        first = kinds[0]
        k = next(i for i, kind in enumerate(kinds) if kind != first)
        words = {"M": "a datetime", "m": "a timedelta", "n": "a number"}
        raise ScenarioError(f"{name}: row {k} holds {words[kinds[k]]} ({a[k]!r}) and row 0 {words[first]}: "
                            "the times must all be datetimes, all timedeltas or all numbers")
    if found == {"m"}:
        return np.array([_timedelta64(x) for x in a])
    zones = [isinstance(x, _dt.datetime) and x.utcoffset() is not None for x in a]
    if any(zones) and not all(zones):
        k = zones.index(not zones[0])
        raise ScenarioError(f"{name}: row {k} ({a[k]!r}) {'has' if zones[k] else 'has no'} time zone and row 0 "
                            f"({a[0]!r}) {'has' if zones[0] else 'has no'} one: a time without a zone is no "
                            "instant beside one with (localize them all, e.g. to UTC)")
    return np.array([_datetime64(x, zones[0]) for x in a])


def _pandas_times(t: Any) -> Optional[np.ndarray]:
    """A pandas Series or Index of datetimes (time-zone aware ones on UTC) or timedeltas as
    a NumPy datetime64/timedelta64 array; None for other dtypes."""
    import pandas as pd

    dtype = getattr(t, "dtype", None)
    if dtype is None:
        return None
    if isinstance(dtype, pd.DatetimeTZDtype):
        index = pd.DatetimeIndex(t).tz_convert("UTC").tz_localize(None)
        return index.to_numpy()
    if getattr(dtype, "kind", None) in ("M", "m"):
        return np.asarray(t)
    return None


def times(t: Any, time_unit: Any, dt: float, name: str = "t") -> Any:
    """`t` as float64 times in the model's unit (datetimes and timedeltas converted in
    `time_unit`), or `t` itself where it holds numbers."""
    values: Optional[np.ndarray] = None
    if _is_pandas(t):
        values = _pandas_times(t)
        if values is None:
            t = _pandas_numbers(t, name)
    elif isinstance(t, np.ndarray) and t.dtype.kind in "Mm":
        values = t
    if values is None and not (isinstance(t, np.ndarray) and t.dtype.kind in "biuf"):
        try:
            a = np.asarray(t)
        except Exception:
            a = None  # float_array says why
        if a is not None:
            if a.dtype.kind in "Mm":
                values = a
            elif a.dtype == object and a.ndim == 1:
                values = _object_times(a, name)
    if values is None:
        _refuse_periods_and_text(t, name, time_unit)
        if time_unit is not None:
            raise ScenarioError(f"time_unit={time_unit!r} is for times that are datetimes or timedeltas; {name} holds "
                                "numbers, already in the model's time unit: leave time_unit out")
        return t
    kind = "datetimes" if values.dtype.kind == "M" else "timedeltas"
    if time_unit is None:
        raise ScenarioError(
            f"{name} holds {kind} ({values.dtype}): name the model's time unit with time_unit= (one of {_UNIT_LIST}, "
            f"or a datetime.timedelta); {name} is then "
            + ("the time since the first row" if kind == "datetimes" else "each timedelta's length")
            + f" in that unit, and the scenario's dt = {dt:g} is in that unit too")
    unit = _unit(time_unit)
    if values.ndim != 1:
        raise ScenarioError(f"{name}: expected a 1-D array of times, got shape {values.shape}")
    missing = np.flatnonzero(np.isnat(values))
    if missing.size:
        raise ScenarioError(f"{name}: row {int(missing[0])} has no time (NaT): every row needs one")
    if values.size == 0:
        return np.zeros(0)
    base, count = np.datetime_data(values.dtype)
    if base in ("Y", "M", "generic"):
        raise ScenarioError(f"{name}: {kind} of {values.dtype} cannot be measured in {time_unit!r}: "
                            + ("months and years have no fixed length" if base != "generic" else "they have no unit"))
    ints = values.astype(np.int64)
    origin = int(ints[0]) if kind == "datetimes" else 0
    if int(ints.max()) - origin >= 2**63 or int(ints.min()) - origin < -(2**63):
        raise ScenarioError(f"{name}: the {kind} span more than {values.dtype} holds (int64 counts of {base}): "
                            f"pass them in a coarser unit (e.g. {name}.astype('datetime64[s]'))")
    since = values - values[0] if kind == "datetimes" else values
    exact = np.asarray(since / unit, dtype=np.float64)
    # numpy measures both in the finer unit, where the counts may wrap around int64: the
    # same times in floating point say whether they did
    factor = float(_timedelta(count, base) / unit)
    approx = (ints.astype(np.float64) - float(origin)) * factor
    slack = 8 * np.spacing(float(np.abs(ints).max())) * factor + 1e-9 * np.abs(approx)
    if not np.all(np.abs(exact - approx) <= slack):
        raise ScenarioError(f"{name}: the {kind} cannot be measured in {time_unit!r}: in that unit they are more "
                            "than numpy's int64 counts hold")
    return exact


def _refuse_periods_and_text(t: Any, name: str, time_unit: Any) -> None:
    """Times that are neither numbers nor datetimes: pandas Periods, text."""
    dtype = given = getattr(t, "dtype", None)
    sample = None
    if dtype is None or getattr(dtype, "kind", None) == "O":
        try:
            a = np.asarray(t)
            dtype = a.dtype
            sample = a.ravel()[0] if a.size else None
        except Exception:
            return
    if type(dtype).__name__ == "PeriodDtype" or type(sample).__name__ == "Period":
        raise ScenarioError(f"{name}: pandas Periods ({given if given is not None else dtype}): pass their start times ({name}.to_timestamp(), "
                            "datetimes) with time_unit=")
    if (getattr(dtype, "kind", None) in ("U", "S") or isinstance(sample, (str, bytes))) and time_unit is not None:
        raise ScenarioError(f"{name} holds text ({dtype}), not datetimes: parse it first (numpy.datetime64, "
                            "pandas.to_datetime) and pass time_unit= with the datetimes")


def _pandas_numbers(obj: Any, name: str) -> Any:
    """A pandas Series, DataFrame or Index of numbers as float64 (pandas' missing values,
    pd.NA included, as NaN); datetimes refused."""
    dtypes = list(obj.dtypes) if hasattr(obj, "columns") else [getattr(obj, "dtype", None)]
    for d in dtypes:
        if getattr(d, "kind", None) in ("M", "m") or type(d).__name__ == "DatetimeTZDtype":
            return obj  # the caller (times) or values() decides
    try:
        return obj.to_numpy(dtype="float64", na_value=np.nan)
    except (TypeError, ValueError):
        return obj  # float_array says why


def values(obj: Any, name: str, prefix: str, width: int) -> Any:
    """Samples or inputs (`name` = "y" or "u") as something float64: datetimes refused, a
    DataFrame with columns `<prefix>1 ..` read by name."""
    if _is_pandas(obj):
        if hasattr(obj, "columns"):
            want = [f"{prefix}{i}" for i in range(1, width + 1)]
            have = [str(c) for c in obj.columns]
            if sorted(have) == sorted(want) and len(set(have)) == len(have) and have != want:
                obj = obj[[obj.columns[have.index(w)] for w in want]]
        dtypes = list(obj.dtypes) if hasattr(obj, "columns") else [getattr(obj, "dtype", None)]
        if any(getattr(d, "kind", None) in ("M", "m") or type(d).__name__ == "DatetimeTZDtype" for d in dtypes):
            raise ScenarioError(f"{name}: datetimes or timedeltas are not {'samples' if name == 'y' else 'inputs'}; "
                                f"{name} holds numbers (the times go in t)")
        return _pandas_numbers(obj, name)
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "Mm":
            raise ScenarioError(f"{name}: datetimes or timedeltas ({obj.dtype}) are not "
                                f"{'samples' if name == 'y' else 'inputs'}; the times go in t")
        return obj
    if isinstance(obj, (list, tuple)):
        try:
            a = np.asarray(obj)
        except Exception:
            return obj
        if a.dtype.kind in "Mm" or (a.dtype == object and any(_kind(x) in "Mm" for x in a.ravel())):
            raise ScenarioError(f"{name}: datetimes or timedeltas are not {'samples' if name == 'y' else 'inputs'}; "
                                "the times go in t")
    return obj


def record(t: Any, y: Any, u: Any, time_unit: Any, dt: float, m: int, inputs: int,
           planned: bool = False) -> Tuple[Any, Any, Any]:
    """`t`, `y`, `u` as `Scenario.filter` takes them, ready for float64 (see the module).
    With `planned` (a forecast's), `u` may run past the record: its index then begins with
    the record's."""
    named = [(n, v) for n, v in (("t", t), ("y", y), ("u", u)) if v is not None and _has_rows_index(v)]
    for n, v in named:
        _check_index(v, n)
    for (n1, v1), (n2, v2) in zip(named, named[1:]):
        if planned and n2 == "u" and len(v2.index) > len(v1.index):
            v2 = v2.iloc[:len(v1.index)]
        if not v1.index.equals(v2.index):
            raise ScenarioError(f"{n1} and {n2} are pandas objects with different indexes ({len(v1.index)} and "
                                f"{len(v2.index)} rows, not the same labels): their rows would be paired by "
                                f"position; align them (e.g. one DataFrame's columns) or pass NumPy arrays")
    t = times(t, time_unit, dt)
    y = values(y, "y", "y", m)
    if u is not None:
        u = values(u, "u", "u", inputs)
    return t, y, u


def finite_tables(obj: Any, path: str = "") -> None:
    """A ScenarioError naming the key path of the first NaN or infinity in `obj` (the
    tables of `Scenario.from_dict`: mappings, lists, tuples, arrays)."""
    if isinstance(obj, dict) or (hasattr(obj, "items") and hasattr(obj, "keys")):
        for k, v in obj.items():
            finite_tables(v, f"{path}.{k}" if path else str(k))
        return
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        try:
            obj = obj.tolist()
        except Exception:
            return
        if not isinstance(obj, (list, tuple)):
            finite_tables(obj, path)
            return
    if isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            finite_tables(v, f"{path}[{i}]")
        return
    if isinstance(obj, float) and not math.isfinite(obj):
        word = "NaN" if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
        raise ScenarioError(f"{path or 'the scenario'}: {word} is not a number a scenario can hold "
                            "(every value must be finite)")
