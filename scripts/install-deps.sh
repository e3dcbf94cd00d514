#!/usr/bin/env bash
# Installs every Debian 12 package Pliant needs. The one list, in one place.
# Idempotent: packages already present are left as they are.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build pkg-config git clang libclang-rt-14-dev
  # numerics
  libeigen3-dev libsuitesparse-dev libopenblas0-pthread libopenblas-pthread-dev
  libnlopt-dev libnlopt-cxx-dev libboost-dev
  # engine
  libtinyxml2-dev nlohmann-json3-dev libcli11-dev
  # geometry, meshes, collision
  libassimp-dev libfcl-dev libccd-dev libnanoflann-dev libgmsh-dev gmsh
  # perception
  libopencv-dev libpcl-dev
  # plots
  libplplot-dev plplot-driver-cairo
  # robotics
  liburdfdom-dev
  # rendering
  libosmesa6-dev libpng-dev
  # testing and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev calculix-ccx
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
else
  echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# CHOLMOD factorises ~4x faster on OpenBLAS than on the reference BLAS: make it the default.
for lib in libblas.so.3 liblapack.so.3; do
  alt=$(update-alternatives --list "${lib}-x86_64-linux-gnu" 2>/dev/null | grep openblas-pthread | head -n1 || true)
  if [ -n "$alt" ]; then $SUDO update-alternatives --set "${lib}-x86_64-linux-gnu" "$alt" >/dev/null; fi
done
