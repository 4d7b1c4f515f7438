#!/usr/bin/env bash
# motes against the C++ kernels of ../shared/bench (same physics, same machine), side by side.
#
#   benches/compare.sh [ROUNDS] [SIZES...]      e.g. benches/compare.sh 7 40 200 1000
#
# Builds lattice_{ref,soa,odeint,springs}.cpp with g++ -O3 -march=native, and with -C
# target-cpu=native motes' examples/lattice_timing.rs and the host tool; runs every program
# once per round, in turn (so that machine noise hits all alike), for each size C (a (C+1) x
# (C+1) lattice); checks that every program ends in the same state as lattice_soa.cpp to
# within f32 rounding (checksum relative difference <= TOL, default 1e-5); prints the median
# ns per particle-sub-step and its ratio to SoA. Steps per run: STEPS (default: 4000 at C <=
# 40, scaled down as 1/particles above, at least 20). Exit 1 on a checksum mismatch.
#
# The host tool runs the C++ programs' lattice as scenarios written here: tool-grid a
# `[lattice]` (the tool picks the lattice kernel), tool-list the same springs as a
# `[[spring]]` list in lattice_springs.cpp's order (skipped above C = 400, where the list
# passes the tool's 16 MiB input limit). Their time is the step loop's, as `motes run
# --no-output --verbose` reports it; their checksum comes from the last frame of a CSV
# written by one more run in the first round.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bench="${MOTES_CPP_BENCH:-$here/../shared/bench}"
rounds="${1:-5}"
shift || true
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(40 200 1000)
tol="${TOL:-1e-5}"
out="$here/target/compare"
mkdir -p "$out"

for p in ref soa odeint springs; do
    src="$bench/lattice_$p.cpp"
    if [ "$p" = odeint ] && ! echo '#include <boost/numeric/odeint.hpp>' | g++ -x c++ -fsyntax-only - 2>/dev/null; then
        echo "skipping odeint: Boost.Odeint headers missing (apt-get install libboost-dev)" >&2
        continue
    fi
    g++ -O3 -march=native -o "$out/cpp-$p" "$src"
done
(cd "$here" && export RUSTFLAGS="-C target-cpu=native" CARGO_TARGET_DIR="$here/target/native" &&
    cargo build --quiet --release --features std --example lattice_timing &&
    cargo build --quiet --release -p motes-cli)
motes="$here/target/native/release/examples/lattice_timing"
tool="$here/target/native/release/motes"

programs=()
for p in ref soa odeint springs; do [ -x "$out/cpp-$p" ] && programs+=("cpp-$p"); done
programs+=(motes-grid motes-list tool-grid tool-list rust-naive)
# PROGRAMS="cpp-soa motes-grid" runs only those (cpp-soa, the reference, is always kept);
# motes-f64 and motes-q16 (the grid in f64 and Q16.16) run only when named there.
if [ -n "${PROGRAMS:-}" ]; then
    keep=(cpp-soa); for p in "${programs[@]}" motes-f64 motes-q16; do [[ " $PROGRAMS " == *" $p "* && $p != cpp-soa ]] && keep+=("$p"); done
    programs=("${keep[@]}")
fi

scenario() { # C steps grid|list -> file
    local f="$out/seed-$3-$1.toml"
    "$here/benches/seed_scenario.sh" "$@" > "$f"
    echo "$f"
}

tool_run() { # scenario round -> a line as the C++ programs print it (checksum "-" after round 1)
    local ns sum=-
    if [ "$2" = 1 ]; then
        # the checksum from a run of its own (writing the CSV is not timed): the last frame's
        # positions, columns frame, time, particle, x, y, z
        "$tool" run "$1" --csv "$out/tool.csv" --quiet
        sum=$(awk -F, 'NR > 1 {if ($1 != f) {f = $1; s = 0} s += $4 + 2 * $5 + 3 * $6} END {printf "%.6f", s}' "$out/tool.csv")
        rm -f "$out/tool.csv"
    fi
    ns=$("$tool" run "$1" --no-output --verbose 2>&1 | awk '/ns per particle-sub-step/ {print $(NF - 5)}')
    echo "checksum $sum ns_per_substep - ns_per_particle_substep $ns"
}

