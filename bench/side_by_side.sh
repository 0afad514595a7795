#!/bin/bash
# Times the lattice of a commit (A) against the working tree (B) side by side in one process:
# plain and packing update rates, their ratio and the geometry update, in double and float.
# Both versions are built from source here (g++ with OpenMP, -O3 -march=native) under different
# namespaces and stepped in turn, so that both see the same load of a shared machine; only the
# ratios between them mean something. About 2 minutes at the defaults.
#
#   bash bench/side_by_side.sh COMMIT [N=120] [REPETITIONS=10] [THREADS=2]
#   SIDE_BOUNDARY=walls bash bench/side_by_side.sh COMMIT ...   (wall faces instead of periodic)
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: bash bench/side_by_side.sh COMMIT [N=120] [REPETITIONS=10] [THREADS=2]" >&2
  exit 2
fi
source "$(dirname "$0")/two_versions.sh"
build_two_versions "$1" side_by_side ""
"$work/side_by_side" "${2:-120}" "${3:-10}" "${4:-2}"
