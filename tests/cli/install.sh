#!/bin/sh
# What a user linking from C gets: make install into a staging root, then the README's example
# (tests/example.c) built with pkg-config against the installed header and libraries, static and
# shared, finds the demo scene's cube the way the command-line tool does.
set -eu
tool=${PARTFIT_TOOL:-build/partfit}
build=$(dirname "$tool")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cc=${CC:-cc}
# The build tree's own flags (make check-tests passes them), so that install remakes nothing.
opt=${PARTFIT_OPT:--O3 -g}
sanitize=${PARTFIT_SANITIZE:-}

# The default prefix, for the same reason.
make -s BUILD="$build" OPT="$opt" SANITIZE="$sanitize" DESTDIR="$tmp/root" install > /dev/null
usr="$tmp/root/usr/local"
test -f "$usr/include/partfit.h"
test -x "$usr/bin/partfit"
pc="$usr/lib/pkgconfig"
test -f "$pc/partfit.pc"
# The staging root stands in for /: pkg-config puts it before the paths it gives.
flags() { PKG_CONFIG_PATH="$pc" PKG_CONFIG_SYSROOT_DIR="$tmp/root" pkg-config "$@" partfit; }
flags --cflags | grep -q -- "-I$usr/include"

# Static: the library and what it needs (Libs.private).
"$cc" -std=c11 $sanitize $(flags --cflags) -o "$tmp/example_static" tests/example.c \
  "$usr/lib/libpartfit.a" $(flags --libs --static | sed 's/-lpartfit//')
"$tmp/example_static" models/cube.pfd > "$tmp/static.txt"
# Shared, found through the staging root.
"$cc" -std=c11 $sanitize $(flags --cflags) -o "$tmp/example_shared" tests/example.c $(flags --libs)
LD_LIBRARY_PATH="$usr/lib" "$tmp/example_shared" models/cube.pfd > "$tmp/shared.txt"
cmp -s "$tmp/static.txt" "$tmp/shared.txt" || { sed 's/ in [0-9]* ms//' "$tmp/static.txt" > "$tmp/a";
  sed 's/ in [0-9]* ms//' "$tmp/shared.txt" > "$tmp/b"; cmp "$tmp/a" "$tmp/b"; }

# The demo scene's cube: one, 6 corners seen and the seventh predicted, as partfit detect says.
grep -q '^1 objects in' "$tmp/static.txt"
test "$(grep -c '^  corner' "$tmp/static.txt")" -eq 7
test "$(grep -c '(predicted: not seen)' "$tmp/static.txt")" -eq 1
grep -q '^frame 0: 1 cube, whole, in' "$tmp/static.txt"
grep -q '^frame 1: 1 cube, followed, in' "$tmp/static.txt"
"$tool" synth --n 1 --seed 23 --out "$tmp" > /dev/null
"$tool" detect --json "$tmp/scene_00000.png" > "$tmp/cli.json"
ours=$(sed -n 's/^cube: score \([0-9.]*\),.*/\1/p' "$tmp/static.txt")
theirs=$(sed -n 's/.*"score": \([0-9.]*\),.*/\1/p' "$tmp/cli.json")
awk -v a="$ours" -v b="$theirs" 'BEGIN { d = a - b; exit !(a > 0 && d < 0.006 && d > -0.006) }'

# The installed tool's default model: where it looks once installed (PREFIX/share/partfit).
cmp models/cube.pfd "$usr/share/partfit/cube.pfd"
grep -q '/usr/local/share/partfit' "$usr/bin/partfit"

# A missing model is an error with the library's own words, not a crash.
if "$tmp/example_static" /nonexistent.pfd 2> "$tmp/err.txt"; then exit 1; fi
grep -q 'nonexistent.pfd: ' "$tmp/err.txt"
echo "cli install: ok"
