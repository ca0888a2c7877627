#!/usr/bin/env bash
# Fuzz the scenario loader and the observation reader for a fixed time each (default
# 600 s), starting from the bundled examples, and print libFuzzer's summary per target.
# Needs nightly Rust and cargo-fuzz (`cargo install cargo-fuzz`).
# Usage: bash fuzz/run.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")"
seconds=${1:-600}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(scenario observations)
mkdir -p corpus/scenario corpus/observations artifacts
cp ../examples/*.toml ../tests/data/*.toml corpus/scenario/
cp ../tests/golden/*.sample.csv corpus/observations/ 2>/dev/null || true
for t in "${targets[@]}"; do
  mkdir -p "artifacts/$t"
  echo "== $t, ${seconds} s"
  cargo +nightly fuzz run -O "$t" "corpus/$t" -- \
    -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
    -artifact_prefix="artifacts/$t/" -print_final_stats=1 2>&1 |
    grep -E "^(#[0-9]+.*DONE|stat::|==[0-9]+==|SUMMARY|Done|artifact_prefix|Test unit written)" || true
  echo "findings in artifacts/$t: $(find "artifacts/$t" -type f | wc -l)"
done
