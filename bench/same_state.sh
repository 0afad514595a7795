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
top=$(git rev-parse --show-toplevel)
commit=$(git -C "$top" rev-parse --verify "$1^{commit}")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/A" "$work/B/bench"
git -C "$top" archive "$commit" lbm bench/packing.hpp | tar -x -C "$work/A"
cp -r "$top/lbm" "$work/B/"
cp "$top/bench/packing.hpp" "$work/B/bench/"
flags="-O3 -march=native -fopenmp -std=c++17 -DNDEBUG -ffp-contract=off"
pids=()
for v in A B; do
  for f in $(find "$work/$v/lbm/src" -name '*.cpp') "$top/bench/same_state.cpp"; do
    o="$work/$v/$(echo "${f#$work/$v/}" | tr / _).o"
    g++ $flags -I"$work/$v/lbm/include" -I"$work/$v/lbm/src" -I"$work/$v/bench" -Dlbm=lbm$v -Dyadelbm_bench=yb$v \
      -DSIDE_IMPL=impl$v -c "$f" -o "$o" &
    pids+=($!)
  done
done
for p in "${pids[@]}"; do wait "$p"; done
g++ $flags -DSIDE_MAIN "$top/bench/same_state.cpp" "$work"/A/*.o "$work"/B/*.o -o "$work/same_state"
echo "A = $(git -C "$top" log -1 --format='%h %s' "$commit")"
echo "B = the working tree of $(git -C "$top" log -1 --format='%h' HEAD)"
"$work/same_state" "${2:-2}"
