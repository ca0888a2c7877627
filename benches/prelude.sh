# Sourced by the shell benches (fit.sh, throughput.sh) after their usage text, with their
# arguments: strict mode, the repository's root as the working directory, the binaries to
# run as the positional arguments (target/release-lto/tdfilter, built here, when none are
# given), and a scratch directory `$work` removed at exit.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -eq 0 ]; then
  cargo build --profile release-lto -q
  set -- target/release-lto/tdfilter
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
