#!/usr/bin/env bash
# Every numeric option of every lvt subcommand and of every service has a documented range (docs/cli-triangulate.md,
# docs/calibration.md, docs/virtual-lab.md, docs/demo.md, docs/operations.md),
# checked when the
# command line is read: each value below is outside its option's range (or not a decimal
# number at all) and must be refused before the command runs, by a message that names the
# option, the value and the range: `--max-skew: 'nan' is not a number in (0, 1]; give ...`.
#
# The commands are given inputs that would fail at once if an option got through (a missing
# file, an empty lab config), so an accepted value shows as a run that ends without that
# message. Every run is bounded by `timeout`.
set -uo pipefail
lvt="$1"
bin="$(dirname "$lvt")"
program="$lvt"  # the program probe() runs; the services' probes at the end change it
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
: > "$work/empty.toml"
missing="$work/missing.txt"
failures=0
probes=0

# probe "COMMAND ARGS" OPTION VALUE...: each VALUE given to OPTION after the command's args.
probe() {
  local command="$1" option="$2"
  shift 2
  local value
  for value in "$@"; do
    probes=$((probes + 1))
    local rc=0
    # shellcheck disable=SC2086 # the command is a list of words
    timeout 20 "$program" $command "$option" $value > "$work/out" 2>&1 || rc=$?
    # A two-value option names whichever of its values is bad.
    local shown="(${value%% *}|${value##* })"
    if [ "$rc" -eq 0 ] || ! grep -Eq -- "^$option: '$shown' is not .* (in|with) " "$work/out"; then
      echo "FAIL $command $option $value: exit $rc"
      sed 's/^/    /' "$work/out" | head -5
      failures=$((failures + 1))
    fi
  done
}

probe "triangulate --cameras $missing --observations $missing --output $work/p.csv" --max-skew \
  nan inf -1 0 1e308
probe "calib internal --input $missing --output-dir $work/o" --unit nan -1 0 65536 0x10 1e3
probe "calib internal --input $missing --output-dir $work/o" --principal-point-su \
  "nan 2048" "2048 inf" "-1 2048" "5000 2048"
lvt_cmd="calib lvt --input $missing --output-dir $work/o"
probe "$lvt_cmd" --principal-distance-su nan inf 0 -1 1e308
probe "$lvt_cmd --principal-distance-su 7643" --principal-point-su "nan 2048" "2048 -5"
probe "$lvt_cmd --principal-distance-su 7643" --reference-placement -1 10000 nan 0x10
probe "$lvt_cmd --principal-distance-su 7643" --image-sigma-su nan inf -1 1e308
probe "$lvt_cmd --principal-distance-su 7643" --harmonic-cycles 0 65 nan 1e3
probe "$lvt_cmd --principal-distance-su 7643" --structure-distance \
  1,5,nan 1,5,-1 1,5,1e308 1,5,0 -1,5,0.3 200,5,0.3 1,1,0.3 1,5 1,5,0.3,7
sim="sim calibration-data --lab $work/empty.toml --out $work/c.txt"
probe "$sim" --seed -1 nan 1e3 18446744073709551616
probe "$sim" --frames 0 -1 nan 100001 0x10
demo="demo --lab $work/empty.toml"
probe "$demo" --duration nan inf -1 3601
probe "$demo" --domain -1 231 nan
probe "$demo" --metrics-base-port 0 65001 nan
probe "$demo" --seed -1 nan
probe "$demo" --calibration-frames 0 nan
probe "$demo" --static-frames 0 -1 nan
probe "$demo" --positions -1 1001 nan
up="up $work/empty.toml --dry-run"
probe "$up" --domain -1 233 nan 0x10
probe "$up" --grace-ms -1 nan 600001
probe "$up" --restart-delay-ms -1 nan 60001
probe "$up" --max-restarts -1 nan 1001
probe "status --config $work/empty.toml --wait 0" --domain -1 233 nan
probe "status --config $work/empty.toml" --wait nan inf -1 601

# Every service takes --domain and --instance (runtime::RunService); labsim also its own two.
for service in lvt-labsim lvt-camera-gateway lvt-mirror-controller lvt-tracker; do
  program="$bin/$service"
  probe "--config $work/empty.toml" --domain -1 233 nan 1e3 0x10
  probe "--config $work/empty.toml" --instance -1 65536 nan 1.5
done
program="$bin/lvt-labsim"
probe "--config $work/empty.toml" --duration-s nan inf -1 1e8
probe "--config $work/empty.toml" --seed -1 nan 1e3 18446744073709551616

if [ "$failures" -ne 0 ]; then
  echo "cli_options: $failures of $probes out-of-range option values not refused as documented"
  exit 1
fi
echo "cli_options: all $probes out-of-range option values refused, naming the option and range"
