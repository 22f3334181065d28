#!/usr/bin/env bash
# `lvt install --root DIR` into an empty folder (issue 16, docs/operations.md "systemd"): the
# tree holds the binaries, units, profiles, docs and example config; no placeholder is left;
# every unit passes `systemd-analyze verify` with nothing on its stderr (bad values there only
# warn, and a warning is a defect); the example config passes `lvt check-config`.
set -euo pipefail
lvt="$1"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
root="$work/root"
fail() { echo "FAIL: $*"; exit 1; }

"$lvt" install --root "$root" > "$work/install.log" || { cat "$work/install.log"; fail "lvt install"; }
cat "$work/install.log"
for f in usr/local/bin/lvt usr/local/bin/lvt-tracker usr/local/bin/lvt-camera-gateway \
         etc/systemd/system/lvt.target etc/systemd/system/lvt-camera-gateway@.service \
         etc/systemd/system/lvt-mirror-controller@.service etc/lvt/lab.toml \
         etc/lvt/cyclonedds/loopback.xml etc/lvt/cyclonedds/lan.xml etc/sysusers.d/lvt.conf \
         usr/local/share/doc/lvt/operations.md; do
  [ -e "$root/$f" ] || fail "$f not installed"
done
[ -x "$root/usr/local/bin/lvt-tracker" ] || fail "lvt-tracker is not executable"
if grep -l '@BINDIR@\|@CONFDIR@\|@DOCDIR@' "$root"/etc/systemd/system/*; then
  fail "a placeholder was left in the units above"
fi
grep -q '^ExecStart=/usr/local/bin/lvt-camera-gateway --config /etc/lvt/lab.toml --instance %i$' \
  "$root/etc/systemd/system/lvt-camera-gateway@.service" || fail "gateway ExecStart"

# The target system has systemd's own units (sysinit.target, network-online.target, ...):
# the root gets this machine's, as a package's files would meet them.
systemd_units="$(pkg-config --variable=systemdsystemunitdir systemd 2>/dev/null || echo /usr/lib/systemd/system)"
[ -d "$systemd_units" ] || systemd_units=/lib/systemd/system
mkdir -p "$root/usr/lib/systemd"
cp -r "$systemd_units" "$root/usr/lib/systemd/system"
for unit in lvt.target lvt-tracker.service lvt-recorder.service lvt-labsim.service \
            lvt-camera-gateway@1.service lvt-mirror-controller@1.service; do
  if ! systemd-analyze verify --root="$root" "$unit" > "$work/verify.out" 2>&1; then
    cat "$work/verify.out"; fail "systemd-analyze verify $unit"
  fi
  if [ -s "$work/verify.out" ]; then
    cat "$work/verify.out"; fail "systemd-analyze verify $unit printed warnings"
  fi
  echo "ok   verify $unit"
done

"$lvt" check-config "$root/etc/lvt/lab.toml" --bin-dir "$root/usr/local/bin" ||
  fail "the installed example config does not pass lvt check-config"

# A second install keeps the lab's own config.
echo "# the lab's own edit" >> "$root/etc/lvt/lab.toml"
"$lvt" install --root "$root" > "$work/again.log"
grep -q "kept /etc/lvt/lab.toml" "$work/again.log" || fail "a second install replaced lab.toml"
tail -1 "$root/etc/lvt/lab.toml" | grep -q "the lab's own edit" || fail "lab.toml changed"
# Paths on the target must be absolute; the message says so and nothing is installed.
if "$lvt" install --root "$work/other" --prefix usr/local > "$work/rel.log" 2>&1; then
  fail "a relative --prefix was accepted"
fi
grep -q -- "--prefix 'usr/local' must be an absolute path" "$work/rel.log" || fail "message"
[ ! -e "$work/other" ] || fail "a refused install wrote files"
if "$lvt" install --root "$work/other" --prefix /../../escaped > "$work/up.log" 2>&1; then
  fail "a --prefix climbing out of --root was accepted"
fi
[ ! -e "$work/other" ] || fail "a refused install wrote files"
grep -q '^internal_calibration = "/var/lib/lvt/calib/unit1-internal.json"' "$root/etc/lvt/lab.toml" ||
  fail "the example config's calibration files are not in the state directory"
echo "install: ok"
