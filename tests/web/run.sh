#!/bin/sh
# The WebAssembly module under Node and the demo page in headless Chromium, by Node's test
# runner (make test), or their benchmark figures (make bench). playwright-core comes from the
# committed lock file into tests/web/node_modules when missing; the browser is Debian's chromium.
# usage: sh tests/web/run.sh BUILD_DIR [bench]     (BUILD_DIR/wasm and BUILD_DIR/web built)
set -eu
here=$(dirname "$0")
build=${1:-build}
if [ ! -d "$here/node_modules/playwright-core" ]; then
    echo "tests/web: npm ci (playwright-core)" >&2
    npm ci --prefix "$here" --no-audit --no-fund --loglevel=error >&2
fi
if [ "${2:-}" = bench ]; then
    exec node "$here/bench.js" "$build"
fi
PARTFIT_BUILD=$build PARTFIT_TOOL=${PARTFIT_TOOL:-$build/partfit} \
    exec node --test --test-concurrency=1 "$here/wasm_test.js" "$here/browser_test.js"
