#!/usr/bin/env bash
# Fuzz the scenario loader, the observation reader, fit's options and delay report
# (fit_options), the [input] generators (input) and fit's joint grid over the delay and
# the dead time (joint_grid) for a fixed time each (default
# 600 s), starting from the bundled examples, and print libFuzzer's summary per target.
# Needs nightly Rust and cargo-fuzz (`cargo install cargo-fuzz`).
# Usage: bash fuzz/run.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")"
seconds=${1:-600}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(scenario observations fit_options input joint_grid)
mkdir -p corpus/scenario corpus/observations corpus/fit_options corpus/input corpus/joint_grid artifacts
cp ../examples/*.toml ../tests/data/*.toml corpus/scenario/
cp ../tests/golden/*.sample.csv corpus/observations/ 2>/dev/null || true
# delay texts after eight bytes of dt (0.01)
for d in '1.0:1.8:0.02' '1.2,1.3,1.4' '0.5:2.5' 'theta,model.b,observation.b,theta.intensity'; do
  { printf '\x7b\x14\xae\x47\xe1\x7a\x84\x3f'; printf '%s' "$d"; } > "corpus/fit_options/$(printf '%s' "$d" | md5sum | cut -c1-12)"
done
# joint grids (delay text | dead-time text) after eight bytes of dt (0.1), then a zero
# byte and log-likelihoods
for d in '0.1:1.0:0.1|0:2:0.05' '0.2,0.4|1.55' '1:3|0.5:2.5:0.01' '0.1:1000:0.1|0:999:0.001'; do
  { printf '\x9a\x99\x99\x99\x99\x99\xb9\x3f'; printf '%s\0' "$d"; head -c 256 /dev/zero | tr '\0' '\100'; } > "corpus/joint_grid/$(printf '%s' "$d" | md5sum | cut -c1-12)"
done
# the examples with an [input], and one [input] of each kind on an awkward grid
grep -l '^\[input\]' ../examples/*.toml | xargs -r -I{} cp {} corpus/input/
for i in 'kind = "step"\nstart = -0.3' \
         'kind = "pulses"\nperiod = 0.7\nwidth = 0.2\nstart = 1.3' \
         'kind = "prbs"\nperiod = 0.3\nseed = 5' \
         'kind = "sines"\nperiods = [0.35, 2.0]\namplitude = 2.5\noffset = -1.0'; do
  printf "[input]\n$i\n[run]\nt0 = 0.7\ndt = 0.1\nhorizon = 30.0\nseed = 2\n" > "corpus/input/$(printf '%s' "$i" | md5sum | cut -c1-12)"
done
for t in "${targets[@]}"; do
  mkdir -p "artifacts/$t"
  echo "== $t, ${seconds} s"
  cargo +nightly fuzz run -O "$t" "corpus/$t" -- \
    -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
    -artifact_prefix="artifacts/$t/" -print_final_stats=1 2>&1 |
    grep -E "^(#[0-9]+.*DONE|stat::|==[0-9]+==|SUMMARY|Done|artifact_prefix|Test unit written)" || true
  echo "findings in artifacts/$t: $(find "artifacts/$t" -type f | wc -l)"
done
