#!/usr/bin/env bash
# Installs, from Debian 12 packages, everything the build, the tests and the demo need.
# Idempotent and non-interactive: runs `apt-get update` and `apt-get install` only when a
# package is missing. With --fuzz also the clang toolchain of `make fuzz` (libFuzzer, the
# sanitizer runtimes, clang's OpenMP).
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libopencv-dev libopencv-contrib-dev
  libeigen3-dev
  libembree-dev
  libassimp-dev
  libceres-dev
  libgtest-dev libgmock-dev
  nlohmann-json3-dev
  libcli11-dev
  libyaml-cpp-dev
)
if [ "${1:-}" = "--fuzz" ]; then
  packages+=(clang libclang-rt-14-dev libfuzzer-14-dev libomp-14-dev)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
