#!/bin/sh
# partfit train-shape and partfit fit from the command line.
set -eu
tool=${PARTFIT_TOOL:-build/partfit}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Training: synthetic scenes only (fast), both kinds of model; the files load (fit uses them).
"$tool" train-shape --synth 60 --seed 3 --dim 2 --out "$tmp/c2.shape" > "$tmp/train.txt"
"$tool" train-shape --synth 60 --seed 3 --dim 3 --out "$tmp/c3.shape" >> "$tmp/train.txt"
grep -q "2D model of 7 points" "$tmp/train.txt"
grep -q "3D model of 7 points" "$tmp/train.txt"
head -1 "$tmp/c2.shape" | grep -qx "partfit-shape 1"
# Scenes of stronger perspective (--focal) fit an affine camera worse: larger variances, so a
# smaller missing-point penalty mu. Bad ranges are refused.
"$tool" train-shape --synth 60 --seed 3 --dim 3 --focal 0.5,1 --out "$tmp/c3f.shape" > /dev/null
mu() { sed -n 's/^missing_penalty //p' "$1"; }
awk -v a="$(mu "$tmp/c3f.shape")" -v b="$(mu "$tmp/c3.shape")" 'BEGIN { exit !(a < b) }'
for bad in 0.4,2 3,2 1 1,60; do
    if "$tool" train-shape --synth 5 --dim 3 --focal "$bad" --out "$tmp/x.shape" 2>"$tmp/err"; then exit 1; fi
    grep -q "focal" "$tmp/err"
done

# A cube's 7 corners (front vertex, then the outline counter-clockwise on screen), shifted
# and scaled, among clutter: fit finds exactly them, with every model.
awk 'BEGIN {
    srand(5); pi = atan2(0, -1)
    printf "{\"candidates\": [[300, 200, 1.2]"
    for (k = 0; k < 6; k++) {
        a = pi / 6 - k * pi / 3; r = 60 + (k % 2) * 4
        printf ", [%.3f, %.3f, %.2f]", 300 + r * cos(a), 200 + r * sin(a) * 0.9, 1 + k / 10
    }
    for (i = 0; i < 12; i++) printf ", [%.1f, %.1f, %.2f]", 640 * rand(), 480 * rand(), rand() - 0.8
    print "]}"
}' > "$tmp/cands.json"
for model in models/cube2d.shape models/cube3d.shape "$tmp/c2.shape" "$tmp/c3.shape"; do
    "$tool" fit --shape "$model" --json < "$tmp/cands.json" > "$tmp/out.json"
    grep -q '"detections": \[{"model": "cube"' "$tmp/out.json"
    grep -q '"observed": \[true, true, true, true, true, true, true\]' "$tmp/out.json"
    grep -q '"timing_ms"' "$tmp/out.json"
    # The front vertex is the candidate in the middle (whichever way the outline is read).
    grep -q '"points": \[\[300.00, 200.00\]' "$tmp/out.json"
done
# The brute force agrees on a small input (8 candidates: timing aside, the same output).
awk '{ n = split($0, p, "], ");
    out = p[1]; for (i = 2; i <= 8; i++) out = out "], " p[i]; print out "]]}" }' \
    "$tmp/cands.json" > "$tmp/small.json"
"$tool" fit --shape models/cube2d.shape --json < "$tmp/small.json" | sed 's/"timing_ms".*//' > "$tmp/fast.txt"
"$tool" fit --shape models/cube2d.shape --json --exhaustive --in "$tmp/small.json" |
    sed 's/"timing_ms".*//' > "$tmp/brute.txt"
cmp "$tmp/fast.txt" "$tmp/brute.txt"
# The search's restrictions: with the corners farther apart than the extent allowed the full
# cube is not found, within it it is; the brute force agrees under a seed limit; bad values fail.
"$tool" fit --shape models/cube3d.shape --json --max-extent 200 < "$tmp/cands.json" |
    grep -q '"observed": \[true, true, true, true, true, true, true\]'
if "$tool" fit --shape models/cube3d.shape --json --max-extent 50 < "$tmp/cands.json" |
    grep -q '"observed": \[true, true, true, true, true, true, true\]'; then exit 1; fi
# Rigidity: the cube seen nearly along its diagonal passes 0.8; squashed to 0.4 of its height,
# the same corners are a flat box's, found without the bar and not as 7 corners with it.
"$tool" fit --shape models/cube3d.shape --json --min-rigidity 0.8 < "$tmp/cands.json" |
    grep -q '"observed": \[true, true, true, true, true, true, true\]'
awk '{ s = $0; out = ""
    while (match(s, /\[[0-9.]+, [0-9.]+, /)) {
        t = substr(s, RSTART + 1, RLENGTH - 3); split(t, xy, ", ")
        out = out substr(s, 1, RSTART - 1) sprintf("[%s, %.3f, ", xy[1], 200 + (xy[2] - 200) * 0.4)
        s = substr(s, RSTART + RLENGTH)
    }
    print out s }' "$tmp/cands.json" > "$tmp/flat.json"
"$tool" fit --shape models/cube3d.shape --json < "$tmp/flat.json" |
    grep -q '"observed": \[true, true, true, true, true, true, true\]'
