#!/usr/bin/env bash
# Installs every Debian package spikeservo needs. Idempotent and non-interactive: packages that are
# already installed are skipped, so a second run costs one dpkg query.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  # DDS: Fast DDS 2.9 runtime + headers, its IDL code generator (Java) and CLI tools (shm clean,
  # discovery server). fastrtps' CMake config needs OpenSSL.
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools default-jre-headless libssl-dev
  # DDS-Security keystores (deploy/security/make-certs.sh)
  openssl
  # maths, physics, vision
  libeigen3-dev libbullet-dev libopencv-dev libopencv-contrib-dev
  # CLI, logging, config, JSON
  libcli11-dev libspdlog-dev libyaml-cpp-dev nlohmann-json3-dev
  # CRC-32 of published weights
  zlib1g-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # the SNN exported as C for the Crazyflie's STM32F405: cross compiler, its C library, and the
  # emulator the MCU test runs it in (docs/onboard.md)
  gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
  # scripts: process control, JSON in shell, network namespaces
  procps psmisc iproute2 python3
  # the evaluation report's figures
  python3-matplotlib python3-numpy
  # the Python module (build/python/spikeservo): pybind11 for Debian's python3, oneTBB for its
  # vector environments' threads; pytest runs its tests; PyTorch and PyYAML for examples/python
  pybind11-dev python3-pybind11 python3-dev libtbb-dev python3-pytest python3-torch python3-yaml
  # the live viewer (services/viewer): websocketpp on standalone asio, for the Foxglove WebSocket
  # protocol
  libwebsocketpp-dev libasio-dev
  # interop_test: another vendor's DDS (Eclipse Cyclone DDS's C API and its idlc) against the
  # services (docs/interop.md)
  cyclonedds-dev cyclonedds-tools
)
# Node.js and npm run the viewer's test client (tests/viewer_client, Foxglove's own protocol
# client). Taken from Debian only where no node/npm is on the PATH: a machine may carry Node.js
# from another archive, whose package conflicts with Debian's npm.
command -v node >/dev/null || packages+=(nodejs)
command -v npm >/dev/null || packages+=(npm)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
else
  echo "setup: installing ${#missing[@]} packages: ${missing[*]}"
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "setup: need root or sudo to install packages" >&2; exit 1; }
    sudo_cmd=(sudo)
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
  echo "setup: packages done"
fi

# The viewer's test client, exactly as its committed lockfile pins it (npm registry). Skipped when
# node_modules already matches the lockfile.
client=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/tests/viewer_client
if [ ! -f "$client/node_modules/.package-lock.json" ] ||
   [ "$client/package-lock.json" -nt "$client/node_modules/.package-lock.json" ]; then
  echo "setup: npm ci in tests/viewer_client"
  # Only viewer_test needs it; it then fails with a message naming this step.
  (cd "$client" && npm ci --no-audit --no-fund --loglevel=error) ||
    echo "setup: WARNING: npm ci in tests/viewer_client failed; viewer_test will fail until it succeeds" >&2
fi
echo "setup: done"
