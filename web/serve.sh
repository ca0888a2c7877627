#!/usr/bin/env bash
# Build the demo and serve it on http://127.0.0.1:8000/ (Ctrl-C to stop).
set -euo pipefail
cd "$(dirname "$0")"
bash build.sh
echo "open http://127.0.0.1:8000/"
exec python3 -m http.server 8000 --bind 127.0.0.1
