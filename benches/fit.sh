#!/usr/bin/env bash
# The cost of `tdfilter fit --delay` as a user runs it, wall time and peak memory (GNU time):
#
# 1. profiles over 100, 300 and 1,000 candidate delays with the gaussian-closure on a
#    10,000-step record of examples/delayed-feedback.toml (simulated, seeded);
# 2. the profile likelihood with theta fitted at every candidate (`--fit theta`), the
#    gaussian-closure against the ekf, on the example's own 5,000-step record over
#    `1.2:1.5:0.02` and `0.5:2.5:0.01`: the ratio ekf / closure is the price of the exact
#    likelihood.
#
#   bash benches/fit.sh [BINARY...]
#
# BINARY defaults to target/release-lto/tdfilter (built here); give several to compare builds
# on the same records in the same run.
# shellcheck source=benches/prelude.sh
source "$(dirname "$0")/prelude.sh"
sed 's/^horizon = 50.0/horizon = 100.0/' examples/delayed-feedback.toml > "$work/s.toml"
"$1" simulate "$work/s.toml" -o "$work/rec.csv" 2>/dev/null
"$1" simulate examples/delayed-feedback.toml -o "$work/rec50.csv" 2>/dev/null
row() {  # binary label, json, wall, peak kB, ratio
  python3 - "$@" <<'PY'
import json, sys
label, path, wall, kb, ratio = sys.argv[1:6]
j = json.load(open(path)); wall = float(wall)
n = len(j["delay"]["grid"])
print("%-34s %-18s %6d %9.2f %11.3f %9.1f %11d %7s" % (label[-34:], j.get("estimator", ""), n, wall,
      wall / n * 1e3, int(kb) / 1024, j["evaluations"], ratio))
PY
}
printf '%-34s %-18s %6s %9s %11s %9s %11s %7s\n' binary fit candidates wall_s ms_per_cand peak_MB evaluations ratio
for bin in "$@"; do
  for grid in 0.1:10.0:0.1 0.01:3.0:0.01 0.01:10.0:0.01; do
    /usr/bin/time -f '%e %M' -o "$work/time" "$bin" fit "$work/s.toml" --observations "$work/rec.csv" \
      --estimator gaussian-closure --delay "$grid" --json > "$work/out.json" 2>/dev/null
    read -r wall kb < "$work/time"
    row "$bin" "$work/out.json" "$wall" "$kb" "-"
  done
  for grid in 1.2:1.5:0.02 0.5:2.5:0.01; do
    closure=
    for e in gaussian-closure ekf; do
      /usr/bin/time -f '%e %M' -o "$work/time" "$bin" fit examples/delayed-feedback.toml \
        --observations "$work/rec50.csv" --estimator "$e" --delay "$grid" --fit theta --json \
        > "$work/out.json" 2>/dev/null
      read -r wall kb < "$work/time"
      if [ -z "$closure" ]; then
        closure=$wall
        ratio=1
      else
        ratio=$(python3 -c "print('%.1fx' % ($wall / $closure))")
      fi
      row "$bin" "$work/out.json" "$wall" "$kb" "$ratio"
    done
  done
done
