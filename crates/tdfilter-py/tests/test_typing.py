"""The stubs are precise enough for `mypy --strict`: the examples (examples/python) and the
package's own Python type-check against the installed package."""
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


def test_mypy_strict_passes_on_the_examples_and_the_results_module():
    pytest.importorskip("mypy")
    results = ROOT / "crates" / "tdfilter-py" / "python" / "tdfilter" / "results.py"  # as shipped
    for target in [[str(ROOT / "examples" / "python")], [str(results)]]:
        out = subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(ROOT / "examples/python/mypy.ini"),
                              "--no-incremental", *target], capture_output=True, text=True, cwd=ROOT)
        assert out.returncode == 0, out.stdout + out.stderr
        assert "Success" in out.stdout


def _mypy(tmp_path, source):
    """mypy --strict (the examples' configuration) on `source`, from the repository's root."""
    path = tmp_path / "snippet.py"
    path.write_text(source)
    return subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(ROOT / "examples/python/mypy.ini"),
                           "--no-incremental", str(path)], capture_output=True, text=True, cwd=ROOT)


HEADER = """
import numpy as np
import pandas as pd
import tdfilter

s = tdfilter.Scenario.load("examples/delayed-feedback.toml")
sim = s.simulate(seed=1)
"""


def test_the_results_have_their_real_types(tmp_path):
    pytest.importorskip("mypy")
    out = _mypy(tmp_path, HEADER + """
fit: tdfilter.FitResult = s.fit(sim["t"], sim["y1"], delay="1.0:1.8:0.02", fit=["theta"])
params: "pd.Series[float]" = fit.params
bse: "pd.Series[float]" = fit.bse
ci: pd.DataFrame = fit.conf_int()
assert fit.delay is not None
profile: pd.DataFrame = fit.delay.profile
frame: pd.DataFrame = sim.to_pandas()
summary: pd.DataFrame = s.compare(2).to_pandas()
r = s.residuals(sim["t"], sim["y1"])
e: "np.ndarray[tuple[int, ...], np.dtype[np.float64]]" = r["e"]
lags: int = r["lags"]
p: "float | None" = r["components"][0]["p_value"]
steps: "int | None" = s.steps
future: "dict[str, np.ndarray[tuple[int, ...], np.dtype[np.float64]]]" = s.forecast(sim["t"], sim["y1"], 1.0)
also = s.fit(sim["t"], sim["y1"], fit=("theta",))
""")
    assert out.returncode == 0, out.stdout + out.stderr


def test_a_bare_string_for_fit_is_a_type_error(tmp_path):
    pytest.importorskip("mypy")
    out = _mypy(tmp_path, HEADER + 'fit = s.fit(sim["t"], sim["y1"], fit="theta")\n'
                                   'summary = s.compare(2, estimators="ekf")\n')
    assert out.returncode == 1, out.stdout + out.stderr
    assert out.stdout.count("[arg-type]") == 2, out.stdout
    assert 'Argument "fit"' in out.stdout and 'Argument "estimators"' in out.stdout, out.stdout
