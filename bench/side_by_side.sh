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
top=$(git rev-parse --show-toplevel)
commit=$(git -C "$top" rev-parse --verify "$1^{commit}")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/A" "$work/B"
git -C "$top" archive "$commit" lbm bench/packing.hpp | tar -x -C "$work/A"
mkdir -p "$work/B/bench"
cp -r "$top/lbm" "$work/B/"
cp "$top/bench/packing.hpp" "$work/B/bench/"
flags="-O3 -march=native -fopenmp -std=c++17 -DNDEBUG"
pids=()
for v in A B; do
  # every source of the core, in subfolders too; the private headers are found from lbm/src
  for f in $(find "$work/$v/lbm/src" -name '*.cpp') "$top/bench/side_by_side.cpp"; do
    o="$work/$v/$(echo "${f#$work/$v/}" | tr / _).o"
    g++ $flags -I"$work/$v/lbm/include" -I"$work/$v/lbm/src" -I"$work/$v/bench" -Dlbm=lbm$v -Dyadelbm_bench=yb$v \
      -DSIDE_IMPL=impl$v -c "$f" -o "$o" &
    pids+=($!)
  done
done
for p in "${pids[@]}"; do wait "$p"; done
g++ $flags -DSIDE_MAIN "$top/bench/side_by_side.cpp" "$work"/A/*.o "$work"/B/*.o -o "$work/side_by_side"
echo "A = $(git -C "$top" log -1 --format='%h %s' "$commit")"
echo "B = the working tree of $(git -C "$top" log -1 --format='%h' HEAD)"
"$work/side_by_side" "${2:-120}" "${3:-10}" "${4:-2}"
