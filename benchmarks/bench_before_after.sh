#!/usr/bin/env bash
# Interleaved before/after graph benchmark: E.4.1, 4 s simulated, per setting; idle machine.
# usage: BEFORE_TREE=DIR benchmarks/bench_before_after.sh REPS "after-settings"
# (DIR: a built worktree of the old commit, e.g. git worktree add --detach DIR REV;
# PWA_VENV: the venv both use, default each tree's .venv)
set -u
REPS=${1:-2}
AFTER_ONLY=${2:-processes,processes-fast,composed}
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
for rep in $(seq 1 "$REPS"); do
  for tree in before after; do
    if [ "$tree" = before ]; then dir=${BEFORE_TREE:?set BEFORE_TREE to a built worktree of the old commit}; only=processes,processes-fast,composed
    else dir=${AFTER_TREE:-$(cd "$(dirname "$0")/.." && pwd)}; only=$AFTER_ONLY; fi
    echo "=== rep $rep: $tree ($dir) load $(cut -d' ' -f1-3 /proc/loadavg)"
    ( cd "$dir" && source "${PWA_VENV:-$dir/.venv}/bin/activate" && set +u && source install/setup.bash && set -u &&
      export ROS_DOMAIN_ID=$((180 + rep)) ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST &&
      python benchmarks/bench_graph.py --t-end 4 --only "$only" 2>&1 )
  done
done
