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
# BINARY defaults to target/release-lto/tdfilter (built here); give several to compare builds
# on the same records in the same run. The gaussian-closure estimator is used: the paper's
# equations stop (diverge) at t = 38 on this example, and their step costs the same.
#
#   ROUNDS=20 bash benches/throughput.sh REFERENCE BINARY...
#
# runs only the paper example's 10^6-row record, ROUNDS times each binary interleaved
# (one of each per round): each binary's median wall and CPU time, and its median
# per-round ratio to the first, REFERENCE — a build whose ns per row was measured before
# on this machine, which turns the ratio into that day's ns per row on a machine whose
# speed varies from day to day (docs/benchmarks.md, the end-to-end section).
# shellcheck source=benches/prelude.sh
source "$(dirname "$0")/prelude.sh"
gen=$1
scenarios="paper-fig2 two-parameters" sizes="1e4 1e6 1e7" longest=10**7
if [ -n "${ROUNDS:-}" ]; then
  scenarios=paper-fig2 sizes=1e6 longest=10**6
  : >"$work/rounds"
else
  printf '%-16s %-6s %-40s %10s %10s %10s\n' scenario rows binary wall_s ns_per_row peak_MB
fi
for scenario in $scenarios; do
  dt=$(sed -n 's/^dt *= *\([0-9.e-]*\).*/\1/p' examples/$scenario.toml)
  m=$(grep -c . <<<"$(sed -n '/^\[observation\]/,/^\[/p' examples/$scenario.toml | sed -n 's/^a *= *//p' | tr ']' '\n' | grep '\[')")
  horizon=$(python3 -c "print($longest * $dt)")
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
  for rows in $sizes; do
    n=$(python3 -c "print(int(float('$rows')))")
    if [ -n "${ROUNDS:-}" ]; then
      for _ in $(seq "$ROUNDS"); do
        for bin in "$@"; do
          /usr/bin/time -f "$bin %e %U %S" -a -o "$work/rounds" "$bin" filter "$work/$scenario.toml" \
            --estimator gaussian-closure --observations "$work/rec-$rows.csv" -o "$work/out.csv" 2>/dev/null
          rm -f "$work/out.csv"
        done
      done
      python3 - "$work/rounds" "$n" "$@" <<'PY'
import statistics, sys
path, n, bins = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
# GNU time's lines, one binary after another in each round
rows = [line.rsplit(None, 3) for line in open(path)]
wall = {b: [float(r[1]) for r in rows if r[0] == b] for b in bins}
cpu = {b: [float(r[2]) + float(r[3]) for r in rows if r[0] == b] for b in bins}
print("%-40s %6s %12s %12s %12s %22s" % ("binary", "rounds", "wall_median", "ns_per_row", "cpu_median", "ratio_to_first_median"))
for b in bins:
    ratios = [w / r for w, r in zip(wall[b], wall[bins[0]])]
    print("%-40s %6d %12.3f %12.0f %12.3f %22.3f" % (b[-40:], len(wall[b]), statistics.median(wall[b]),
          statistics.median(wall[b]) / n * 1e9, statistics.median(cpu[b]), statistics.median(ratios)))
PY
      continue
    fi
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
