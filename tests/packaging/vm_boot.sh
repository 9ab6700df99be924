#!/usr/bin/env bash
# Boots the Debian package in a real Debian 12 guest and checks it as systemd runs it (issue 12):
# builds the package with cpack, makes a guest root with mmdebstrap (systemd as PID 1, the
# package's Depends and jq baked in: the guest has no network), installs the .deb with dpkg as
# an operator would, points the unit at the packaged sim.toml with a drop-in, writes the root to
# an ext4 image and boots it with qemu-system-x86_64 (no KVM needed). Inside, guest_check.sh
# checks Type=notify readiness, the operator group, the watchdog restart, the controlled stop
# and the journal's priorities, and prints its results on the serial console, which this script
# reads back. Exit 0 only when every check passed; 77 (skipped) without root.
# Usage: vm_boot.sh BUILD_DIR VERSION
set -euo pipefail
build=$1
version=$2
here=$(cd "$(dirname "$0")" && pwd)
fail() { echo "vm_boot: $*" >&2; exit 1; }
if [[ $(id -u) != 0 ]]; then
  echo "vm_boot: skipped: needs root (mmdebstrap's root mode and the guest's files)"
  exit 77
fi
for tool in cpack mmdebstrap qemu-system-x86_64 mke2fs dpkg-deb; do
  command -v "$tool" > /dev/null || fail "$tool not found (tools/setup.sh installs it)"
done
work=$(mktemp -d "${TMPDIR:-/tmp}/forklift-vm.XXXXXX")
# FORKLIFT_VM_KEEP=1 keeps the folder (the disk image, the serial log) for a look afterwards.
if [[ ${FORKLIFT_VM_KEEP:-0} == 1 ]]; then
  echo "vm_boot: keeping $work"
else
  trap 'rm -rf "$work"' EXIT
fi
chmod 755 "$work" # apt's download user reads the guest's lists below it
t0=$SECONDS

cpack --config "$build/CPackConfig.cmake" -B "$work/out" > "$work/cpack.log" 2>&1 ||
  { cat "$work/cpack.log"; fail "cpack failed"; }
deb=$work/out/forkliftd_${version}_amd64.deb
[[ -f $deb ]] || fail "no $deb"

# The package's Depends by name (dpkg resolves the versions when it installs the .deb).
depends=$(dpkg-deb -f "$deb" Depends | tr ',' '\n' | sed 's/|.*//; s/(.*)//; s/ //g' |
  grep -v '^$' | paste -sd, -)
cp "$deb" "$here/vm/guest_check.sh" "$here/vm/forklift-vmcheck.service" "$work/"
# The single-quoted hooks are mmdebstrap's shell snippets: "$1" there is the guest's root.
# shellcheck disable=SC2016
mmdebstrap --variant=apt --mode=root \
  --include="systemd-sysv,udev,linux-image-amd64,initramfs-tools,jq,$depends" \
  --customize-hook="copy-in $work/$(basename "$deb") /tmp" \
  --customize-hook="chroot \"\$1\" dpkg -i /tmp/$(basename "$deb")" \
  --customize-hook="upload $work/guest_check.sh /usr/local/bin/forklift-guest-check" \
  --customize-hook='chmod 755 "$1/usr/local/bin/forklift-guest-check"' \
  --customize-hook="upload $work/forklift-vmcheck.service /etc/systemd/system/forklift-vmcheck.service" \
  --customize-hook='chroot "$1" systemctl enable forklift-vmcheck.service' \
  --customize-hook='chroot "$1" systemctl mask serial-getty@ttyS0.service' \
  --customize-hook='mkdir -p "$1/etc/systemd/system/forkliftd.service.d"' \
  --customize-hook='printf "[Service]\nExecStart=\nExecStart=/usr/bin/forkliftd --config /usr/share/forkliftd/config/sim.toml --record /var/lib/forkliftd/rec\n" > "$1/etc/systemd/system/forkliftd.service.d/sim.conf"' \
  --customize-hook='chroot "$1" useradd -m -G forkliftd op' \
  --customize-hook='chroot "$1" useradd -m other' \
  --customize-hook='echo forklift-vm > "$1/etc/hostname"' \
  --customize-hook='echo "/dev/vda / ext4 rw 0 1" > "$1/etc/fstab"' \
  bookworm "$work/rootfs" > "$work/mmdebstrap.log" 2>&1 ||
  { tail -40 "$work/mmdebstrap.log"; fail "mmdebstrap failed"; }
grep -E "Creating (user|group)|Created symlink .*forkliftd" "$work/mmdebstrap.log" || true
# Debian's kernel package installs one kernel and its initramfs (the symlinks point at them).
cp "$work/rootfs/boot/$(readlink "$work/rootfs/vmlinuz" | xargs basename)" "$work/vmlinuz"
cp "$work/rootfs/boot/$(readlink "$work/rootfs/initrd.img" | xargs basename)" "$work/initrd.img"
mke2fs -q -t ext4 -d "$work/rootfs" "$work/disk.img" 2G
rm -rf "$work/rootfs"
t1=$SECONDS
echo "guest image: $((t1 - t0)) s (package, mmdebstrap, ext4)"

# No network, no reboot: the guest powers itself off after its checks; a hang ends at the timeout.
timeout 600 qemu-system-x86_64 -m 1536 -smp 2 -display none -no-reboot -nic none \
  -serial "file:$work/serial.log" -monitor none \
  -kernel "$work/vmlinuz" -initrd "$work/initrd.img" \
  -drive "file=$work/disk.img,format=raw,if=virtio" \
  -append "root=/dev/vda rw console=ttyS0 quiet" || echo "vm_boot: qemu exit $?"
echo "guest boot and checks: $((SECONDS - t1)) s"
tr -d '\r' < "$work/serial.log" | grep -a "VMCHECK" || true
summary=$(tr -d '\r' < "$work/serial.log" | grep -a "^VMCHECK summary:" || true)
[[ -n $summary ]] || { tail -c 3000 "$work/serial.log"; fail "the guest printed no summary"; }
[[ $summary == *" 0 failed" ]] || fail "$summary"
[[ $summary != "VMCHECK summary: 0 passed"* ]] || fail "no check ran"
echo "vm_boot: all checks passed"
