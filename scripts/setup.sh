#!/usr/bin/env bash
# Installs what is missing (Debian 12 packages), configures and builds (Release).
# Usage: scripts/setup.sh [BUILD_DIR]   (default: build)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"
pkgs=(build-essential cmake pkg-config libeigen3-dev libsundials-dev libboost-math-dev libnlopt-cxx-dev libceres-dev
      libyaml-cpp-dev nlohmann-json3-dev libpagmo-dev libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev gnuplot-nox zlib1g-dev chromium
      liborocos-kdl-dev liburdfdom-dev liburdfdom-headers-dev)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
mkdir -p "$build"
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release > "$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
cmake --build "$build" -j"$(nproc)"
