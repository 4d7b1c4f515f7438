# Stage helpers for .ci/run and .ci/quick (sourced, not run).
#
#   stage NAME FUNCTION [ARGS...]   runs FUNCTION in the foreground under `set -e`, prints its
#                                   wall time and records it; a failure ends the script
#   lane NAME FUNCTION [ARGS...]    runs FUNCTION in the background, its output in
#                                   target/ci/NAME.log (its stages record their own times)
#   join NAME                       waits for a lane, prints its log, fails if the lane failed
#   stage_table                     the table of stage times (the EXIT trap prints it)
#
# A stage runs as an asynchronous child (`f & wait`), not in an `if` or `||` context, so that
# `set -e` holds inside it: a failing command ends the stage and the stage's exit status is its.

CI_DIR=${CI_DIR:-target/ci}
mkdir -p "$CI_DIR"
: >"$CI_DIR/times"
CI_START=$(date +%s)

stage() {
  local name=$1 t0 rc=0
  shift
  t0=$(date +%s)
  printf '\n=== %s\n' "$name"
  "$@" &
  wait $! || rc=$?
  local dt=$(($(date +%s) - t0))
  printf '%s\t%s\t%s\t%s\n' "$name" "$dt" "$rc" "${CI_LANE:-main}" >>"$CI_DIR/times"
  if [ "$rc" != 0 ]; then
    printf '=== %s: FAILED (exit %s) after %ss\n' "$name" "$rc" "$dt"
    exit "$rc"
  fi
  printf '=== %s: %ss\n' "$name" "$dt"
}

declare -A CI_LANES=()
lane() {
  local name=$1
  shift
  (
    export CI_LANE=$name
    "$@"
  ) >"$CI_DIR/lane-$name.log" 2>&1 &
  CI_LANES[$name]=$!
  printf '\n=== lane %s started in the background (log: %s)\n' "$name" "$CI_DIR/lane-$name.log"
}

join() {
  local name=$1 rc=0
  wait "${CI_LANES[$name]}" || rc=$?
  unset "CI_LANES[$name]"
  printf '\n=== lane %s: its log\n' "$name"
  cat "$CI_DIR/lane-$name.log"
  if [ "$rc" != 0 ]; then
    printf '=== lane %s: FAILED (exit %s)\n' "$name" "$rc"
    exit "$rc"
  fi
}

stage_table() {
  local total=$(($(date +%s) - CI_START))
  printf '\n=== stage times (wall seconds; lanes run side by side)\n'
  printf '%-6s %-64s %6s %s\n' lane stage seconds status
  while IFS=$'\t' read -r name dt rc ln; do
    printf '%-6s %-64s %6s %s\n' "$ln" "$name" "$dt" "$([ "$rc" = 0 ] && echo ok || echo "FAILED ($rc)")"
  done <"$CI_DIR/times"
  printf '%-6s %-64s %6s\n' "" "total (wall)" "$total"
}

ci_exit() {
  local rc=$?
  # a lane still running when the script fails is stopped with it
  for pid in "${CI_LANES[@]}"; do kill -- "$pid" 2>/dev/null || true; done
  stage_table
  exit "$rc"
}
trap ci_exit EXIT
