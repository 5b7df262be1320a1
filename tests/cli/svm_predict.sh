#!/bin/sh
# partfit svm-predict against Debian's /usr/bin/svm-predict: models from /usr/bin/svm-train on
# data made here; the output file, stdout, stderr and exit status must all be the same.
set -eu
tool=${PARTFIT_TOOL:-build/partfit}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Data: classes as blobs with scrambled labels, features missing at random, index 0 in some
# rows; a regression target; a one-class sample. awk's srand() makes it repeatable.
awk -v seed=11 'BEGIN {
    srand(seed); split("3 -1 7 2", label, " ")
    for (i = 0; i < 240; i++) {
        c = int(rand() * 4) + 1; line = label[c]
        if (rand() < 0.1) line = line " 0:" sprintf("%.4f", rand())
        for (j = 1; j <= 6; j++) if (rand() > 0.2)
            line = line " " j ":" sprintf("%.5g", cos(1.7 * c + 2.3 * j) + 0.7 * (rand() + rand() - 1))
        print line > (i < 160 ? "'"$tmp"'/multi.train" : "'"$tmp"'/multi.test")
        two = c <= 2 ? "+1" : "-1"; sub(/^[^ ]+/, two, line)
        print line > (i < 160 ? "'"$tmp"'/two.train" : "'"$tmp"'/two.test")
        y = 0; line = ""
        for (j = 1; j <= 5; j++) { v = rand() * 2 - 1; y += sin(3 * v + j); line = line " " j ":" sprintf("%.4f", v) }
        print sprintf("%.4f", y) line > (i < 160 ? "'"$tmp"'/reg.train" : "'"$tmp"'/reg.test")
    }
}'

same() { # options data model [stderr]: both tools, every output compared (stderr unless "no")
    opts=$1 data=$2 model=$3 check_stderr=${4:-yes}
    set +e
    /usr/bin/svm-predict $opts "$tmp/$data" "$model" "$tmp/ref.out" >"$tmp/ref.stdout" 2>"$tmp/ref.stderr"
    ref_rc=$?
    "$tool" svm-predict $opts "$tmp/$data" "$model" "$tmp/pf.out" >"$tmp/pf.stdout" 2>"$tmp/pf.stderr"
    pf_rc=$?
    set -e
    cmp "$tmp/ref.out" "$tmp/pf.out" || { echo "output differs: $opts $data $model"; exit 1; }
    cmp "$tmp/ref.stdout" "$tmp/pf.stdout" || { echo "stdout differs: $opts $data $model"; diff "$tmp/ref.stdout" "$tmp/pf.stdout"; exit 1; }
    if [ "$check_stderr" = yes ]; then
        cmp "$tmp/ref.stderr" "$tmp/pf.stderr" || { echo "stderr differs: $opts $data $model"; exit 1; }
    fi
    test "$ref_rc" = "$pf_rc" || { echo "exit status $ref_rc vs $pf_rc: $opts $data $model"; exit 1; }
}

n=0
for config in "two|-s 0 -t 2 -b 1" "two|-s 0 -t 0" "two|-s 1 -t 3 -b 1" "multi|-s 0 -t 2 -b 1" \
              "multi|-s 0 -t 1 -d 2 -b 1" "multi|-s 1 -t 0" "multi|-s 2 -t 2" "reg|-s 3 -t 2 -b 1" \
              "reg|-s 4 -t 1 -d 2" "reg|-s 3 -t 3"; do
    data=${config%%|*} train_opts=${config#*|}
    model="$tmp/m$n.model"
    /usr/bin/svm-train -q $train_opts "$tmp/$data.train" "$model" >/dev/null
    for opts in "" "-b 0" "-b 1" "-q" "-q -b 1" "-b 1 -q"; do
        same "$opts" "$data.test" "$model"
    done
    same "-b 1" "$data.train" "$model"
    n=$((n + 1))
done

# Refusals: unknown options, a bad -b, too few arguments, a malformed test line.
model="$tmp/m0.model"
same "-x 1" two.test "$model"
same "-b x" two.test "$model"
same "-b 1x" two.test "$model"
same "-b 99999999999999999999" two.test "$model"
same "-b 2" two.test "$model"
same "-bq 0" two.test "$model"
head -5 "$tmp/two.test" > "$tmp/bad.test"
echo "+1 2:0.5 1:0.25" >> "$tmp/bad.test"
tail -3 "$tmp/two.test" >> "$tmp/bad.test"
same "" bad.test "$model"
printf '+1 1:0.5\n\n-1 1:0.5\n' > "$tmp/empty_line.test"
same "" empty_line.test "$model"
printf 'x 1:1\n' > "$tmp/bad_label.test"
same "" bad_label.test "$model"
printf '+1 1:abc\n' > "$tmp/bad_value.test"
same "" bad_value.test "$model"
printf '+1 1:0.5 3:1e999\n-1 2:inf 4:nan\n' > "$tmp/odd_values.test"
same "" odd_values.test "$model"
printf '+1 1:0.5' > "$tmp/no_newline.test"
same "" no_newline.test "$model"
# A model libsvm cannot read: partfit adds the reason on a second stderr line.
same "" two.test "$tmp/missing.model" no
printf 'svm_type c_svc\nkernel_type rbf\n' > "$tmp/truncated.model"
same "" two.test "$tmp/truncated.model" no

# libsvm 3.37's one-class probabilities: Debian's tool cannot read the file, so compare it on
# the file without its marks line, then check 3.37's layout for -b 1 ("label normal outlier",
# then the label and the two probabilities, which add up to 1).
model337=$(dirname "$0")/../data/svm/one_class_3.37.model
awk 'BEGIN { srand(5); for (i = 0; i < 50; i++)
    printf "1 1:%.4f 2:%.4f 3:%.4f\n", 2.4 * rand() - 1.2, 2.4 * rand() - 1.2, 2 * rand() - 1 }' > "$tmp/oc.test"
grep -v '^prob_density_marks' "$model337" > "$tmp/oc324.model"
/usr/bin/svm-predict "$tmp/oc.test" "$tmp/oc324.model" "$tmp/ref.out" > "$tmp/ref.stdout"
"$tool" svm-predict "$tmp/oc.test" "$model337" "$tmp/pf.out" > "$tmp/pf.stdout"
cmp "$tmp/ref.out" "$tmp/pf.out"
grep -q "Model supports probability estimates, but disabled in prediction." "$tmp/pf.stdout"
"$tool" svm-predict -b 1 "$tmp/oc.test" "$model337" "$tmp/pf.out" > /dev/null
test "$(head -1 "$tmp/pf.out")" = "label normal outlier"
test "$(wc -l < "$tmp/pf.out")" -eq 51
tail -n +2 "$tmp/pf.out" | cut -d' ' -f1 > "$tmp/pf.labels"
cmp "$tmp/pf.labels" "$tmp/ref.out"
awk 'NR > 1 { s = $2 + $3; if (s < 0.999999 || s > 1.000001 || NF != 3) exit 1 }' "$tmp/pf.out"
test "$(tail -n +2 "$tmp/pf.out" | cut -d' ' -f2 | sort -u | wc -l)" -ge 4

set +e
"$tool" svm-predict "$tmp/two.test" "$model" >/dev/null 2>&1; test $? -eq 1 || exit 1
"$tool" svm-predict "$tmp/two.test" "$tmp/missing.model" "$tmp/o" >/dev/null 2>"$tmp/err"
test $? -eq 1 || exit 1
set -e
grep -q "can't open model file" "$tmp/err"
echo "cli svm-predict: ok ($n models)"
