#!/usr/bin/env bash
# End-to-end check of `lvt triangulate` on the fixture in data/cli-triangulate:
# every good point within 1e-6 m of the truth, the bad ones reported and not written,
# and a malformed cameras file refused with exit code 2 and the key named.
set -euo pipefail
lvt="$1"
data="$2"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

"$lvt" triangulate --cameras "$data/cams.json" --observations "$data/obs.csv" \
  --output "$work/points.csv" 2> "$work/stderr"
cat "$work/stderr"

head -1 "$work/points.csv" | grep -qx 'frame,marker,x,y,z,skew,n_rays'
[ "$(tail -n +2 "$work/points.csv" | wc -l)" -eq 12 ] || { echo "expected 12 points"; exit 1; }
grep -q '^9,' "$work/points.csv" && { echo "a bad point was written"; exit 1; }
grep -q '12 points written, 3 not triangulated' "$work/stderr"

# Join on frame,marker and compare coordinates.
awk -F, 'NR == FNR { if (FNR > 1) t[$1 "," $2] = $3 " " $4 " " $5; next }
         FNR > 1 {
           split(t[$1 "," $2], x, " ")
           d = ($3 - x[1])^2 + ($4 - x[2])^2 + ($5 - x[3])^2
           if (!($1 "," $2 in t) || d > 1e-12) { print "mismatch at " $1 "," $2; bad = 1 }
           if ($7 < 2) { print "n_rays < 2 at " $1 "," $2; bad = 1 }
         }
         END { exit bad }' "$data/truth.csv" "$work/points.csv"

# A cameras file without "d" is refused, naming the key.
sed 's/"d": 7643, //' "$data/cams.json" > "$work/bad.json"
set +e
"$lvt" triangulate --cameras "$work/bad.json" --observations "$data/obs.csv" \
  --output "$work/p2.csv" 2> "$work/stderr2"
rc=$?
set -e
[ "$rc" -eq 2 ] || { echo "expected exit code 2, got $rc"; exit 1; }
grep -q 'missing key "d"' "$work/stderr2"
echo "cli_triangulate: ok"