run() { # program C steps round -> "checksum ns_per_particle"
    case "$1" in
        cpp-*) "$out/$1" "$2" "$3" ;;
        motes-grid) "$motes" grid "$2" "$3" ;;
        motes-list) "$motes" list "$2" "$3" ;;
        motes-f64) "$motes" grid-f64 "$2" "$3" ;;
        motes-q16) "$motes" grid-q16 "$2" "$3" ;;
        rust-naive) "$motes" naive "$2" "$3" ;;
        tool-grid) tool_run "$grid_toml" "$4" ;;
        tool-list) tool_run "$list_toml" "$4" ;;
    esac | awk '{print $2, $6}'
}

status=0
printf '%-6s %-11s %12s %8s %8s %8s %10s  %s\n' C program ns/p-step "/SoA" min "/SoA" checksum "runs (ns/p-step)"
for c in "${sizes[@]}"; do
    n=$(( (c + 1) * (c + 1) ))
    steps="${STEPS:-$(( 4000 * 1681 / n ))}"
    [ "$steps" -gt 4000 ] && steps=4000
    [ "$steps" -lt 20 ] && steps=20
    declare -A times=() sums=()
    grid_toml=$(scenario "$c" "$steps" grid)
    list_toml=
    sized=("${programs[@]}")
    if [[ " ${programs[*]} " == *" tool-list "* ]]; then
        if [ "$c" -le 400 ]; then
            list_toml=$(scenario "$c" "$steps" list)
        else
            echo "C = $c: tool-list skipped (its spring list is above the tool's 16 MiB input limit)" >&2
            sized=(); for p in "${programs[@]}"; do [ "$p" != tool-list ] && sized+=("$p"); done
        fi
    fi
    for round in $(seq "$rounds"); do
        for p in "${sized[@]}"; do
            read -r sum ns < <(run "$p" "$c" "$steps" "$round")
            times[$p]+="$ns "
            [ "$sum" = - ] || sums[$p]="$sum"
        done
    done
    median() { tr ' ' '\n' | grep . | sort -g | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
    least() { tr ' ' '\n' | grep . | sort -g | head -n 1; }
    soa=$(echo "${times[cpp-soa]}" | median)
    soa_min=$(echo "${times[cpp-soa]}" | least)
    for p in "${sized[@]}"; do
        m=$(echo "${times[$p]}" | median)
        lo=$(echo "${times[$p]}" | least)
        # Q16.16 cannot hold dt = 0.01 (it steps 655 / 65536 = 0.0099945) and rounds each
        # product to 2^-16: its checksum agrees to 1e-2 relative (5e-3 at 41 x 41).
        t="$tol"; [ "$p" = motes-q16 ] && t=1e-2
        ok=$(awk -v a="${sums[$p]}" -v b="${sums[cpp-soa]}" -v t="$t" 'BEGIN {d = a - b; if (d < 0) d = -d; s = b < 0 ? -b : b; print (d <= t * s) ? "same" : "DIFFERENT"}')
        [ "$ok" = same ] || status=1
        printf '%-6s %-11s %12.3f %8.2f %8.3f %8.2f %10s  %s\n' "$c" "$p" "$m" "$(awk -v a="$m" -v b="$soa" 'BEGIN {print a / b}')" \
            "$lo" "$(awk -v a="$lo" -v b="$soa_min" 'BEGIN {print a / b}')" "$ok" "${times[$p]}"
    done
    unset times sums
done
[ "$status" = 0 ] || echo "checksums differ by more than $tol relative: the programs do not agree" >&2
exit "$status"
