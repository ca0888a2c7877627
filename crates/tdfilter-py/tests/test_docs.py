"""The docs in the objects: every public function and method has a numpydoc docstring
(its parameters, what it returns, an example), and every example in them runs and prints
what it says (from the repository's root, where their paths are)."""
import doctest
import inspect
import os
import pathlib

import numpy as np
import pytest

import tdfilter
import tdfilter.dask
import tdfilter.results

ROOT = pathlib.Path(__file__).resolve().parents[3]


def public_callables():
    """(qualified name, object) of every public function and method the package exports."""
    out = [("dask." + n, getattr(tdfilter.dask, n)) for n in ("compare", "profile")]
    for name in tdfilter.__all__:
        obj = getattr(tdfilter, name)
        if inspect.isclass(obj):
            if issubclass(obj, BaseException):
                continue
            for m, v in vars(obj).items():
                if m.startswith("_") or isinstance(v, property) or inspect.isgetsetdescriptor(v):
                    continue
                if isinstance(v, (staticmethod, classmethod)):
                    v = v.__func__
                if callable(v):
                    out.append((f"{name}.{m}", v))
        elif callable(obj):
            out.append((name, obj))
    return out


def takes_arguments(f):
    try:
        sig = inspect.signature(f)
    except (TypeError, ValueError):
        return True
    return any(p.name not in ("self", "cls") for p in sig.parameters.values())


CALLABLES = public_callables()


def test_the_list_is_the_whole_api():
    names = {n for n, _ in CALLABLES}
    assert {"Scenario.fit", "Scenario.filter", "Scenario.fittable", "Summary.merge", "Run.to_pandas",
            "FitResult.conf_int", "FitResult.summary", "estimators", "dask.profile"} <= names


@pytest.mark.parametrize("name,f", CALLABLES, ids=[n for n, _ in CALLABLES])
def test_every_public_callable_has_a_numpydoc_docstring(name, f):
    doc = inspect.getdoc(f) or ""
    if takes_arguments(f):
        assert "Parameters\n----------" in doc, f"{name}: no Parameters section"
    assert "Returns\n-------" in doc or "Raises\n------" in doc, f"{name}: no Returns section"
    assert "Examples\n--------" in doc, f"{name}: no Examples section"


def test_help_of_fit_names_what_can_be_fitted():
    doc = inspect.getdoc(tdfilter.Scenario.fit)
    for words in ("fittable()", "model.b", "observation.b", "multiplier", "intensity", "noise *factor*"):
        assert words in doc, words
    s = tdfilter.Scenario.load(ROOT / "examples" / "dead-time.toml")
    assert list(s.fittable()) == ["a", "g", "s", "sigma_v"]
    assert "noise factor" in s.fittable()["s"]


def examples():
    seen = set()
    finder = doctest.DocTestFinder(exclude_empty=True)
    parser = doctest.DocTestParser()
    for name, f in CALLABLES + [("Scenario", tdfilter.Scenario)]:
        doc = f.__doc__ or ""
        if id(f) in seen or ">>>" not in doc:
            continue
        seen.add(id(f))
        globs = {"tdfilter": tdfilter, "Scenario": tdfilter.Scenario, "Summary": tdfilter.Summary, "np": np}
        yield name, parser.get_doctest(inspect.cleandoc(doc), globs, name, None, 0)
    del finder


EXAMPLES = list(examples())


@pytest.mark.parametrize("name,test", EXAMPLES, ids=[n for n, _ in EXAMPLES])
def test_the_docstring_examples_run_and_print_what_they_say(name, test, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    out = []
    result = runner.run(test, out=out.append)
    assert result.failed == 0, "".join(out)
