#!/usr/bin/env bash
# Every measurement of docs/benchmarks.md, one after the other (about 20 minutes on the
# project's 2-core machine). Run from the repository root:
#   bash benches/run-all.sh | tee benches/results.txt
# Each section starts with `## COMMAND`: the one command that regenerates that part.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "# machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), model $(grep -m1 '^model\s' /proc/cpuinfo | cut -d: -f2 | xargs), $(grep -m1 'cpu MHz' /proc/cpuinfo | cut -d: -f2 | xargs) MHz"
echo "# $(rustc --version)"
echo "## cargo bench --bench peak (this core's clock, flop peak and latencies)"
cargo bench -q --bench peak 2>&1 | grep -vE "^\s*$|Running|Finished|Compiling"
echo "## cargo bench --bench step"
cargo bench -q --bench step -- --noplot 2>&1 | grep -E "^[A-Za-z_0-9-]+/|time:|thrpt:"
medians() {  # criterion's median per element (ns) for each benchmark of a group
  python3 - "$@" <<'PY'
import json, pathlib, sys
for group in sys.argv[1:]:
    for est in sorted(pathlib.Path("target/criterion", group).glob("*/**/new/estimates.json")):
        bench = json.loads((est.parent / "benchmark.json").read_text())
        elements = (bench.get("throughput") or {}).get("Elements") or 1
        median = json.loads(est.read_text())["median"]["point_estimate"] / elements
        print(f"median {bench['full_id']}: {median:.1f} ns per element")
PY
}
medians paper_example_N3_M1_d5000 demo_run_paper_fig1
echo "## cargo bench --bench ceiling (a hand-laid-out AVX2+FMA probe next to the library step)"
cargo bench -q --bench ceiling -- --noplot 2>&1 | grep -E "^ceiling|time:|thrpt:"
medians ceiling_N3_M1_d5000
echo "## cargo bench --bench scaling"
cargo bench -q --bench scaling -- --noplot 2>&1 | grep -E "^[A-Za-z_0-9-]+/|time:|thrpt:|memory|EKF|nnz"
medians scaling_N_d100 scaling_delay_N3_M1
echo "## cargo bench --bench montecarlo"
cargo bench -q --bench montecarlo 2>&1 | grep -vE "^\s*$|Running|Finished|Compiling"
echo "## benches/peers/run.sh"
bash benches/peers/run.sh
echo "## bash benches/throughput.sh"
bash benches/throughput.sh
echo "## bash benches/fit.sh"
bash benches/fit.sh
echo "## cargo run --profile release-lto -p tdfilter --example step_loop paper 200"
cargo run -q --profile release-lto -p tdfilter --example step_loop paper 200
echo "## node web/bench/wasm.mjs"
bash web/build.sh >/dev/null 2>&1
node web/bench/wasm.mjs
echo "## node web/bench/page.mjs"
node web/bench/page.mjs
