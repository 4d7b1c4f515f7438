#!/usr/bin/env bash
# Instructions per particle-sub-step of motes and of the C++ kernels of ../shared/bench, counted
# by valgrind's callgrind (repeatable, unlike wall time on a shared machine).
#
#   benches/insns.sh [C...]        e.g. benches/insns.sh 40 200
#
# Everything is built for x86-64-v3 (AVX2 + FMA; valgrind does not run AVX-512): g++ -O3
# -march=x86-64-v3, and motes' examples/lattice_timing.rs and host tool (row motes-tool: `motes run`
# on the shipped pinch scenario; row tool-list: `motes run` on the C++ lattice with its springs
# as a `[[spring]]` list, benches/seed_scenario.sh) with -C target-cpu=x86-64-v3. Each
# program runs twice, for S1 and S2 sub-steps (default 100 and 300); the difference of the
# counts, divided by (S2 - S1) and the particle count, excludes set-up and output.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bench="${MOTES_CPP_BENCH:-$here/../shared/bench}"
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(40)
s1="${S1:-100}" s2="${S2:-300}"
out="$here/target/insns"
mkdir -p "$out"
command -v valgrind >/dev/null || { echo "valgrind missing (apt-get install valgrind)" >&2; exit 1; }
for p in ref soa springs; do g++ -O3 -march=x86-64-v3 -o "$out/cpp-$p" "$bench/lattice_$p.cpp"; done
(cd "$here" && export RUSTFLAGS="-C target-cpu=x86-64-v3" CARGO_TARGET_DIR="$here/target/v3" &&
    cargo build --quiet --release --features std --example lattice_timing &&
    cargo build --quiet --release -p motes-cli)
motes="$here/target/v3/release/examples/lattice_timing"
tool="$here/target/v3/release/motes"
pinch="$here/scenarios/lattice-mesh-elasticity-test2.toml"

count() { # command... -> instructions
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 >/dev/null |
        awk '/refs:/ {gsub(",", "", $4); print $4}'
}
printf '%-6s %-11s %14s\n' C program insns/p-step
for c in "${sizes[@]}"; do
    n=$(( (c + 1) * (c + 1) ))
    for p in cpp-ref cpp-soa cpp-springs motes-grid motes-grid-gd motes-tool motes-f64 motes-q16 motes-list tool-list rust-naive; do
        case "$p" in
            cpp-*) cmd=("$out/$p" "$c") ;;
            motes-grid) cmd=("$motes" grid "$c") ;;
            motes-grid-gd) cmd=("$motes" grid-gd "$c") ;;
            # the host tool's own path: the shipped pinch scenario at this size (its relaxation
            # sweeps before the run are the same at both step counts, so they cancel)
            motes-tool) cmd=(tool "$c") ;;
            tool-list) cmd=(tool-list "$c") ;;
            motes-f64) cmd=("$motes" grid-f64 "$c") ;;
            motes-q16) cmd=("$motes" grid-q16 "$c") ;;
            motes-list) cmd=("$motes" list "$c") ;;
            rust-naive) cmd=("$motes" naive "$c") ;;
        esac
        if [ "${cmd[0]}" = tool ]; then
            at() { count "$tool" run "$pinch" --no-output --quiet --set "lattice.cells=[$c,$c]" --set "simulation.steps=$1"; }
            a=$(at "$s1")
            b=$(at "$s2")
        elif [ "${cmd[0]}" = tool-list ]; then
            "$here/benches/seed_scenario.sh" "$c" 1 list > "$out/seed-list-$c.toml"
            at() { count "$tool" run "$out/seed-list-$c.toml" --no-output --quiet --set "simulation.steps=$1" --set "simulation.output_every=$1"; }
            a=$(at "$s1")
            b=$(at "$s2")
        else
            a=$(count "${cmd[@]}" "$s1")
            b=$(count "${cmd[@]}" "$s2")
        fi
        printf '%-6s %-11s %14s\n' "$c" "$p" "$(awk -v a="$a" -v b="$b" -v n="$n" -v d=$((s2 - s1)) \
            'BEGIN {printf "%.1f", (b - a) / d / n}')"
    done
done
