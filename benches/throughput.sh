#!/usr/bin/env bash
# End-to-end throughput of `tdfilter filter` as a user runs it: a CSV record in, the
# estimates CSV out (to a file), on records of 10^4, 10^6 and 10^7 rows of two scenarios
# — the paper's example (examples/paper-fig2.toml: N = 3, M = 1, d = 5000) and the
# two-parameter example (N = 5, M = 2, d = 200) — with wall time, ns per row and peak
# memory (GNU time's maximum resident set size). The records are simulated once, seeded
# (the scenarios' seeds), and cut to their `t, y..` columns.
#
#   bash benches/throughput.sh [BINARY...]
#
# BINARY defaults to target/release/tdfilter (built here); give several to compare builds
# on the same records in the same run. The gaussian-closure estimator is used: the paper's
# equations stop (diverge) at t = 38 on this example, and their step costs the same.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -eq 0 ]; then
  cargo build --release -q
  set -- target/release/tdfilter
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
gen=$1
printf '%-16s %-6s %-40s %10s %10s %10s\n' scenario rows binary wall_s ns_per_row peak_MB
for scenario in paper-fig2 two-parameters; do
  dt=$(sed -n 's/^dt *= *\([0-9.e-]*\).*/\1/p' examples/$scenario.toml)
  m=$(grep -c . <<<"$(sed -n '/^\[observation\]/,/^\[/p' examples/$scenario.toml | sed -n 's/^a *= *//p' | tr ']' '\n' | grep '\[')")
  horizon=$(python3 -c "print(10**7 * $dt)")
  sed "s/^horizon *=.*/horizon = $horizon/" examples/$scenario.toml > "$work/$scenario.toml"
  # t and the y columns of the simulation (the header names them y1..yM)
  "$gen" simulate "$work/$scenario.toml" --estimator gaussian-closure -o - 2>/dev/null \
    | python3 -c "
import sys
header = sys.stdin.readline().rstrip('\n').split(',')
keep = [0] + [i for i, h in enumerate(header) if h.startswith('y') and h[1:].isdigit()]
out = sys.stdout
out.write(','.join(header[i] for i in keep) + '\n')
for line in sys.stdin:
    f = line.rstrip('\n').split(',')
    out.write(','.join(f[i] for i in keep) + '\n')
" > "$work/rec-1e7.csv"
  head -n 1000001 "$work/rec-1e7.csv" > "$work/rec-1e6.csv"
  head -n 10001 "$work/rec-1e7.csv" > "$work/rec-1e4.csv"
  for rows in 1e4 1e6 1e7; do
    n=$(python3 -c "print(int(float('$rows')))")
    for bin in "$@"; do
      python3 - "$bin" "$work" "$scenario" "$rows" "$n" <<'PY'
import subprocess, sys, time
bin, work, scenario, rows, n = sys.argv[1:6]
t = time.perf_counter()
# GNU time for the peak resident set of the exec'd tool itself (a fork of this script
# would count its own pages); the wall time from here.
subprocess.run(["/usr/bin/time", "-f", "%M", "-o", f"{work}/rss", bin, "filter",
                f"{work}/{scenario}.toml", "--estimator", "gaussian-closure",
                "--observations", f"{work}/rec-{rows}.csv", "-o", f"{work}/out.csv"],
               check=True, stderr=subprocess.DEVNULL)
wall = time.perf_counter() - t
peak = int(open(f"{work}/rss").read().split()[-1]) / 1024
print("%-16s %-6s %-40s %10.4f %10.0f %10.1f" % (scenario, rows, bin[-40:], wall, wall / int(n) * 1e9, peak))
PY
      rm -f "$work/out.csv"
    done
  done
  rm -f "$work"/rec-*.csv
done
