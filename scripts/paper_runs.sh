#!/bin/bash
# The paper-scale runs of Table 1's cases 1 and 4 (doc/paper_scale.md), one
# after the other, each continued from its newest checkpoint when a run was killed (resume=1),
# then the small result files copied to doc/results/case<N>_paper/.
#
#   bash scripts/paper_runs.sh [cases...] [key=value...]   (default: 1 4; build first: make build)
#
# key=value arguments go to scripts/suffusion.py for every case (e.g. local_damping=0.2).
# The samples are prepared on first use in out/paper/samples (the consolidated, stiffened sample
# is shared by the cases); each case's log is out/paper/case<N>.log (appended on resume).
# PAPER_OUT: the folder (default out/paper); PAPER_THREADS: YADE's threads (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${PAPER_OUT:-out/paper}  # another folder: PAPER_OUT=out/other bash scripts/paper_runs.sh
CASES=()
EXTRA=()
for a in "$@"; do
  case "$a" in *=*) EXTRA+=("$a");; *) CASES+=("$a");; esac
done
[ ${#CASES[@]} -gt 0 ] || CASES=(1 4)
mkdir -p "$OUT"
for c in "${CASES[@]}"; do
  case "$c" in 1|2|3|4) ;; *) echo "paper_runs: case $c is not allowed: a flow case of Table 1, 1-4" >&2; exit 2;; esac
  run="$OUT/case${c}_paper"
  if [ -f "$run/summary.json" ]; then
    echo "case $c: $run/summary.json exists; not run again"
  else
    args=(case="$c" scale=paper out="$OUT" "${EXTRA[@]}")
    if [ -f "$run/checkpoints/LATEST" ]; then
      args+=(resume=1)
      echo "case $c: continuing from $(cat "$run/checkpoints/LATEST")"
    elif [ -d "$run" ] && [ -n "$(ls -A "$run")" ]; then
      args+=(overwrite=1)  # killed before its first checkpoint
    fi
    PYTHONPATH=build/python yade -j"${PAPER_THREADS:-2}" -n -x scripts/suffusion.py "${args[@]}" 2>&1 | tee -a "$OUT/case$c.log"
  fi
  dest="doc/results/case${c}_paper"
  mkdir -p "$dest"
  for f in summary.json eroded.csv eroded.png eroded_grains.csv detachment_grains.csv detachment_report.txt \
           detachment_summary.json fig2a_fluid_force.png fig2b_tmsd.png fig3_cr.png fig4_delta.png; do
    [ -f "$run/$f" ] && cp "$run/$f" "$dest/"
  done
  grep -v '^\s*$' "$OUT/case$c.log" > "$dest/run.log"
  echo "case $c: results in $dest"
done
