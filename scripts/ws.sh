#!/usr/bin/env bash
# Workspace driver: the two README commands and the pieces they share.
#
#   scripts/ws.sh main   run the Paper E hard-stop scenario through the node graph, record a bag,
#                        analyse it and write plots (out/main/)
#   scripts/ws.sh test   lint, colcon build, colcon test, the root test/ suite, colcon test-result;
#                        exits non-zero on any failure or when no test ran
#   scripts/ws.sh build  only create/refresh the venv and build
#   scripts/ws.sh shell  print the lines for an interactive shell: eval "$(scripts/ws.sh shell)"
#
# Environment: PYTHON (interpreter for the venv, default python3, 3.10-3.13), PWA_VENV (venv
# directory, default .venv), PWA_OUT (output directory of `main`, default out/main).
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
VENV=${PWA_VENV:-$ROOT/.venv}
PYTHON=${PYTHON:-python3}
STAMPS=$ROOT/build/.pwa_stamps
# Small dense matrices everywhere (per-cell exponentials, 5x5 loops): threaded BLAS only costs
# here, and on a loaded 2-core machine it costs up to 100x per call.
export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1} OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}

log() { printf '[ws] %s\n' "$*" >&2; }

hash_files() {
  # content hash of the given tracked and untracked (not ignored) files below $@
  if git -C "$ROOT" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
    git -C "$ROOT" ls-files -z --cached --others --exclude-standard -- "$@" |
      sort -z | xargs -0 -r sha256sum 2>/dev/null | sha256sum | cut -d' ' -f1
  else
    find "$@" -type f -not -path '*/__pycache__/*' -print0 | sort -z |
      xargs -0 -r sha256sum | sha256sum | cut -d' ' -f1
  fi
}

ensure_venv() {
  if [ ! -x "$VENV/bin/python" ]; then
    "$PYTHON" - <<'PY' || { echo "[ws] Python 3.10-3.13 is required (set PYTHON=...)" >&2; exit 2; }
import sys
sys.exit(0 if (3, 10) <= sys.version_info[:2] <= (3, 13) else 1)
PY
    log "creating virtual environment $VENV with $("$PYTHON" --version)"
    "$PYTHON" -m venv "$VENV"
  fi
  local want have
  want=$( (cat requirements.txt; "$VENV/bin/python" --version) | sha256sum | cut -d' ' -f1)
  have=$(cat "$VENV/.pwa_requirements" 2>/dev/null || true)
  if [ "$want" != "$have" ]; then
    log "installing pinned requirements into $VENV (first run takes about a minute)"
    "$VENV/bin/python" -m pip install -q --upgrade 'pip>=24' 2>&1 | grep -v '^WARNING: Location' || true
    "$VENV/bin/python" -m pip install -q -r requirements.txt 2>&1 | grep -v '^WARNING: Location' || true
    "$VENV/bin/python" -m pip check >/dev/null 2>&1 || log "pip check reports conflicts (see pip check)"
    "$VENV/bin/python" -c 'import rclpy, numpy, scipy, control, cvxpy, rosbags, matplotlib' \
      || { log "the venv is incomplete after pip install"; exit 2; }
    echo "$want" > "$VENV/.pwa_requirements"
  else
    log "venv up to date ($VENV)"
  fi
  # shellcheck disable=SC1091
  source "$VENV/bin/activate"
}

build() {
  ensure_venv
  mkdir -p "$STAMPS"
  local want have
  want=$( (hash_files src colcon.meta; cat "$VENV/.pwa_requirements") | sha256sum | cut -d' ' -f1)
  have=$(cat "$STAMPS/build" 2>/dev/null || true)
  if [ "$want" != "$have" ] || [ ! -f install/setup.bash ]; then
    log "colcon build"
    colcon build --symlink-install --event-handlers console_cohesion- summary+ \
      || { log "colcon build failed"; exit 1; }
    echo "$want" > "$STAMPS/build"
  else
    log "build up to date (nothing changed under src/)"
  fi
  # shellcheck disable=SC1091
  set +u; source install/setup.bash; set -u
  local types
  types=$(colcon list --base-paths src | awk '{print $3}' | sort -u)
  if [ "$types" != "(ros.ament_python)" ]; then
    log "every package must be ros.ament_python, colcon list says:"; colcon list --base-paths src >&2
    exit 1
  fi
}

