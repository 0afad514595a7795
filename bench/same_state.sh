#!/bin/bash
# Runs the lattice of a commit (A) and of the working tree (B) on the same cases in one process
# and compares the results bit for bit: populations, forces and torques on the spheres,
# coupling counts, error text (bench/same_state.cpp). Both are compiled without fused
# multiply-add contraction (-ffp-contract=off): where code moves, the compiler fuses a multiply
# and an add in other places, which changes results at round-off; without it, a change that
# only moves code must print "identical" for every case. About two minutes.
#
#   bash bench/same_state.sh COMMIT [THREADS=2]
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: bash bench/same_state.sh COMMIT [THREADS=2]" >&2
  exit 2
fi
source "$(dirname "$0")/two_versions.sh"
build_two_versions "$1" same_state "-ffp-contract=off"
"$work/same_state" "${2:-2}"
