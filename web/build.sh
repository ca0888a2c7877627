#!/usr/bin/env bash
# Build the browser demo: the wasm crate, then the JS bindings into web/pkg.
# Installs the wasm target and wasm-bindgen-cli (the version pinned in Cargo.lock) if missing.
set -euo pipefail
cd "$(dirname "$0")/.."
rustup target add wasm32-unknown-unknown >/dev/null 2>&1 || rustup target add wasm32-unknown-unknown
want=$(awk '/^name = "wasm-bindgen"$/{getline; gsub(/version = |"/, ""); print; exit}' Cargo.lock)
[ -n "$want" ] || { echo "wasm-bindgen not found in Cargo.lock"; exit 1; }
have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
if [ "$have" != "$want" ]; then
  echo "installing wasm-bindgen-cli $want (found: ${have:-none})"
  cargo install wasm-bindgen-cli --version "$want"
fi
# no debug info in the shipped module (the native release profile keeps it for profiling)
CARGO_PROFILE_RELEASE_DEBUG=0 cargo build --release --target wasm32-unknown-unknown -p tdfilter-wasm
wasm-bindgen --target web --out-dir web/pkg target/wasm32-unknown-unknown/release/tdfilter_wasm.wasm
ls -l web/pkg/*.wasm
