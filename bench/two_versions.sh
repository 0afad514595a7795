# Sourced by side_by_side.sh and same_state.sh: builds one driver (bench/DRIVER.cpp) against the
# lattice core of a commit (A, from git archive) and of the working tree (B), both in one
# program, under different namespaces (-Dlbm=lbmA ...). The driver is compiled three times:
# with -DSIDE_IMPL=implA and implB (its part that uses the core) and with -DSIDE_MAIN.
#
#   build_two_versions COMMIT DRIVER "EXTRA FLAGS"   -> the program "$work/DRIVER"; prints A and B
build_two_versions() {
  local top commit driver flags v f o p
  top=$(git rev-parse --show-toplevel)
  commit=$(git -C "$top" rev-parse --verify "$1^{commit}")
  driver=$2
  flags="-O3 -march=native -fopenmp -fno-math-errno -std=c++17 -DNDEBUG $3"
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
  mkdir -p "$work/A" "$work/B/bench"
  git -C "$top" archive "$commit" lbm bench/packing.hpp | tar -x -C "$work/A"
  cp -r "$top/lbm" "$work/B/"
  cp "$top/bench/packing.hpp" "$work/B/bench/"
  local pids=()
  for v in A B; do
    # every source of the core, in subfolders too (but the slabs over MPI ranks, which need MPI);
    # the private headers are found from lbm/src
    for f in $(find "$work/$v/lbm/src" -name '*.cpp' ! -name slab.cpp) "$top/bench/$driver.cpp"; do
      o="$work/$v/$(echo "${f#$work/$v/}" | tr / _).o"
      g++ $flags -I"$work/$v/lbm/include" -I"$work/$v/lbm/src" -I"$work/$v/bench" -Dlbm=lbm$v -Dyadelbm_bench=yb$v \
        -DSIDE_IMPL=impl$v -c "$f" -o "$o" &
      pids+=($!)
    done
  done
  for p in "${pids[@]}"; do wait "$p"; done
  g++ $flags -DSIDE_MAIN "$top/bench/$driver.cpp" "$work"/A/*.o "$work"/B/*.o -o "$work/$driver"
  echo "A = $(git -C "$top" log -1 --format='%h %s' "$commit")"
  echo "B = the working tree of $(git -C "$top" log -1 --format='%h' HEAD)"
}
