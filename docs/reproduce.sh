#!/usr/bin/env bash
# Regenerates every number and figure of docs/reproduction.md (release build, ~10 min
# on 2 cores). Run from the repository root: bash docs/reproduce.sh
set -euo pipefail
cargo build --release -q
T=target/release/tdfilter
mkdir -p docs/data
for f in 1 2; do
  # one seed per case in the paper's layout: the paper's filter and the closure variant
  $T simulate examples/paper-fig$f.toml --plot docs/paper-fig$f.svg -o - >/dev/null
  $T simulate examples/paper-fig$f.toml --estimator gaussian-closure --plot docs/paper-fig$f-closure.svg -o - >/dev/null
  # 100 seeds: the paper's filter, the closure variant, and the hypothesis of held P(t,t-h)
  $T compare examples/paper-fig$f.toml --runs 100 --filters paper,gaussian-closure,paper-held-ptd \
    -o docs/data/paper-fig$f.csv --plot docs/data/paper-fig$f-rmse.svg > docs/data/paper-fig$f.txt
  # the particle filter on the paper's (inconsistent) prior, 10 seeds
  $T compare examples/paper-fig$f.toml --runs 10 --filters paper,pf --particles 1000 > docs/data/paper-fig$f-pf.txt
done
for s in consistent-h1 two-parameters known-linear; do
  $T compare examples/$s.toml --runs 100 --filters paper,gaussian-closure,ekf,pf --particles 1000 \
    -o docs/data/$s.csv --plot docs/data/$s-rmse.svg > docs/data/$s.txt
done
# particle filter convergence as the particle count grows (consistent-h1, 20 runs)
for p in 100 300 1000 3000 10000; do
  $T compare examples/consistent-h1.toml --runs 20 --filters ekf,pf --particles $p > docs/data/pf-convergence-$p.txt
done
