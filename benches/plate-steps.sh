#!/usr/bin/env bash
# The corotated plate (scenarios/gmsh-plate.toml) with backward Euler at mu 100 and 200 and dt
# 0.02 to 0.16, in f32 and f64, through `motes run --verbose`: whether each run converges (the
# sub-step it fails at if not) and the Newton and CG iterations per step.
# Usage: benches/plate-steps.sh [MOTES_BINARY]   (default: target/release/motes)
set -euo pipefail
cd "$(dirname "$0")/.."
motes=${1:-target/release/motes}
[ -x "$motes" ] || cargo build --release -q -p motes-cli
printf '%-6s %-4s %-5s %s\n' scalar mu dt result
for scalar in f32 f64; do
  for mu in 100 200; do
    for dt in 0.02 0.04 0.08 0.16; do
      said=$("$motes" run scenarios/gmsh-plate.toml --no-output --verbose --set "simulation.scalar=\"$scalar\"" \
        --set material.mu=$mu --set simulation.dt=$dt 2>&1 || true)
      iterations=$(sed -n 's/.*implicit solve: Newton iterations per step \([0-9.]*\) (max \([0-9]*\)), CG iterations per step \([0-9.]*\).*/Newton \1 (max \2), CG \3/p' <<<"$said")
      failed=$(sed -n 's/.*failed at sub-step \([0-9]*\): \([^(]*\) (.*/fails at sub-step \1 (\2)/p' <<<"$said")
      printf '%-6s %-4s %-5s %s\n' "$scalar" "$mu" "$dt" "${failed:-converges}; ${iterations:-no step}"
    done
  done
done
