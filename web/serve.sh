#!/usr/bin/env bash
# Build the demo and serve it on http://127.0.0.1:8000/ (Ctrl-C to stop).
set -euo pipefail
cd "$(dirname "$0")"
bash build.sh
# web/server.mjs sends the module brotli- or gzip-compressed (the copies build.sh writes)
echo "open http://127.0.0.1:8000/"
exec node server.mjs 8000
