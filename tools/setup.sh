#!/usr/bin/env bash
# Installs every Debian 12 package forkliftd needs to build, test and bench-test.
# Idempotent: packages already present are skipped by apt-get. Needs root (or sudo).
#   tools/setup.sh                 what building and testing on this machine needs
#   tools/setup.sh --cross-arm64   also the aarch64 cross toolchain, qemu-user and the :arm64
#                                  libraries (Debian multiarch) for the aarch64 preset
set -euo pipefail

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO=sudo; fi

cross_arm64=0
if [[ ${1:-} == "--cross-arm64" ]]; then cross_arm64=1; fi

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config clang clang-format clang-tidy cppcheck
  libclang-rt-14-dev
  # libraries
  libspdlog-dev libfmt-dev libeigen3-dev libtomlplusplus-dev libcli11-dev nlohmann-json3-dev
  libgpiod-dev libmodbus-dev libusb-1.0-0-dev libsystemd-dev
  libompl-dev libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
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
  if ! dpkg --print-foreign-architectures | grep -qx arm64; then
    $SUDO dpkg --add-architecture arm64
  fi
  packages+=(
    crossbuild-essential-arm64 qemu-user-static pkgconf:arm64
    libspdlog-dev:arm64 libfmt-dev:arm64 libtomlplusplus-dev:arm64 libgpiod-dev:arm64
    libmodbus-dev:arm64 libusb-1.0-0-dev:arm64 libsystemd-dev:arm64 libgtest-dev:arm64
    libgmock-dev:arm64 libglpk-dev:arm64
  )
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
