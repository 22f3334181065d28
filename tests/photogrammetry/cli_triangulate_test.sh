#!/usr/bin/env bash
# End-to-end check of `lvt triangulate` on the fixture in data/cli-triangulate: every good
# point within 1e-6 m of the truth, the bad ones reported and not written; then one case per
# rule of docs/cli-triangulate.md "Ranges": a bad cameras file refused (exit 2) naming the file,
# the line and the key; a bad observation line refused with its file, line and field and its
# point not written (exit 3); a bad option refused naming it.
set -euo pipefail
lvt="$1"
data="$2"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
failures=0

set +e
"$lvt" triangulate --cameras "$data/cams.json" --observations "$data/obs.csv" \
  --output "$work/points.csv" 2> "$work/stderr"
rc=$?
set -e
cat "$work/stderr"

# Frame 9 holds a single ray (not triangulated), a NaN coordinate and an unknown camera (both
# bad lines: their points are refused, exit 3).
[ "$rc" -eq 3 ] || { echo "fixture: expected exit code 3, got $rc"; exit 1; }
head -1 "$work/points.csv" |
  grep -qx 'frame,marker,x,y,z,skew,n_rays,reprojection_rms,chi_square,dropped_cameras'
[ "$(tail -n +2 "$work/points.csv" | wc -l)" -eq 12 ] || { echo "expected 12 points"; exit 1; }
grep -q '^9,' "$work/points.csv" && { echo "a bad point was written"; exit 1; }
grep -q '12 points written, 1 not triangulated, 0 rays rejected, 2 points refused (2 bad lines)' \
  "$work/stderr"
grep -q "obs.csv:33:.*u must be a finite number" "$work/stderr"
grep -q "obs.csv:36:.*camera 'ghost' is not in the cameras file" "$work/stderr"

# Join on frame,marker and compare coordinates.
awk -F, 'NR == FNR { if (FNR > 1) t[$1 "," $2] = $3 " " $4 " " $5; next }
         FNR > 1 {
           split(t[$1 "," $2], x, " ")
           d = ($3 - x[1])^2 + ($4 - x[2])^2 + ($5 - x[3])^2
           if (!($1 "," $2 in t) || d > 1e-12) { print "mismatch at " $1 "," $2; bad = 1 }
           if ($7 < 2) { print "n_rays < 2 at " $1 "," $2; bad = 1 }
         }
         END { exit bad }' "$data/truth.csv" "$work/points.csv"

# The fixture without frame 9: every line used, exit 0.
grep -v '^9,' "$data/obs.csv" > "$work/good_obs.csv"
"$lvt" triangulate --cameras "$data/cams.json" --observations "$work/good_obs.csv" \
  --output "$work/good_points.csv" 2> "$work/good_stderr" ||
  { echo "clean observations: expected exit code 0"; cat "$work/good_stderr"; exit 1; }

# expect NAME RC PATTERN CAMS OBS [OPTIONS...]: the run exits with RC and stderr matches PATTERN
# (an extended regex naming the file and line, or the option). With RC 3 a point must be gone.
expect() {
  local name="$1" want="$2" pattern="$3" cams="$4" obs="$5"
  shift 5
  local got=0
  "$lvt" triangulate --cameras "$cams" --observations "$obs" --output "$work/out.csv" "$@" \
    > "$work/case_out" 2>&1 || got=$?
  if [ "$got" -ne "$want" ]; then
    echo "FAIL $name: exit code $got, expected $want"; sed 's/^/    /' "$work/case_out"
    failures=$((failures + 1)); return
  fi
  if ! grep -Eq -- "$pattern" "$work/case_out"; then
    echo "FAIL $name: stderr does not match /$pattern/"; sed 's/^/    /' "$work/case_out"
    failures=$((failures + 1)); return
  fi
  echo "ok   $name"
}

cams="$data/cams.json"
obs="$work/good_obs.csv"
# A cameras file with one camera line replaced (line 2: "left", 3: 2, 4: "norm").
camline() { sed "$1" "$cams" > "$work/$2.json"; echo "$work/$2.json"; }

printf '[]\n' > "$work/empty.json"
expect cams-empty-list 2 'empty.json:1: the list of cameras is empty' "$work/empty.json" "$obs"
expect cams-d-1e308 2 'd308.json:3: camera 1 \(id "2"\): "d": must be a number in \(0, 1e7\]' \
  "$(camline '3s/"d": 7643/"d": 1e308/' d308)" "$obs"
expect cams-d-out-of-range 2 'd2e7.json:3: camera 1 \(id "2"\): "d": must be a number in \(0, 1e7\]' \
  "$(camline '3s/"d": 7643/"d": 2e7/' d2e7)" "$obs"
expect cams-d-zero 2 'd0.json:3: .*"d": must be a number in \(0, 1e7\]' \
  "$(camline '3s/"d": 7643/"d": 0/' d0)" "$obs"
