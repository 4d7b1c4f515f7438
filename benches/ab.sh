#!/usr/bin/env bash
# Wall time of the working tree against another revision, alternating runs on the same machine,
# the A/B test behind every speed claim that callgrind cannot make (instruction counts of the
# x86-64-v3 build do not predict the native build's time: see README, Performance).
#
#   benches/ab.sh REV [KIND] [C] [ROUNDS]      e.g. benches/ab.sh main~1 grid 40 15
#
# Builds examples/lattice_timing.rs with -C target-cpu=native at REV (in a temporary git
# worktree) and in the working tree, then runs `lattice_timing KIND C STEPS` for both in turn,
# ROUNDS times (default 15; STEPS default 4000), and prints the minimum and the median ns per
# particle-sub-step of each and the ratio of the minima (this tree / REV). KIND as for
# lattice_timing: grid, grid-f64, grid-q16, list, naive. Both must end in the same checksum
# (exit 1 otherwise). This machine is noisy: repeat, and trust only differences that repeat.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
rev="${1:?usage: benches/ab.sh REV [KIND] [C] [ROUNDS]}"
kind="${2:-grid}" c="${3:-40}" rounds="${4:-15}" steps="${STEPS:-4000}"
work="$(mktemp -d)"
trap 'git -C "$here" worktree remove --force "$work/tree" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
git -C "$here" worktree add --quiet --detach "$work/tree" "$rev"
build() { # dir target-dir
    (cd "$1" && RUSTFLAGS="-C target-cpu=native" CARGO_TARGET_DIR="$2" \
        cargo build --quiet --release --features std --example lattice_timing)
}
build "$work/tree" "$work/target"
build "$here" "$here/target/native"
# Both run from paths of the same length: argv[0] is copied to the heap before the system's
# arrays, so its length shifts their addresses, which alone moves the time by up to 10 %.
cp "$work/target/release/examples/lattice_timing" "$work/a"
cp "$here/target/native/release/examples/lattice_timing" "$work/b"
a="$work/a" b="$work/b"
ta="" tb="" sa="" sb=""
for _ in $(seq "$rounds"); do
    read -r sa na < <("$a" "$kind" "$c" "$steps" | awk '{print $2, $6}')
    read -r sb nb < <("$b" "$kind" "$c" "$steps" | awk '{print $2, $6}')
    ta+="$na " tb+="$nb "
done
stats() { tr ' ' '\n' | grep . | sort -g | awk '{a[NR] = $1} END {printf "%.3f %.3f\n", a[1], (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
read -r mina meda < <(echo "$ta" | stats)
read -r minb medb < <(echo "$tb" | stats)
printf '%-12s %8s %8s  %s\n' "$kind C=$c" min median checksum
printf '%-12s %8s %8s  %s\n' "$rev" "$mina" "$meda" "$sa"
printf '%-12s %8s %8s  %s\n' "this tree" "$minb" "$medb" "$sb"
awk -v a="$mina" -v b="$minb" 'BEGIN {printf "ratio of minima (this tree / REV): %.3f\n", b / a}'
[ "$sa" = "$sb" ] || { echo "checksums differ: the two builds do not compute the same state" >&2; exit 1; }
