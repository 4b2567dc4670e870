#!/usr/bin/env bash
# Installs every OS package the toolchain needs on Debian 12 (bookworm), idempotently:
# compiler, CMake, LAMMPS (library, headers, potentials, examples), Open MPI, Eigen, HDF5, FFTW,
# GSL, GoogleTest, CLI11, toml11, OpenSSL, zlib, clang with its sanitizer and OpenMP runtimes (fuzz, tsan presets), clang-format and clang-tidy (tools/format.sh, tools/tidy.sh), and Python's h5py/matplotlib/MDAnalysis for
# figures, benchmarks and the reader checks, phonopy (and its YAML) for the dispersion benchmark
# and the band.yaml check. Uses sudo when not run as root.
set -euo pipefail

packages=(
  build-essential g++ cmake make pkg-config git ca-certificates
  lammps liblammps-dev lammps-data lammps-examples
  openmpi-bin libopenmpi-dev
  libeigen3-dev libhdf5-dev hdf5-tools libfftw3-dev libgsl-dev
  libgtest-dev libgmock-dev libcli11-dev libtoml11-dev libfmt-dev
  libssl-dev zlib1g-dev
  python3 python3-numpy python3-scipy python3-h5py python3-matplotlib python3-mdanalysis
  python3-phonopy python3-yaml
  hyperfine bc
  clang libomp-14-dev libclang-rt-14-dev clang-format-14 clang-tidy-14
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages are installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: not root and no sudo; install: ${missing[*]}" >&2; exit 1; }
  SUDO="sudo"
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
