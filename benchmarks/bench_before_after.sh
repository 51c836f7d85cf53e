#!/usr/bin/env bash
# Interleaved before/after graph benchmark: E.4.1, 4 s simulated, per setting; idle machine.
# usage: BEFORE_TREE=DIR benchmarks/bench_before_after.sh REPS "after-settings"
# (DIR: a built worktree of the old commit, e.g. git worktree add --detach DIR REV;
# PWA_VENV: the venv both use, default each tree's .venv; BEFORE_ONLY: the old tree's
# settings, default processes,processes-fast,composed)
# CPU_LATENCY=both: each round runs every tree twice, without and then with a 0 us PM QoS
# request on /dev/cpu_dma_latency held by this script (root; the same for both trees, so an
# old tree without `scenario --cpu-latency` is measured tuned too).
set -u
REPS=${1:-2}
AFTER_ONLY=${2:-processes,processes-fast,composed}
BEFORE_ONLY=${BEFORE_ONLY:-processes,processes-fast,composed}
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
case ${CPU_LATENCY:-none} in
  none) tunings=untuned ;;
  both) tunings="untuned tuned" ;;
  *) echo "CPU_LATENCY must be none or both" >&2; exit 2 ;;
esac
holder=
release() { [ -n "$holder" ] && kill "$holder" 2>/dev/null; holder=; }
trap release EXIT
for rep in $(seq 1 "$REPS"); do
  for tuning in $tunings; do
    if [ "$tuning" = tuned ]; then
      python3 -c 'import os, signal, struct
fd = os.open("/dev/cpu_dma_latency", os.O_WRONLY)
os.write(fd, struct.pack("=i", 0))
signal.pause()' &
      holder=$!
      sleep 0.5
    fi
    for tree in before after; do
      if [ "$tree" = before ]; then dir=${BEFORE_TREE:?set BEFORE_TREE to a built worktree of the old commit}; only=$BEFORE_ONLY
      else dir=${AFTER_TREE:-$(cd "$(dirname "$0")/.." && pwd)}; only=$AFTER_ONLY; fi
      echo "=== rep $rep, $tuning: $tree ($dir) load $(cut -d' ' -f1-3 /proc/loadavg)"
      ( cd "$dir" && source "${PWA_VENV:-$dir/.venv}/bin/activate" && set +u && source install/setup.bash && set -u &&
        export ROS_DOMAIN_ID=$((180 + rep)) ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST &&
        python benchmarks/bench_graph.py --t-end 4 --only "$only" 2>&1 )
    done
    release
  done
done
