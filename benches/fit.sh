#!/usr/bin/env bash
# The cost of `tdfilter fit --delay` as a user runs it: a 10,000-step record of
# examples/delayed-feedback.toml (simulated, seeded), profiles over 100, 300 and 1,000
# candidate delays with the gaussian-closure, wall time and peak memory (GNU time).
#
#   bash benches/fit.sh [BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/tdfilter}
[ $# -eq 0 ] && cargo build --release -q
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed 's/^horizon = 50.0/horizon = 100.0/' examples/delayed-feedback.toml > "$work/s.toml"
"$bin" simulate "$work/s.toml" -o "$work/rec.csv" 2>/dev/null
printf '%-12s %10s %12s %10s %12s\n' candidates wall_s ms_per_cand peak_MB evaluations
for grid in 0.1:10.0:0.1 0.01:3.0:0.01 0.01:10.0:0.01; do
  /usr/bin/time -f '%e %M' -o "$work/time" "$bin" fit "$work/s.toml" --observations "$work/rec.csv" \
    --estimator gaussian-closure --delay "$grid" --json > "$work/out.json" 2>/dev/null
  read -r wall kb < "$work/time"
  python3 - "$work/out.json" "$wall" "$kb" <<'PY'
import json, sys
j = json.load(open(sys.argv[1])); wall = float(sys.argv[2]); kb = int(sys.argv[3])
n = len(j["delay"]["grid"])
print("%-12d %10.2f %12.3f %10.1f %12d" % (n, wall, wall / n * 1e3, kb / 1024, j["evaluations"]))
PY
done
