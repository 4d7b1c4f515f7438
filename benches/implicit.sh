#!/usr/bin/env bash
# The implicit solver through the host tool against the seed repository's own C++ demos, in one
# alternating run, and the accuracy of membrane-stretch1 against a tightly converged f64 solve.
#
#   benches/implicit.sh SEED_BIN [ROUNDS]
#
# SEED_BIN is the bin/ directory that ../shared/bench/seed-cpp/build.sh fills (g++ -O2, Eigen;
# its README says how to get the seed's sources with `fetch`). Each round runs every pair in
# turn, so that machine noise hits both alike: `motes run SCENARIO --no-output --quiet` (the
# release build, the whole process) and the C++ demo in a scratch directory with
# OMP_NUM_THREADS=1 (its text stand-in for USD output included, as its own run writes it). Prints
# the median (minimum) wall seconds and the ratio of the medians, motes / C++.
#
# The pairs, and what differs in them:
#   membrane-stretch1   MembraneStretch1   the same set-up (linear, backward Euler); the C++ takes
#                                          one Newton step a time step, CG stopped at a force
#                                          residual of 1e-4, and keeps moving the handles after
#                                          frame 10 (here they rest)
#   membrane-stretch3   MembraneStretch3   same mesh and corotated model; the C++ solves for
#                                          static equilibrium each frame (quasi-static), motes
#                                          steps backward Euler
#   ground-collision3d  GroundCollision3D  same cube, ground and penalty springs; the C++ uses
#                                          linear elasticity on the left stretch of F, one
#                                          Newton step a time step, CG stopped at 1e-3 (max 50)
#   demo3d              Demo3D             same ball of tetrahedra; the C++ writes the geometry
#                                          only (no time steps): its time is a floor, not a peer
#
# Accuracy (ACCURACY=0 skips it): membrane-stretch1 in f32 with the default [solver] and in f64
# with solver.tolerance = 1e-15 (Newton to the rounding of f64), frames 1 to 10 from `--csv`;
# prints the largest node deviation (the issue's bound: 1e-5).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
seed="${1:?usage: benches/implicit.sh SEED_BIN [ROUNDS]}"
seed="$(cd "$seed" && pwd)"
rounds="${2:-5}"
out="$here/target/implicit"
mkdir -p "$out"
(cd "$here" && cargo build --quiet --release -p motes-cli)
tool="$here/target/release/motes"
pairs=(membrane-stretch1:MembraneStretch1 membrane-stretch3:MembraneStretch3
    ground-collision3d:GroundCollision3D demo3d:Demo3D)

now() { date +%s.%N; }
declare -A times
for ((r = 0; r < rounds; r++)); do
    for pair in "${pairs[@]}"; do
        scenario=${pair%%:*} demo=${pair#*:}
        [ -x "$seed/$demo" ] || { echo "missing $seed/$demo (build it with ../shared/bench/seed-cpp/build.sh)" >&2; exit 2; }
        t0=$(now)
        "$tool" run "$here/scenarios/$scenario.toml" --no-output --quiet
        t1=$(now)
        mkdir -p "$out/$demo"
        (cd "$out/$demo" && OMP_NUM_THREADS=1 "$seed/$demo" > /dev/null)
        t2=$(now)
        times[$scenario]+="$(echo "$t1 - $t0" | bc -l) "
        times[$demo]+="$(echo "$t2 - $t1" | bc -l) "
    done
done

stats() { # median and minimum of the numbers given
    printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 } END { m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2; printf "%.3f %.3f\n", m, v[1] }'
}
echo "wall seconds, median (minimum) of $rounds alternating rounds"
printf '%-20s %-18s %-18s %-18s %s\n' scenario motes "seed C++" demo "motes / C++"
for pair in "${pairs[@]}"; do
    scenario=${pair%%:*} demo=${pair#*:}
    read -r mm mn <<< "$(stats ${times[$scenario]})"
    read -r cm cn <<< "$(stats ${times[$demo]})"
    printf '%-20s %-18s %-18s %-18s %.2f\n' "$scenario" "$mm ($mn)" "$cm ($cn)" "$demo" "$(echo "$mm / $cm" | bc -l)"
done

if [ "${ACCURACY:-1}" != 0 ]; then
    s="$here/scenarios/membrane-stretch1.toml"
    "$tool" run "$s" --quiet --csv "$out/f64.csv" --set simulation.steps=10 --set 'simulation.scalar="f64"' \
        --set solver.tolerance=1e-15
    "$tool" run "$s" --quiet --csv "$out/f32.csv" --set simulation.steps=10
    # columns: frame,time,particle,x,y,vx,vy
    paste -d, "$out/f64.csv" "$out/f32.csv" | awk -F, 'NR > 1 && $1 >= 1 {
        for (k = 4; k <= 5; k++) { d = $k - $(k + 7); if (d < 0) d = -d; if (d > worst) worst = d }
    } END { printf "membrane-stretch1 f32, default [solver]: largest node deviation from f64 (tolerance 1e-15), frames 1-10: %.3e\n", worst }'
fi
