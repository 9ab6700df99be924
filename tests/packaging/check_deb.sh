#!/usr/bin/env bash
# Builds the Debian package from a configured build tree with cpack and checks it: its name, the
# files it installs, the conffile, the Depends that dpkg-shlibdeps found, maintainer scripts that
# never start the daemon, and lintian with no errors or warnings (each info-level tag left is
# explained in docs/operations.md). The package's simulated configuration also runs: the
# installed forkliftd, on the installed sim.toml and its scenario, a short loop.
# Usage: check_deb.sh BUILD_DIR VERSION ARCH
set -euo pipefail
build=$1
version=$2
arch=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "check_deb: $*" >&2; exit 1; }

cpack --config "$build/CPackConfig.cmake" -B "$work/out" > "$work/cpack.log" 2>&1 ||
  { cat "$work/cpack.log"; fail "cpack failed"; }
deb="$work/out/forkliftd_${version}_${arch}.deb"
[[ -f $deb ]] || { ls "$work/out"; fail "no $deb"; }
echo "package: $(basename "$deb"), $(stat -c %s "$deb") bytes"

# The files a vehicle PC needs, where systemd, udev and the operator look for them.
dpkg-deb -c "$deb" | awk '{print $6}' | sed 's|^\./|/|' > "$work/files"
for f in /usr/bin/forkliftd /usr/bin/forkliftctl \
  /usr/lib/systemd/system/forkliftd.service /usr/lib/sysusers.d/forkliftd.conf \
  /usr/lib/tmpfiles.d/forkliftd.conf /usr/lib/udev/rules.d/60-forklift-sensors.rules \
  /usr/lib/systemd/network/80-forklift-can0.network /etc/forkliftd/forkliftd.toml \
  /usr/share/forkliftd/config/sim.toml /usr/share/forkliftd/config/scenarios/ground_epal.toml \
  /usr/share/doc/forkliftd/README.md /usr/share/doc/forkliftd/docs/operations.md \
  /usr/share/doc/forkliftd/copyright /usr/share/doc/forkliftd/changelog.gz \
  /usr/share/man/man8/forkliftd.8.gz /usr/share/man/man1/forkliftctl.1.gz; do
  grep -qx "$f" "$work/files" || fail "missing $f"
done

# An operator's edits of the configuration survive upgrades.
dpkg-deb -e "$deb" "$work/control"
[[ $(cat "$work/control/conffiles") == "/etc/forkliftd/forkliftd.toml" ]] ||
  fail "conffiles: $(cat "$work/control/conffiles")"

# Depends from the shared libraries the binaries link (dpkg-shlibdeps), and systemd.
depends=$(dpkg-deb -f "$deb" Depends)
echo "Depends: $depends"
for lib in libc6 libstdc++6 libspdlog libfmt libgpiod2 libmodbus5 libusb-1.0-0 libsystemd0 \
  libompl libtomlplusplus3 systemd; do
  grep -q "\\b$lib" <<< "$depends" || fail "Depends lacks $lib"
done
[[ $(dpkg-deb -f "$deb" Architecture) == "$arch" ]] || fail "architecture"

# Installing or upgrading never starts the controller (motion is the operator's step).
if grep -nE '(systemctl|deb-systemd-invoke)[^#]*\b(start|restart|try-restart)\b' \
  "$work/control/postinst" "$work/control/prerm" "$work/control/postrm"; then
  fail "a maintainer script starts the service"
fi
grep -q 'systemd-sysusers forkliftd.conf' "$work/control/postinst" || fail "postinst: no user"

out=$(lintian --fail-on error,warning "$deb" 2>&1) || { echo "$out"; fail "lintian"; }
if grep -E '^[EW]:' <<< "$out"; then fail "lintian errors or warnings"; fi
echo "lintian: no errors, no warnings"

# The packaged daemon on the packaged simulated configuration: sim.toml finds its scenario
# relative to itself, in /usr/share/forkliftd/config.
dpkg-deb -x "$deb" "$work/root"
if [[ $arch == "$(dpkg --print-architecture)" ]]; then
  FORKLIFTD_SOCKET="$work/forkliftd.sock" "$work/root/usr/bin/forkliftd" --config "$work/root/usr/share/forkliftd/config/sim.toml" \
    --run-for 1s --stats-json "$work/stats.json" > "$work/run.log" 2>&1 ||
    { tail -20 "$work/run.log"; fail "the packaged forkliftd on sim.toml"; }
  grep -q '"cycles"' "$work/stats.json" || fail "no loop statistics"
  echo "the packaged forkliftd ran 1 s on the packaged sim.toml"
fi
