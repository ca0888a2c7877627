#!/usr/bin/env bash
# Every measurement of docs/benchmarks.md, one after the other (about 10 minutes).
# Run from the repository root: bash benches/run-all.sh | tee benches/results.txt
set -euo pipefail
cd "$(dirname "$0")/.."
echo "# machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), model $(grep -m1 '^model\s' /proc/cpuinfo | cut -d: -f2 | xargs), $(grep -m1 'cpu MHz' /proc/cpuinfo | cut -d: -f2 | xargs) MHz"
echo "# $(rustc --version)"
echo "## cargo bench --bench step"
cargo bench -q --bench step -- --noplot 2>&1 | grep -E "^[A-Za-z_0-9-]+/|time:|thrpt:"
echo "## cargo bench --bench scaling"
cargo bench -q --bench scaling -- --noplot 2>&1 | grep -E "^[A-Za-z_0-9-]+/|time:|thrpt:|memory|EKF|nnz"
echo "## cargo bench --bench montecarlo"
cargo bench -q --bench montecarlo 2>&1 | grep -vE "^\s*$|Running|Finished|Compiling"
echo "## benches/peers/run.sh"
bash benches/peers/run.sh
echo "## node web/bench/wasm.mjs"
bash web/build.sh >/dev/null 2>&1
node web/bench/wasm.mjs
