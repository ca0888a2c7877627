#!/usr/bin/env bash
# Regenerates every number and figure of docs/reproduction.md (release build).
# Run from the repository root: bash docs/reproduce.sh
set -euo pipefail
cargo build --release -q
T=target/release/tdfilter
mkdir -p docs/data
for f in 1 2; do
  # the paper's example: one seed per case in the paper's layout, then 100 seeds
  $T simulate examples/paper-fig$f.toml --plot docs/paper-fig$f.svg -o /dev/null
  $T compare examples/paper-fig$f.toml --runs 100 --filters paper -o docs/data/paper-fig$f.csv --plot docs/data/paper-fig$f-rmse.svg > docs/data/paper-fig$f.txt
  $T compare examples/paper-fig$f.toml --runs 10 --filters paper,pf --particles 1000 -o docs/data/paper-fig$f-pf.csv > docs/data/paper-fig$f-pf.txt
done
for s in consistent-h1 two-parameters known-linear; do
  $T compare examples/$s.toml --runs 100 --particles 1000 -o docs/data/$s.csv --plot docs/data/$s-rmse.svg > docs/data/$s.txt
done
# particle filter convergence as the particle count grows (consistent-h1, 20 runs)
for p in 100 300 1000 3000 10000; do
  $T compare examples/consistent-h1.toml --runs 20 --filters ekf,pf --particles $p > docs/data/pf-convergence-$p.txt
done
