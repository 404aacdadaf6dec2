#!/usr/bin/env bash
# Installs every Debian 12 package safetrack needs to build, test and run. Idempotent: apt-get
# skips what is already installed. Must run as root (or through sudo).
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive

packages=(
  build-essential cmake ninja-build pkg-config git
  clang clang-format libclang-rt-14-dev          # fuzzers (libFuzzer), formatting
  libeigen3-dev libpcl-dev liburdfdom-dev libnanoflann-dev libassimp-dev
  libexpat1-dev                                  # URDF nesting check before urdfdom
  cyclonedds-dev cyclonedds-tools
  libspdlog-dev libfmt-dev libyaml-cpp-dev libcli11-dev libsystemd-dev systemd nlohmann-json3-dev
  librsvg2-bin                                   # demo picture as PNG as well as SVG
  libfreenect-dev libfreenect-bin
  libgtest-dev libgmock-dev libbenchmark-dev libboost-dev
  qemu-system-x86 busybox-static can-utils        # the CAN test boots a real kernel with vcan
  librosbag-storage-dev unzip                    # safetrack-replay/-eval read ROS 1 bags (no ROS runtime)
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
