#!/bin/sh
# partfit detect from the command line: the demo scene's cube, the JSON layout, the options
# that decide what is reported, and errors.
set -eu
tool=${PARTFIT_TOOL:-build/partfit}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# The demo's scene (seed 23): one Rubik cube, cut by the top edge, 6 of its 7 corners in view.
"$tool" synth --n 1 --seed 23 --out "$tmp" > /dev/null
scene="$tmp/scene_00000.png"
"$tool" detect --json --overlay "$tmp/overlay.png" "$scene" > "$tmp/out.json"
grep -q '"detections": \[{"model": "cube"' "$tmp/out.json"
grep -q '"observed": \[true, true, true, true, true, true, false\]' "$tmp/out.json"
grep -q '"timing_ms": {"features": ' "$tmp/out.json"
test -s "$tmp/overlay.png"
# One object, reported because its camera is rigid (above the default bar of 0.9).
test "$(grep -o '"model": "cube"' "$tmp/out.json" | wc -l)" -eq 1
rigidity=$(sed -n 's/.*"rigidity": \([0-9.]*\).*/\1/p' "$tmp/out.json")
awk -v r="$rigidity" 'BEGIN { exit !(r >= 0.9 && r <= 1) }'
score=$(sed -n 's/.*"score": \([0-9.]*\),.*/\1/p' "$tmp/out.json")

# A bar above its rigidity reports nothing; the search's own bar set as high as well.
"$tool" detect --json --min-rigidity 0.999 "$scene" | grep -q '"detections": \[\]'
"$tool" detect --json --min-rigidity 0.999 --search-rigidity 0.999 "$scene" | grep -q '"detections": \[\]'

# Refinement moves the corners, not the score or what was found.
"$tool" detect --json --refine-radius 0 "$scene" > "$tmp/raw.json"
grep -q "\"score\": $score," "$tmp/raw.json"
grep -q '"observed": \[true, true, true, true, true, true, false\]' "$tmp/raw.json"
pts() { sed -n 's/.*"points": \(\[\[[^]]*\]\(, \[[^]]*\]\)*\]\).*/\1/p' "$1"; }
test "$(pts "$tmp/out.json")" != "$(pts "$tmp/raw.json")"

# Three seed members: the same cube found (a wider search can only score it as well or better).
"$tool" detect --json --seed-members 3 "$scene" | grep -q '"observed": \[true, true, true, true, true, true, false\]'

# Levels on threads: the same JSON, timing aside.
"$tool" detect --json --threads 3 "$scene" | sed 's/"timing_ms".*//' > "$tmp/threads.txt"
sed 's/"timing_ms".*//' "$tmp/out.json" | cmp - "$tmp/threads.txt"

# A work limit too small for the search: an error that says so, nothing on stdout.
if "$tool" detect --json --max-search-fits 10 "$scene" > "$tmp/lim.out" 2> "$tmp/lim.err"; then exit 1; fi
grep -q "work limit" "$tmp/lim.err"
test ! -s "$tmp/lim.out"

# Two images: one JSON object a line.
"$tool" detect --json --quiet "$scene" "$scene" > "$tmp/two.json"
test "$(wc -l < "$tmp/two.json")" -eq 2

