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