pick_ros_domain() {
  # A ROS_DOMAIN_ID no other test session on this machine holds (flock on a file per id), from
  # 215-232: safe on Linux (ROS 2 docs "The ROS_DOMAIN_ID": 0-101 and 215-232 keep DDS ports out
  # of the ephemeral range) and disjoint from the ids 1-101 the tests' isolated_ros_domain() and
  # launch_testing's domain_coordinator (1-100) hand out.
  mkdir -p /tmp/pwa_hybrid_domains
  local id
  for id in $(shuf -i 215-232); do
    exec {PWA_DOMAIN_FD}>"/tmp/pwa_hybrid_domains/$id.lock"
    if flock -n "$PWA_DOMAIN_FD"; then
      export ROS_DOMAIN_ID=$id
      export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
      export PWA_DOMAIN_LOCK_HELD=$id
      log "ROS_DOMAIN_ID=$id, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
      return 0
    fi
    exec {PWA_DOMAIN_FD}>&-
  done
  log "no free ROS domain id in 215..232"; exit 2
}

cmd_test() {
  build
  pick_ros_domain
  log "ruff check"
  ruff check --no-cache . || { log "lint failed"; echo "tests: 0 passed, 1 failed"; exit 1; }
  log "colcon test"
  rm -rf build/_system_tests
  local rc=0
  colcon test --base-paths src --executor sequential --event-handlers console_direct+ \
    --return-code-on-test-failure --pytest-args -p no:cacheprovider || rc=1
  log "system tests (test/)"
  mkdir -p build/_system_tests
  python -m pytest -p no:cacheprovider test --junitxml=build/_system_tests/pytest.xml -q || rc=1
  log "colcon test-result"
  local summary
  summary=$(colcon test-result --all --verbose 2>&1) || rc=1
  printf '%s\n' "$summary" | tail -n 40
  local line tests errors failures skipped
  line=$(printf '%s\n' "$summary" | grep -E '^Summary: ' | tail -n 1 || true)
  tests=$(sed -nE 's/^Summary: ([0-9]+) tests.*/\1/p' <<<"$line")
  errors=$(sed -nE 's/.* ([0-9]+) errors?.*/\1/p' <<<"$line")
  failures=$(sed -nE 's/.* ([0-9]+) failures?.*/\1/p' <<<"$line")
  skipped=$(sed -nE 's/.* ([0-9]+) skipped.*/\1/p' <<<"$line")
  tests=${tests:-0}; errors=${errors:-0}; failures=${failures:-0}; skipped=${skipped:-0}
  local failed=$((errors + failures))
  local passed=$((tests - failed - skipped))
  echo "tests: $passed passed, $failed failed, $skipped skipped"
  if [ "$tests" -eq 0 ]; then log "no test ran"; exit 1; fi
  if [ "$failed" -ne 0 ] || [ "$rc" -ne 0 ]; then log "FAILED"; exit 1; fi
  log "all tests passed"
}

cmd_main() {
  build
  local out=${PWA_OUT:-$ROOT/out/main}
  local scenario=install/pwa_bringup/lib/pwa_bringup/scenario
  local analyze=install/pwa_bringup/lib/pwa_bringup/analyze
  if [ ! -x "$scenario" ] || [ ! -x "$analyze" ]; then
    log "the scenario launcher is not built yet (node-graph issue)"; exit 1
  fi
  rm -rf "$out/bag" "$out/bag.run"   # the bag and its run files (run.json, logs) beside it
  mkdir -p "$out"
  "$scenario" e41 --bag "$out/bag" "$@"
  "$analyze" "$out/bag" --json "$out/analysis.json" --plots "$out/plots"
  log "bag: $out/bag, analysis: $out/analysis.json, plots: $out/plots/"
}

case "${1:-}" in
  test) shift; cmd_test "$@" ;;
  main) shift; cmd_main "$@" ;;
  build) shift; build ;;
  shell)
    # eval "$(scripts/ws.sh shell)": venv, the workspace overlay, and every lib/<package> on PATH
    echo "source $VENV/bin/activate && source $ROOT/install/setup.bash && for d in $ROOT/install/*/lib/*/; do PATH=\$d:\$PATH; done; export PATH" ;;
  *) sed -n '2,12p' "$0"; exit 2 ;;
esac
