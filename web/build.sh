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
# the shipped module is a release: link-time optimised, one codegen unit, no debug info
cargo build --profile release-lto --target wasm32-unknown-unknown -p tdfilter-wasm
wasm-bindgen --target web --out-dir web/pkg target/wasm32-unknown-unknown/release-lto/tdfilter_wasm.wasm
# wasm-opt from npm's binaryen (web/package.json pins it; Debian's is years older): no name
# section or producers in the shipped module. Not its -O3 (docs/benchmarks.md, "The page as
# a visitor meets it"): the same gzipped size within 0.4 % and the same speed once compiled,
# but its inlining made the hot functions so large that V8's optimising compile of them took
# 1-1.5 s of CPU beside a visitor's first inputs (40-200 ms without it), and it took 7 minutes.
[ -x web/node_modules/.bin/wasm-opt ] || (cd web && npm ci --no-audit --no-fund)
wasm=web/pkg/tdfilter_wasm_bg.wasm
web/node_modules/.bin/wasm-opt --strip-debug --strip-producers "$wasm" -o "$wasm.opt"
mv "$wasm.opt" "$wasm"
# The page's presets are the example files themselves, embedded at build time.
node -e '
const fs = require("fs");
const files = { fig1: "paper-fig1.toml", fig2: "paper-fig2.toml", consistent: "consistent-h1.toml" };
const text = Object.fromEntries(Object.entries(files).map(([k, f]) => [k, fs.readFileSync("examples/" + f, "utf8")]));
fs.writeFileSync("web/pkg/presets.js", "// Written by web/build.sh from examples/*.toml: the presets of the page.\nexport const PRESET_FILES = " + JSON.stringify(files) + ";\nexport const PRESET_TEXT = " + JSON.stringify(text) + ";\n");
'
echo "served: $(wc -c <"$wasm") bytes, $(gzip -9c "$wasm" | wc -c) gzipped ($wasm)"