expect cams-up-1e308 2 'up.json:2: camera 0 \(id "left"\): "up": must be \[u_p, v_p\] with each in \[-1e7, 1e7\]' \
  "$(camline '2s/"up": \[2048, 2048\]/"up": [1e308, 2048]/' up)" "$obs"
expect cams-centre-1e308 2 'xoc.json:3: camera 1 \(id "2"\): "x_oc": must be \[x, y, z\] with each in \[-1000, 1000\] m' \
  "$(camline '3s/"x_oc": \[0, 0,/"x_oc": [1e308, 0,/' xoc)" "$obs"
expect cams-centre-2km 2 'xoc2.json:3: .*"x_oc": must be \[x, y, z\] with each in \[-1000, 1000\] m' \
  "$(camline '3s/"x_oc": \[0, 0,/"x_oc": [2000, 0,/' xoc2)" "$obs"
expect cams-empty-id 2 'id.json:2: camera 0: "id": must not be empty' \
  "$(camline '2s/"id": "left"/"id": ""/' id)" "$obs"
expect cams-duplicate-id 2 'dup.json:4: camera 2 \(id "2"\): "id": duplicate id \(camera on line 3 has it\)' \
  "$(camline '4s/"id": "norm"/"id": "2"/' dup)" "$obs"
expect cams-unknown-key 2 'key.json:2: camera 0 \(id "left"\): "x_0c": unknown key \(did you mean "x_oc"\?\)' \
  "$(camline '2s/"x_oc"/"x_0c"/' key)" "$obs"
expect cams-key-twice 2 'twice.json:3: camera 1: key "d" given twice' \
  "$(camline '3s/"d": 7643/"d": 7643, "d": 1/' twice)" "$obs"
expect cams-M-not-rotation 2 'rot.json:3: camera 1 \(id "2"\): "M": is not a rotation' \
  "$(camline '3s/\[0, 1, 0\]/[0, 0.9, 0]/' rot)" "$obs"
expect cams-M-1e308 2 'm308.json:3: camera 1 \(id "2"\): "M": must be 3 rows of 3 numbers in \[-1, 1\]' \
  "$(camline '3s/\[0, 1, 0\]/[0, 1e308, 0]/' m308)" "$obs"

# Observation lines: the good file with line 2 (frame 0 marker 1 camera left) changed or
# repeated. The point must be refused and not written; the other points are.
obsline() { sed "$1" "$obs" > "$work/$2.csv"; echo "$work/$2.csv"; }
expect_point_refused() {
  expect "$@"
  if grep -q '^0,1,' "$work/out.csv" 2> /dev/null; then
    echo "FAIL $1: the refused point 0,1 was written"; failures=$((failures + 1))
  fi
  [ "$(tail -n +2 "$work/out.csv" | wc -l)" -eq 11 ] ||
    { echo "FAIL $1: expected the 11 other points"; failures=$((failures + 1)); }
}
expect_point_refused obs-same-camera-twice 3 \
  "twice.csv:3:.*camera 'left' already observed frame 0 marker 1 on line 2" \
  "$cams" "$(obsline '2p' twice)"
expect_point_refused obs-conflicting 3 \
  "conflict.csv:3:.*camera 'left' already observed frame 0 marker 1 on line 2" \
  "$cams" "$(obsline '2{p;s/2601.839993/2590/}' conflict)"
expect obs-frame-minus-1 3 'fm1.csv:2:1: frame must be an integer in 0..1000000000000' \
  "$cams" "$(obsline '2s/^0,1,/-1,1,/' fm1)"
expect obs-frame-2p63 3 'fbig.csv:2:1: frame must be an integer in 0..1000000000000' \
  "$cams" "$(obsline '2s/^0,1,/9223372036854775807,1,/' fbig)"
expect obs-marker-minus-1 3 'mm1.csv:2:3: marker must be an integer in 0..2147483647' \
  "$cams" "$(obsline '2s/^0,1,/0,-1,/' mm1)"
expect obs-marker-2p63 3 'mbig.csv:2:3: marker must be an integer in 0..2147483647' \
  "$cams" "$(obsline '2s/^0,1,/0,9223372036854775807,/' mbig)"
expect_point_refused obs-extra-field 3 'extra.csv:2: expected 5 comma-separated fields, found 6' \
  "$cams" "$(obsline '2s/$/,7/' extra)"
expect_point_refused obs-u-not-a-number 3 "word.csv:2:10: u must be a finite number .*got 'abc'" \
  "$cams" "$(obsline '2s/2601.839993/abc/' word)"
expect_point_refused obs-u-nan 3 "nan.csv:2:10: u must be a finite number .*got 'nan'" \
  "$cams" "$(obsline '2s/2601.839993/nan/' nan)"
expect_point_refused obs-v-inf 3 "inf.csv:2:22: v must be a finite number .*got 'inf'" \
  "$cams" "$(obsline '2s/,2048$/,inf/' inf)"