if "$tool" fit --shape models/cube3d.shape --json --min-rigidity 0.8 < "$tmp/flat.json" |
    grep -q '"observed": \[true, true, true, true, true, true, true\]'; then exit 1; fi
if "$tool" fit --shape models/cube2d.shape --min-rigidity 0.8 < "$tmp/cands.json" 2>"$tmp/err"; then exit 1; fi
grep -q "3D cube model" "$tmp/err"
if "$tool" fit --shape models/cube3d.shape --min-rigidity 1.5 < "$tmp/cands.json" 2>/dev/null; then exit 1; fi
for limit in 3 5; do
    "$tool" fit --shape models/cube2d.shape --json --seed-candidates $limit --threshold -1000 \
        < "$tmp/small.json" | sed 's/"timing_ms".*//' > "$tmp/fast.txt"
    "$tool" fit --shape models/cube2d.shape --json --seed-candidates $limit --threshold -1000 \
        --exhaustive < "$tmp/small.json" | sed 's/"timing_ms".*//' > "$tmp/brute.txt"
    cmp "$tmp/fast.txt" "$tmp/brute.txt"
done
# Deepening changes the work, not the result.
for model in models/cube2d.shape models/cube3d.shape; do
    "$tool" fit --shape $model --json < "$tmp/cands.json" | sed 's/"timing_ms".*//' > "$tmp/a.txt"
    "$tool" fit --shape $model --json --deepening 0 < "$tmp/cands.json" | sed 's/"timing_ms".*//' > "$tmp/b.txt"
    cmp "$tmp/a.txt" "$tmp/b.txt"
done
if "$tool" fit --shape models/cube2d.shape --deepening 65 < "$tmp/cands.json" 2>/dev/null; then exit 1; fi
# A work limit: too small, a clear error; large enough, the same output.
if "$tool" fit --shape models/cube3d.shape --max-fits 3 < "$tmp/cands.json" 2>"$tmp/err"; then exit 1; fi
grep -q "work limit" "$tmp/err"
"$tool" fit --shape models/cube3d.shape --json --max-fits 1e12 < "$tmp/cands.json" | sed 's/"timing_ms".*//' > "$tmp/b.txt"
"$tool" fit --shape models/cube3d.shape --json < "$tmp/cands.json" | sed 's/"timing_ms".*//' | cmp - "$tmp/b.txt"
if "$tool" fit --shape models/cube2d.shape --max-extent 0 < "$tmp/cands.json" 2>/dev/null; then exit 1; fi
if "$tool" fit --shape models/cube2d.shape --max-scale x < "$tmp/cands.json" 2>/dev/null; then exit 1; fi
# Human-readable output, a type column, an empty list.
"$tool" fit --shape models/cube2d.shape --max-objects 1 < "$tmp/cands.json" | grep -q "1 detection"
echo '{"candidates": [[1, 2, 0.5, 0], [3, 4, 0.5, -1]]}' |
    "$tool" fit --shape models/cube2d.shape --json | grep -q '"detections": \[\]'
echo '{"candidates": []}' | "$tool" fit --shape models/cube2d.shape | grep -q "0 detections"

# Bad input: a clear message and a non-zero exit.
if echo '{"candidates": [[1, 2]]}' | "$tool" fit --shape models/cube2d.shape 2>"$tmp/err"; then exit 1; fi
grep -q "candidate 0" "$tmp/err"
if echo '{"candidates": [[1, 2, 3, 0.5]]}' | "$tool" fit --shape models/cube2d.shape 2>"$tmp/err"; then exit 1; fi
if echo '{"candidates": [[1, 2, "x"]]}' | "$tool" fit --shape models/cube2d.shape 2>"$tmp/err"; then exit 1; fi
if echo '[1, 2, 3' | "$tool" fit --shape models/cube2d.shape 2>"$tmp/err"; then exit 1; fi
grep -q "not JSON" "$tmp/err"
if echo '{"points": []}' | "$tool" fit --shape models/cube2d.shape 2>"$tmp/err"; then exit 1; fi
grep -q "expected" "$tmp/err"
if echo '{}' | "$tool" fit --shape "$tmp/missing.shape" 2>"$tmp/err"; then exit 1; fi
grep -q "could not be opened" "$tmp/err"
printf 'partfit-shape 2\n' > "$tmp/bad.shape"
if echo '{}' | "$tool" fit --shape "$tmp/bad.shape" 2>"$tmp/err"; then exit 1; fi
grep -q "malformed" "$tmp/err"
if "$tool" fit < "$tmp/cands.json" 2>/dev/null; then exit 1; fi
if "$tool" fit --shape models/cube2d.shape --threshold x < "$tmp/cands.json" 2>/dev/null; then exit 1; fi
if "$tool" train-shape --dim 4 --synth 5 --out "$tmp/x.shape" 2>/dev/null; then exit 1; fi
if "$tool" train-shape --dim 2 --data "$tmp/missing.xml" --out "$tmp/x.shape" 2>"$tmp/err"; then exit 1; fi
grep -q "could not be opened" "$tmp/err"
echo "cli shape: ok"
