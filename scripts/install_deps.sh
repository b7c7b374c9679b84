#!/usr/bin/env bash
# Installs every Debian package circlecal needs to build, test and run its benchmarks.
# Idempotent: packages already present are skipped, and apt is only touched when
# something is missing. Run as root on Debian 12 (bookworm).
#   scripts/install_deps.sh          build + test dependencies, mrcal's tools (the mrcal
#                                    cross-checks) and chromium (opens report.html in a
#                                    headless browser), so that every test runs on a new machine
#   scripts/install_deps.sh --extra  also clang (fuzzing, the clang ordering run)
set -euo pipefail

pkgs=(
  build-essential cmake ninja-build pkg-config
  libopencv-dev libceres-dev libeigen3-dev libmrcal-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev libcli11-dev nlohmann-json3-dev
  libjpeg-dev libdeflate-dev python3-opencv
  libcairo2-dev poppler-utils librsvg2-bin
  pybind11-dev python3-dev python3-numpy python3-pytest
  mrcal python3-mrcal chromium
)
if [[ "${1:-}" == "--extra" ]]; then
  pkgs+=(clang libclang-rt-14-dev)
fi

missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install_deps: all ${#pkgs[@]} packages present"
  exit 0
fi

echo "install_deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
