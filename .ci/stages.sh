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

# CPU seconds (user + system) of this shell's finished children (`times` in this shell, not in a
# command substitution's subshell, which has children of its own)
children_cpu() {
  times >"$CI_DIR/.times.$BASHPID"
  awk 'NR == 2 {
    n = split($0, f, " "); s = 0
    for (i = 1; i <= n; i++) { split(f[i], p, "m"); sub("s", "", p[2]); s += p[1] * 60 + p[2] }
    printf "%.0f", s }' "$CI_DIR/.times.$BASHPID"
}

stage() {
  local name=$1 t0 c0 rc=0
  shift
  t0=$(date +%s)
  children_cpu >"$CI_DIR/.cpu.$BASHPID"
  c0=$(<"$CI_DIR/.cpu.$BASHPID")
  printf '\n=== %s\n' "$name"
  "$@" &
  wait $! || rc=$?
  children_cpu >"$CI_DIR/.cpu.$BASHPID"
  local dt=$(($(date +%s) - t0)) cpu=$(($(<"$CI_DIR/.cpu.$BASHPID") - c0))
  printf '%s\t%s\t%s\t%s\t%s\n' "$name" "$dt" "$rc" "${CI_LANE:-main}" "$cpu" >>"$CI_DIR/times"
  if [ "$rc" != 0 ]; then
    printf '=== %s: FAILED (exit %s) after %ss\n' "$name" "$rc" "$dt"
    exit "$rc"
  fi
  printf '=== %s: %ss (%ss of CPU)\n' "$name" "$dt" "$cpu"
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
  local total=$(($(date +%s) - CI_START)) name dt rc ln cpu
  printf '\n=== stage times (seconds: wall, and CPU of its processes; the lanes run side by side)\n'
  printf '%-9s %-58s %6s %6s %s\n' lane stage wall cpu status
  while IFS=$'\t' read -r name dt rc ln cpu; do
    printf '%-9s %-58s %6s %6s %s\n' "$ln" "${name#*: }" "$dt" "$cpu" "$([ "$rc" = 0 ] && echo ok || echo "FAILED ($rc)")"
  done <"$CI_DIR/times"
  printf '%-9s %-58s %6s %6s\n' "" "total" "$total" "$(awk -F '\t' '{s += $5} END {print s}' "$CI_DIR/times")"
}

kill_tree() {
  local child
  for child in $(pgrep -P "$1" 2>/dev/null); do kill_tree "$child"; done
  kill "$1" 2>/dev/null || true
}

ci_exit() {
  local rc=$? pid
  # a lane still running when the script fails is stopped with it, and all it started
  for pid in "${CI_LANES[@]}"; do kill_tree "$pid"; done
  stage_table
  exit "$rc"
}
trap ci_exit EXIT
