#!/bin/sh
# partfit synth: files, determinism, options, errors; and the same corners from a WebAssembly
# build as from the native one (different C libraries, hence different sin/exp/pow).
set -u
tool=${PARTFIT_TOOL:-build/partfit}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$tool" synth --n 4 --seed 3 --width 200 --height 150 --out "$tmp/a" > "$tmp/log" || fail "synth failed"
grep -q "^4 scenes" "$tmp/log" || fail "no summary: $(cat "$tmp/log")"
for i in 0 1 2 3; do [ -s "$tmp/a/scene_0000$i.png" ] || fail "scene $i missing"; done
[ "$(grep -c "<image file='scene_" "$tmp/a/annotations.xml")" = 4 ] || fail "annotations.xml lacks images"
grep -q "width='200' height='150'" "$tmp/a/annotations.xml" || fail "image size not recorded"

# The same seed makes the same files; another seed other scenes.
"$tool" synth --n 4 --seed 3 --width 200 --height 150 --out "$tmp/b" > /dev/null || fail "second run"
for f in scene_00000.png scene_00003.png annotations.xml; do
    cmp -s "$tmp/a/$f" "$tmp/b/$f" || fail "$f differs between runs of one seed"
done
"$tool" synth --n 1 --seed 4 --width 200 --height 150 --out "$tmp/c" > /dev/null || fail "third run"
cmp -s "$tmp/a/scene_00000.png" "$tmp/c/scene_00000.png" && fail "seeds 3 and 4 made the same scene"

# Integer coordinates for dlib; options; a sheet.
"$tool" synth --n 2 --seed 5 --width 200 --height 150 --integer --no blur,jpeg --p-impossible 0.5 \
    --sheet "$tmp/sheet.png" --out "$tmp/d" > /dev/null || fail "options"
grep "<part " "$tmp/d/annotations.xml" | grep -q "\." && fail "--integer wrote a decimal point"
[ -s "$tmp/sheet.png" ] || fail "no sheet"

# Errors: usage errors exit 2, bad parameters 1, both with a message.
for args in "--n 0 --seed 1 --out $tmp/e" "--n 2 --seed 1" "--n 2 --seed 1 --out $tmp/e --no bogus" \
            "--n 2 --seed -1 --out $tmp/e" "--n 2 --seed 1 --out $tmp/e --width" \
            "--n 2 --seed 1 --out $tmp/e --frobnicate 3"; do
    "$tool" synth $args > /dev/null 2> "$tmp/err"
    [ $? = 2 ] || fail "synth $args: exit status not 2"
    [ -s "$tmp/err" ] || fail "synth $args: no message"
done
"$tool" synth --n 1 --seed 1 --out "$tmp/e" --p-empty 2 > /dev/null 2> "$tmp/err"
[ $? = 1 ] || fail "an out-of-range parameter should exit 1"
grep -q "out of range" "$tmp/err" || fail "no reason given: $(cat "$tmp/err")"
"$tool" synth --help | grep -q "annotations.xml" || fail "--help"

# Native and WebAssembly builds agree on every corner and flag.
core="src/synth.c src/status.c src/image.c src/annotations.c src/json.c"
if command -v emcc > /dev/null 2>&1 && command -v node > /dev/null 2>&1; then
    ${CC:-cc} -std=c11 -O2 -ffp-contract=off -Iinclude -Isrc $core tests/cli/synth_corners.c -lm \
        -o "$tmp/corners" || fail "native corners build"
    # SINGLE_FILE: emscripten 3.1.6 would fetch() a separate .wasm, which node 20 cannot from a path
    NODE_PATH=${NODE_PATH:-/usr/share/nodejs} emcc -std=c11 -O2 -ffp-contract=off -sSINGLE_FILE=1 -Iinclude \
        -Isrc $core tests/cli/synth_corners.c -o "$tmp/corners.js" 2> "$tmp/emcc.log" || fail "emcc: $(tail -5 "$tmp/emcc.log")"
    "$tmp/corners" > "$tmp/native.txt" || fail "native corners run"
    node "$tmp/corners.js" > "$tmp/wasm.txt" 2> "$tmp/node.log" || fail "wasm corners run: $(tail -c 400 "$tmp/node.log")"
    [ "$(wc -l < "$tmp/native.txt")" -gt 100 ] || fail "too few corners printed"
    cmp -s "$tmp/native.txt" "$tmp/wasm.txt" || fail "WebAssembly corners differ: $(diff "$tmp/native.txt" "$tmp/wasm.txt" | head -4)"
    echo "synth: $(grep -vc scene "$tmp/native.txt") corners identical natively and in WebAssembly"
else
    echo "synth: emcc or node missing, WebAssembly comparison not run"
fi
echo "synth: ok"
