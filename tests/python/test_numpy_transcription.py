"""End to end against an implementation this project did not generate goldens from: the
paper's filter written independently in NumPy (benches/peers/numpy_paper_filter.py, from
docs/model.md §2 and §4 alone) on the record `tdfilter simulate` writes, compared column
by column with `tdfilter`'s own estimates to 1e-9 relative. The delay (0.1 at dt = 0.001,
d = 100) is short so that both the given (k < d) and the integrated (k >= d) P(t,t-h) are
exercised within the 500 steps."""
import csv
import os
import pathlib
import subprocess
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benches" / "peers"))
from numpy_paper_filter import paper_filter  # noqa: E402


def tdfilter_bin():
    exe = os.environ.get("TDFILTER_BIN")
    if exe:
        return exe
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "tdfilter"
        if p.exists():
            return str(p)
    raise RuntimeError("no tdfilter binary: set TDFILTER_BIN or run cargo build")


def test_numpy_transcription_matches_the_cli(tmp_path):
    text = (ROOT / "examples" / "paper-fig1.toml").read_text()
    text = text.replace("delay   = 5.0", "delay   = 0.1").replace("horizon = 10.0", "horizon = 0.5")
    assert "delay   = 0.1" in text and "horizon = 0.5" in text
    scenario = tmp_path / "short.toml"
    scenario.write_text(text)
    out = tmp_path / "run.csv"
    subprocess.run([tdfilter_bin(), "simulate", str(scenario), "-o", str(out)], check=True)
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 501
    ys = np.array([float(r["y1"]) for r in rows[:-1]])  # y_K is not consumed
    trace = []
    paper_filter(ys, dt=0.001, d=100, trace=trace)
    assert len(trace) == len(rows)
    names = ["x1", "x2", "theta"]
    worst = 0.0
    for row, (m, var) in zip(rows, trace):
        ours = np.array([float(row[f"m_{n}"]) for n in names] + [float(row[f"var_{n}"]) for n in names])
        theirs = np.concatenate([m, var])
        scale = max(1.0, np.abs(theirs).max())
        worst = max(worst, np.abs(ours - theirs).max() / scale)
    print(f"largest relative difference {worst:e}")
    assert worst <= 1e-9, f"largest relative difference {worst:e}"
    # and it can fail: a different delay is seen
    other = []
    paper_filter(ys, dt=0.001, d=99, trace=other)
    m_other = other[-1][0]
    final = np.array([float(rows[-1][f"m_{n}"]) for n in names])
    assert np.abs(m_other - final).max() / max(1.0, np.abs(final).max()) > 1e-6
