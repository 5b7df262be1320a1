#!/bin/sh
# partfit masks / partfit features from the command line.
set -eu
tool=${PARTFIT_TOOL:-build/partfit}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

"$tool" masks --out "$tmp/masks.png" >/dev/null
test -s "$tmp/masks.png"

# The mask sheet is itself an image with structure: use it as the input.
"$tool" features "$tmp/masks.png" --at 120,80 > "$tmp/fast.txt"
"$tool" features "$tmp/masks.png" --at 120,80 --reference > "$tmp/ref.txt"
test "$(wc -l < "$tmp/fast.txt")" -eq 277
awk 'NR==FNR { r[FNR] = $1; n2 += $1 * $1; next }
     { d = $1 - r[FNR]; if (d < 0) d = -d; if (d > m) m = d }
     END { if (m > 1e-4 || n2 < 0.9999 || n2 > 1.0001) { print "mismatch", m, n2; exit 1 } }' \
    "$tmp/ref.txt" "$tmp/fast.txt"
test "$("$tool" features "$tmp/masks.png" --at 10,10 --kind magnitude --directions 36 --bands 7 --rings 0 | wc -l)" -eq 252

# Bad input: a clear message and a non-zero exit.
if "$tool" features "$tmp/masks.png" --at 100000,5 2>"$tmp/err"; then exit 1; fi
grep -q "out of range" "$tmp/err"
if "$tool" features "$tmp/missing.png" --at 1,1 2>"$tmp/err"; then exit 1; fi
grep -q "cannot read" "$tmp/err"
if "$tool" features "$tmp/masks.png" --at 1,1 --patch 50 2>"$tmp/err"; then exit 1; fi
if "$tool" features "$tmp/masks.png" 2>/dev/null; then exit 1; fi
echo "cli features: ok"
