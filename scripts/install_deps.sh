#!/usr/bin/env bash
# Installs the Debian 12 packages that ness needs to build, test and run its main command.
# Idempotent: does nothing (and needs no root) when all are present.
# Usage: scripts/install_deps.sh [--with-dev-tools]
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  ocl-icd-libopencl1 ocl-icd-opencl-dev opencl-c-headers opencl-clhpp-headers clinfo
  pocl-opencl-icd
  libopencv-dev libeigen3-dev libflann-dev libopengv-dev
  libhdf5-dev libcli11-dev nlohmann-json3-dev zlib1g-dev libjpeg-dev libsqlite3-dev
  libopenmpi-dev openmpi-bin  # mpirun -np R ness train (docs/training.md), built when present
  colmap  # ness eval sfm and its tests run the real COLMAP (headless, CPU)
  python3-h5py python3-numpy
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  clang-format
  python3-torch  # tests/python: the PyTorch cross-check of the U-Net (test-only)
  python3-venv  # scripts/setup_onnx_venv.sh (the ONNX export test)
  clang-14 libclang-rt-14-dev  # scripts/fuzz.sh: libFuzzer, ASan and UBSan of clang
)
if [[ "${1:-}" == "--with-dev-tools" ]]; then
  packages+=(clang-tidy)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install_deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install_deps: installing ${missing[*]}"
sudo_cmd=()
if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null 2>&1; then
    sudo_cmd=(sudo)
  else
    echo "install_deps: need root or sudo to install: ${missing[*]}" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install_deps: done"