# A window: the cube's quarter finds it, the opposite one nothing; a video of the same frame
# twice (--track): the first line as alone, the second the cube again, looked for near it.
"$tool" detect --json --window 300,0,340,240 "$scene" | grep -q '"model": "cube"'
"$tool" detect --json --window 0,240,300,240 "$scene" | grep -q '"detections": \[\]'
"$tool" detect --json --quiet --track "$scene" "$scene" > "$tmp/track.json"
head -n 1 "$tmp/track.json" | sed 's/"timing_ms".*//' > "$tmp/track1.txt"
sed 's/"timing_ms".*//' "$tmp/out.json" | cmp - "$tmp/track1.txt"
tail -n 1 "$tmp/track.json" | grep -q '"detections": \[{"model": "cube"'
# One level (--level): the demo scene's cube is found on its third, none beyond the last; a
# video with --spread, each whole look one level: the cube on the third frame, followed after.
"$tool" detect --json --level 3 "$scene" | grep -q '"model": "cube"'
"$tool" detect --json --level 2 "$scene" | grep -q '"detections": \[\]'
"$tool" detect --json --level 4 "$scene" | grep -q '"detections": \[\]'
"$tool" detect --json --quiet --track --spread "$scene" "$scene" "$scene" "$scene" > "$tmp/spread.json"
test "$(grep -c '"detections": \[\]' "$tmp/spread.json")" -eq 2
sed -n 3p "$tmp/spread.json" | sed 's/"timing_ms".*//' | cmp - "$tmp/track1.txt"
if "$tool" detect --spread "$scene" > /dev/null 2> "$tmp/spread.err"; then exit 1; fi
grep -q "spread is for --track" "$tmp/spread.err"
if "$tool" detect --level 1001 "$scene" > /dev/null 2> "$tmp/level.err"; then exit 1; fi
grep -q "out of range" "$tmp/level.err"
for bad in "--window 0,0,641,480" "--window 640,0,1,1"; do
    # shellcheck disable=SC2086
    if "$tool" detect --json $bad "$scene" > "$tmp/bad.out" 2> "$tmp/bad.err"; then
        echo "detect accepted $bad"; exit 1
    fi
    grep -q "out of range" "$tmp/bad.err"
done
if "$tool" detect --window 1,2,3 "$scene" > /dev/null 2> "$tmp/win.err"; then exit 1; fi
grep -q "X,Y,W,H" "$tmp/win.err"
if "$tool" detect --json --quiet --track --track-margin -1 "$scene" "$scene" > "$tmp/tm.out" 2> "$tmp/tm.err"; then
    echo "detect tracked with a negative margin"; exit 1
fi
grep -q "track-margin.*out of range" "$tmp/tm.err"
test ! -s "$tmp/tm.out" # refused before any frame

# Part types: with them off the cube is still found; a type SVM trained on a few scenes bundles
# and detects; what cannot type the cube's corners (the corner SVM) or bad training options are
# refused with a message.
"$tool" detect --json --no-types -K 12 "$scene" | grep -q '"model": "cube"'
"$tool" train-types --synth 3 --folds 0 --out "$tmp/types.model" 2> "$tmp/types.err"
grep -q "labelled 0" "$tmp/types.err"
"$tool" bundle --corner-svm models/corner.model --prefilter models/corner-prefilter.model \
    --prefilter-threshold -0.5 --threshold 10 --shape models/cube3d.shape \
    --types "$tmp/types.model" --type-margin 0.5 --out "$tmp/typed.pfd" > /dev/null
grep -q '^types 0.5$' "$tmp/typed.pfd"
"$tool" detect --json --model "$tmp/typed.pfd" "$scene" | grep -q '"timing_ms"'
if "$tool" bundle --corner-svm models/corner.model --shape models/cube3d.shape \
    --types models/corner.model --out "$tmp/wrong.pfd" > /dev/null 2> "$tmp/wrong.err"; then
    echo "bundle took the corner SVM as a type SVM"; exit 1
fi
grep -q "must agree" "$tmp/wrong.err"
test ! -e "$tmp/wrong.pfd"
if "$tool" train-types --folds 1 --out "$tmp/x.model" 2> "$tmp/folds.err"; then exit 1; fi
grep -q "folds" "$tmp/folds.err"

# Errors: a clear message and a non-zero exit, nothing on stdout.
for bad in "--refine-radius 0.5" "--refine-radius 100" "--seed-members 5" "--search-rigidity 2" \
           "--min-rigidity -1" "--threads 0" "--threads 65"; do
    # shellcheck disable=SC2086
    if "$tool" detect --json $bad "$scene" > "$tmp/bad.out" 2> "$tmp/bad.err"; then
        echo "detect accepted $bad"; exit 1
    fi
    grep -q "out of range" "$tmp/bad.err"
    test ! -s "$tmp/bad.out"
done
if "$tool" detect "$tmp/missing.png" > /dev/null 2> "$tmp/missing.err"; then
    echo "detect read a missing file"; exit 1
fi
grep -q "cannot read image" "$tmp/missing.err"
echo "cli detect: ok"
