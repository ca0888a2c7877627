#!/usr/bin/env bash
# The cost of a joint profile over two state delays (issue 43) as a user runs it: `tdfilter
# fit --delay h=.. --delay h2=..` with three constants on a 6,000-sample record, wall time and
# peak memory (GNU time), against the yardstick in the same run: the one-delay profile of the
# same record over the same 21 candidates of h with the same constants (the second term then
# held at its value).
#
#   examples/elnino-two-delays.toml (monthly, t in months), its truth at a = 0.2, b = -0.3
#   (h = 1), c = -0.15 (h2 = 6), simulated with seed 1, 6,000 samples; the fit starts from
#   the scenario's values (a = -0.1, b = c = 0: stable at every pair);
#   fit --fit a,b,c --delay h=1:21 --delay h2=4:24   (21 x 21 = 441 pairs)
#   fit --fit a,b,c --delay h=1:21                     (21 candidates, h2 held at 6)
#
#   bash benches/two_delays.sh [BINARY...]
#
# BINARY defaults to target/release-lto/tdfilter (built here).
# shellcheck source=benches/prelude.sh
source "$(dirname "$0")/prelude.sh"
sed -e 's/^horizon = 731.0/horizon = 5999.0/' \
  -e 's/^history = \[0.0\]/history = [0.0]\nparameters = { a = 0.2, b = -0.3, c = -0.15 }/' \
  examples/elnino-two-delays.toml > "$work/s.toml"
"$1" simulate "$work/s.toml" -o "$work/rec.csv" 2>/dev/null
printf '%-34s %-22s %6s %9s %12s %9s %11s\n' binary profile cells wall_s ms_per_cell peak_MB evaluations
for bin in "$@"; do
  for grid in "--delay h=1:21" "--delay h=1:21 --delay h2=4:24"; do
    # shellcheck disable=SC2086
    /usr/bin/time -f '%e %M' -o "$work/time" "$bin" fit "$work/s.toml" --observations "$work/rec.csv" \
      --fit a,b,c $grid --json > "$work/out.json" 2>/dev/null
    read -r wall kb < "$work/time"
    python3 - "$bin" "$grid" "$work/out.json" "$wall" "$kb" <<'PY'
import json, sys
label, grid, path, wall, kb = sys.argv[1:6]
j = json.load(open(path)); wall = float(wall)
cells = len(j["delay"]["grid"]) * (len(j["joint"]["delay2s"]) if "joint" in j else 1)
print("%-34s %-22s %6d %9.2f %12.2f %9.1f %11d" % (label[-34:], "h x h2" if "joint" in j else "h alone",
      cells, wall, wall / cells * 1e3, int(kb) / 1024, j["evaluations"]))
PY
  done
done
