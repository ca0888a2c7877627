#!/usr/bin/env bash
# Rust vs NumPy vs filterpy, measured in the same run on this machine.
# Makes its own venv (benches/peers/.venv) with numpy and filterpy from PyPI.
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=benches/peers/.venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q numpy filterpy
# NumPy on this machine: leave OPENBLAS_* as the environment has them (3x3 matrices do not reach BLAS kernels).
peers=$("$venv/bin/python" benches/peers/numpy_paper_filter.py 20000)
cargo bench -q --bench step -- --noplot 'paper_example_N3_M1_d5000/filter_step_fixed' >/dev/null 2>&1
est=target/criterion/paper_example_N3_M1_d5000/filter_step_fixed/new/estimates.json
rust_ns=$(python3 -c "import json; print(json.load(open('$est'))['median']['point_estimate'] / 10000)")
python3 - "$peers" "$rust_ns" <<'PY'
import json, sys
p = json.loads(sys.argv[1]); rust = float(sys.argv[2])
print(f"Rust tdfilter paper filter step (N=3, M=1, d=5000): {rust:8.1f} ns   (criterion median)")
print(f"NumPy, the same equations:                          {p['numpy_paper_filter_ns_per_step']:8.1f} ns   -> Rust is {p['numpy_paper_filter_ns_per_step'] / rust:.0f}x faster")
print(f"filterpy KalmanFilter predict+update (N=3, M=1):    {p['filterpy_kf_ns_per_step']:8.1f} ns   -> Rust is {p['filterpy_kf_ns_per_step'] / rust:.0f}x faster")
print(f"(numpy {p['numpy']}, filterpy {p['filterpy']}, python {p['python']})")
PY
