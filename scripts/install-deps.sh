#!/usr/bin/env bash
# Installs the Debian 12 packages yadelbm needs, only those that are missing.
# Run as root (or with sudo available). Safe to run again: it does nothing when all are present.
set -euo pipefail

packages=(
  build-essential cmake            # compiler and build system
  libgtest-dev                     # C++ unit tests
  pybind11-dev python3-dev         # the Python module, built for Debian's /usr/bin/python3
  python3-numpy python3-matplotlib # arrays and plots in scripts and tests
  yade                             # the DEM host (yade, yade-batch; Python 3.11)
  libopenmpi-dev openmpi-bin       # the lattice in slabs over MPI ranks (make mpi)
  python3-mpi4py                   # ... and from Python (yadelbm.slab)
)

missing=()
for p in "${packages[@]}"; do
  [[ "$p" == \#* ]] && continue
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all Debian packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "install-deps: missing packages (${missing[*]}) and not root; run as root" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
