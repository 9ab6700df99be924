#!/usr/bin/env bash
# Installs every Debian 12 package forkliftd needs to build, test and bench-test.
# Idempotent: packages already present are skipped by apt-get. Needs root (or sudo).
#   tools/setup.sh                 what building and testing on this machine needs
#   tools/setup.sh --cross-arm64   also the aarch64 cross toolchain, qemu (user and system) and
#                                  an arm64 root with the libraries, for the aarch64 preset
#   tools/setup.sh --cross-arm64-packages
#                                  the same packages, not the root (tools/dev test makes the
#                                  root in the background while it builds)
set -euo pipefail

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO=sudo; fi

cross_arm64=0
arm64_root=0
case "${1:-}" in
  --cross-arm64) cross_arm64=1 arm64_root=1 ;;
  --cross-arm64-packages) cross_arm64=1 ;;
  "") ;;
  *) echo "setup: unknown option $1" >&2; exit 2 ;;
esac

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config clang clang-format clang-tidy cppcheck
  libclang-rt-14-dev
  # libraries
  libspdlog-dev libfmt-dev libeigen3-dev libtomlplusplus-dev libcli11-dev nlohmann-json3-dev
  libgpiod-dev libmodbus-dev libusb-1.0-0-dev libsystemd-dev
  libompl-dev libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
  zlib1g-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev libglpk-dev
  # SocketCAN tests inside User-Mode Linux, and the DBC cross-check
  user-mode-linux kmod iproute2 can-utils python3-canmatrix
  # Modbus interoperability test (pymodbus 3.0 imports serial_asyncio even for TCP)
  python3-pymodbus python3-serial-asyncio
  # coverage of src/safety
  gcovr
  # systemd unit verification
  systemd
  # the Debian package: dpkg-shlibdeps for its Depends, lintian to check it
  dpkg-dev lintian
  # the package booted in a Debian 12 guest: its root made with mmdebstrap, an ext4 image, qemu
  mmdebstrap e2fsprogs qemu-system-x86
)

if ((cross_arm64)); then
  packages+=(crossbuild-essential-arm64 qemu-user-static qemu-system-arm mmdebstrap cpio)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "setup: all ${#packages[@]} packages present"
else
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The arm64 root the aarch64 preset compiles against and its emulated tests run from
# (toolchain/aarch64-linux-gnu.cmake): Debian 12 arm64 packages extracted, not installed, so
# nothing of the host's changes (libompl-dev and libompl16 are not multi-arch co-installable).
# The kernel and busybox are for the arm64 test guest. Made again when the list changes.
if ((arm64_root)); then
  sysroot=${FORKLIFT_ARM64_SYSROOT:-/var/cache/forklift/arm64-sysroot}
  arm64_packages=libc6-dev,libstdc++-12-dev,libspdlog-dev,libfmt-dev,libeigen3-dev
  arm64_packages+=,libtomlplusplus-dev,libcli11-dev,nlohmann-json3-dev,libgpiod-dev,libmodbus-dev
  arm64_packages+=,libusb-1.0-0-dev,libsystemd-dev,libompl-dev,libboost-serialization-dev
  arm64_packages+=,libboost-filesystem-dev,libboost-system-dev,libgtest-dev,libgmock-dev
  arm64_packages+=,libglpk-dev,zlib1g-dev,linux-image-arm64,busybox-static
  # The stamp names the layout too: a root without the dpkg database below is made again.
  stamp="$arm64_packages;dpkg-db"
  if [[ $(cat "$sysroot/.forklift-packages" 2> /dev/null) != "$stamp" ]]; then
    echo "setup: extracting the arm64 root $sysroot"
    $SUDO rm -rf "$sysroot.new"
    $SUDO mkdir -p "$(dirname "$sysroot")"
    $SUDO mmdebstrap --quiet --variant=extract --mode=root --architectures=arm64 \
      --skip=cleanup/apt/cache --include="$arm64_packages" bookworm "$sysroot.new"
    # Extracted, not installed: the root has no dpkg status. The arm64 package's Depends
    # (dpkg-shlibdeps) need one; it is written from the .deb files, which then go.
    $SUDO python3 "$(dirname "$0")/sysroot_dpkg_db.py" --debs "$sysroot.new/var/cache/apt/archives" \
      --prefix "$sysroot" --admindir "$sysroot.new/.forklift-dpkg"
    $SUDO find "$sysroot.new/var/cache/apt/archives" -name '*.deb' -delete
    echo "$stamp" | $SUDO tee "$sysroot.new/.forklift-packages" > /dev/null
    $SUDO rm -rf "$sysroot"
    $SUDO mv "$sysroot.new" "$sysroot"
  else
    echo "setup: arm64 root $sysroot up to date"
  fi
fi
