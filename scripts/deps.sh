#!/usr/bin/env bash
# scripts/deps.sh: installs every Debian 12 package ibvr needs to build, test, bake and view.
# Idempotent; skips apt when everything is already installed. Needs root (or sudo).
set -euo pipefail
PKGS=(
  build-essential cmake ninja-build pkg-config clang lld libclang-rt-14-dev clang-format
  libzstd-dev libpng-dev libdeflate-dev zlib1g-dev nlohmann-json3-dev libcli11-dev libglm-dev libcgal-dev
  libgtest-dev libgmock-dev libbenchmark-dev libhwy-dev
  libgdcm-dev libgdcm-tools libblosc-dev liblz4-dev libexpat1-dev
  libegl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri libglfw3-dev libimgui-dev libstb-dev
  openmpi-bin libopenmpi-dev
  xvfb xauth teem-apps python3-numpy python3-pil
  python3-pydicom python3-vtk9 python3-zarr python3-numcodecs
)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "deps: all ${#PKGS[@]} packages present"
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