expect_point_refused obs-u-1e308 3 "u308.csv:2:10: u must be a finite number in \[-1e7, 1e7\]" \
  "$cams" "$(obsline '2s/2601.839993/1e308/' u308)"
expect_point_refused obs-u-off-detector 3 \
  "uoff.csv:2:10: u = 99999 is 12.8.* principal distances from the principal point of camera 'left'" \
  "$cams" "$(obsline '2s/2601.839993/99999/' uoff)"

# The weight and sigma columns: a bad value refuses its point, naming the column's range.
with_column() { # NAME COLUMN VALUE-OF-LINE-2: the good file with a sixth column, 1 elsewhere
  awk -F, -v c="$2" -v v="$3" 'NR == 1 { print $0 "," c; next }
    /^#/ || NF == 0 { print; next } { print $0 "," (NR == 2 ? v : 1) }' "$obs" > "$work/$1.csv"
  echo "$work/$1.csv"
}
expect_point_refused obs-weight-zero 3 "w0.csv:2:.*weight must be a number in \(0, 1e12\]" \
  "$cams" "$(with_column w0 weight 0)"
expect_point_refused obs-weight-nan 3 "wnan.csv:2:.*weight must be a number in \(0, 1e12\]" \
  "$cams" "$(with_column wnan weight nan)"
expect_point_refused obs-sigma-negative 3 "sneg.csv:2:.*sigma must be a number in \(0, 1e7\]" \
  "$cams" "$(with_column sneg sigma -0.5)"
expect obs-header-unknown-column 2 "hdr.csv:1: header must be frame,marker,camera,u,v \(optionally followed by ,weight or ,sigma\)" \
  "$cams" "$(with_column hdr conf 1)"
expect obs-sigma-and-image-sigma 2 "has a sigma column.*leave out --image-sigma" \
  "$cams" "$(with_column sboth sigma 1)" --image-sigma 1
expect obs-sigma-and-max-skew 2 "has a sigma column.*leave out --max-skew" \
  "$cams" "$(with_column sskew sigma 1)" --max-skew 0.01
expect image-sigma-with-max-skew 108 "--max-skew excludes --image-sigma" \
  "$cams" "$obs" --image-sigma 1 --max-skew 0.01

# OpenCV cameras: unsupported distortion terms and a K that is not upper triangular.
printf '[{"id": 1, "K": [[800, 0, 320], [0, 800, 240], [0, 0, 1]],\n  "dist": [0, 0, 0, 0, 0, 0, 0, 0], "rvec": [0, 0, 0], "tvec": [0, 0, 2]}]\n' \
  > "$work/cv8.json"
expect cams-opencv-rational 2 'cv8.json:2: camera 0 \(id "1"\): "dist": must be \[k1, k2, p1, p2\]' \
  "$work/cv8.json" "$obs"
printf '[{"id": 1, "K": [[800, 0, 320], [5, 800, 240], [0, 0, 1]],\n  "dist": [0, 0, 0, 0], "rvec": [0, 0, 0], "tvec": [0, 0, 2]}]\n' \
  > "$work/cvk.json"
expect cams-opencv-K 2 'cvk.json:1: camera 0 \(id "1"\): "K": must be \[\[fx, s, cx\], \[0, fy, cy\], \[0, 0, 1\]\]' \
  "$work/cvk.json" "$obs"
printf '[{"id": 1, "K": [[800, 0, 320], [0, 800, 240], [0, 0, 1]], "x_oc": [0, 0, 0],\n  "dist": [0, 0, 0, 0], "rvec": [0, 0, 0], "tvec": [0, 0, 2]}]\n' \
  > "$work/cvmix.json"
expect cams-opencv-mixed 2 'cvmix.json:1: camera 0 \(id "1"\): "x_oc": unknown key.*an OpenCV camera' \
  "$work/cvmix.json" "$obs"

# Options: every value outside (0, 1] is refused, naming the option.
for bad in nan -1 0 inf 1e308; do
  expect "max-skew-$bad" 105 "--max-skew: '$bad' is not a number in \(0, 1\]" \
    "$cams" "$obs" --max-skew "$bad"
done

for bad in nan 0 0.7; do
  expect "gate-p-$bad" 105 "--gate-p: '$bad' is not a number in \(0, 0.5\]" "$cams" "$obs" --image-sigma 1 --gate-p "$bad"
done
expect gate-p-without-noise 2 "--gate-p is the noise gate's and needs the image noise" \
  "$cams" "$obs" --gate-p 0.01
expect min-rays-1 105 "--min-rays-after-rejection" "$cams" "$obs" --min-rays-after-rejection 1

[ "$failures" -eq 0 ] || { echo "cli_triangulate: $failures case(s) failed"; exit 1; }
echo "cli_triangulate: ok"
