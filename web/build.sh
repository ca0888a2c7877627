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
wasm-bindgen --target web --out-dir web/pkg "${CARGO_TARGET_DIR:-target}"/wasm32-unknown-unknown/release-lto/tdfilter_wasm.wasm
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
const files = { fig1: "paper-fig1.toml", fig2: "paper-fig2.toml", consistent: "consistent-h1.toml", deadtime: "dead-time.toml" };
const text = Object.fromEntries(Object.entries(files).map(([k, f]) => [k, fs.readFileSync("examples/" + f, "utf8")]));
fs.writeFileSync("web/pkg/presets.js", "// Written by web/build.sh from examples/*.toml: the presets of the page.\nexport const PRESET_FILES = " + JSON.stringify(files) + ";\nexport const PRESET_TEXT = " + JSON.stringify(text) + ";\n");
'
# Precompressed copies of the built files, for web/server.mjs (web/serve.sh) or any server
# that sends `F.br` / `F.gz` for `F` (server.mjs compresses the page's own sources as it
# sends them, so an edited source is never served from a stale copy); and the module's
# size, for the loading bar (a compressed body arrives decompressed: Content-Length is not it).
node -e '
const fs = require("fs"), zlib = require("zlib");
const wasm = fs.readFileSync("web/pkg/tdfilter_wasm_bg.wasm");
fs.writeFileSync("web/pkg/module.js", "// Written by web/build.sh: the size of tdfilter_wasm_bg.wasm, for the loading bar.\nexport const MODULE_BYTES = " + wasm.length + ";\n");
for (const f of ["tdfilter_wasm_bg.wasm", "tdfilter_wasm.js", "presets.js", "module.js"]) {
  const raw = fs.readFileSync("web/pkg/" + f);
  fs.writeFileSync("web/pkg/" + f + ".br", zlib.brotliCompressSync(raw, { params: { [zlib.constants.BROTLI_PARAM_QUALITY]: 11, [zlib.constants.BROTLI_PARAM_SIZE_HINT]: raw.length } }));
  fs.writeFileSync("web/pkg/" + f + ".gz", zlib.gzipSync(raw, { level: 9 }));
}
'
echo "served: $(wc -c <"$wasm") bytes, $(wc -c <"$wasm.gz") gzipped, $(wc -c <"$wasm.br") brotli ($wasm)"
