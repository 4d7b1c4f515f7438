#!/usr/bin/env bash
# Measures the firmware budgets on the three emulated boards and checks them against
# budgets.txt: flash and stack must not exceed its thresholds, instruction counts must not
# exceed its figures by more than 5 %. Prints the measured table.
# Usage: firmware/budgets.sh PLUGIN.so [--write]   (--write: print lines for budgets.txt)
set -euo pipefail
plugin=$1
cd "$(dirname "$0")"
size=$(find "$(rustc --print sysroot)" -name llvm-size | head -n 1)
declare -A got
mkdir -p target/budgets
boards=("m4f thumbv7em-none-eabihf board-mps2-an386 mps2-an386 cortex-m4"
        "m3 thumbv7m-none-eabi board-lm3s6965 lm3s6965evb cortex-m3"
        "m0 thumbv6m-none-eabi board-microbit microbit cortex-m0")
for b in "${boards[@]}"; do
  set -- $b
  cargo build -q --release --target "$2" --features "$3"
  elf=target/$2/release/motes-firmware
  for sec in text rodata data bss; do
    got[flash.$1.$sec]=$("$size" -A "$elf" | awk -v s=".$sec" '$1 == s {print $2}')
  done
  got[flash.$1.step-code]=$((16#$(nm -S -C "target/$2/release/step-size" | awk '$4 == "step_size::step" {print $2}')))
  # the membrane's backward-Euler step: the program that builds and steps it less the one that
  # only builds it (the step's code is spread over the solver, the SVD and the elements)
  text() { "$size" -A "target/$2/release/$1" | awk '$1 == ".text" {print $2}'; }
  got[flash.$1.membrane-step]=$(( $(text membrane-size "$2") - $(text membrane-build "$2") ))
  qemu-system-arm -cpu "$5" -machine "$4" -nographic -semihosting-config enable=on,target=native \
    -kernel "target/$2/release/membrane-size" || { echo "$1: membrane-size failed"; exit 1; }
  # two runs of the test firmware, one per counting window; the first one's output (digests,
  # painted stack, result) is kept in target/budgets/firmware-BOARD.txt for .ci/run
  for pair in "bench_begin bench_end f32" "bench_q_begin bench_q_end q16"; do
    set -- $b $pair
    s=0x$(nm "$elf" | awk -v n="$6" '$3 == n {print $1}')
    e=0x$(nm "$elf" | awk -v n="$7" '$3 == n {print $1}')
    out=$(qemu-system-arm -cpu "$5" -machine "$4" -nographic -semihosting-config enable=on,target=native \
        -plugin "$plugin,start=$s,end=$e" -d plugin -kernel "$elf" 2>&1) || { echo "$1: firmware failed"; echo "$out"; exit 1; }
    grep -q "^result ok" <<<"$out" || { echo "$1: firmware failed"; echo "$out"; exit 1; }
    w=$(sed -nE 's/.*window=([0-9]+).*/\1/p' <<<"$out")
    got[insns.$1.$8]=$(awk -v w="$w" 'BEGIN {printf "%.1f", w / 640}')
    if [ "$8" = f32 ]; then
      grep -v '^insncount:' <<<"$out" >"target/budgets/firmware-$3.txt"
      got[stack.$1.f32-step]=$(awk '$2 == "lattice-f32-forward-euler-step" {print $3}' <<<"$out")
      got[stack.$1.q16-step]=$(awk '$2 == "lattice-q16.16-forward-euler-step" {print $3}' <<<"$out")
      got[stack.$1.membrane-step]=$(awk '$2 == "membrane-q16.16-backward-euler-step" {print $3}' <<<"$out")
    fi
  done
done
# the hand-written C reference, same counting
c/build.sh target/cref
for b in "m4f mps2-an386 cortex-m4" "m3 lm3s6965evb cortex-m3" "m0 microbit cortex-m0"; do
  set -- $b
  elf=target/cref/lattice-$1.elf
  s=0x$(nm "$elf" | awk '$3 == "bench_begin" {print $1}'); e=0x$(nm "$elf" | awk '$3 == "bench_end" {print $1}')
  w=$(qemu-system-arm -cpu "$3" -machine "$2" -nographic -semihosting-config enable=on,target=native \
      -plugin "$plugin,start=$s,end=$e" -d plugin -kernel "$elf" 2>&1 | sed -nE 's/.*window=([0-9]+).*/\1/p')
  got[c.$1.f32]=$(awk -v w="$w" 'BEGIN {printf "%.1f", w / 640}')
done
printf '%-28s %12s %12s\n' measure measured budget
fail=0
for key in $(printf '%s\n' "${!got[@]}" | sort); do
  limit=$(awk -v k="$key" '$1 == k {print $2}' budgets.txt)
  status=""
  if [ -n "$limit" ]; then
    case $key in
      insns.*) awk -v g="${got[$key]}" -v l="$limit" 'BEGIN {exit !(g > l * 1.05)}' && status="ABOVE +5%" ;;
      flash.*|stack.*) awk -v g="${got[$key]}" -v l="$limit" 'BEGIN {exit !(g > l)}' && status="ABOVE" ;;
    esac
  fi
  [ -n "$status" ] && fail=1
  printf '%-28s %12s %12s %s\n' "$key" "${got[$key]}" "${limit:--}" "$status"
done
for b in m4f m3 m0; do
  awk -v r="${got[insns.$b.f32]}" -v c="${got[c.$b.f32]}" -v b="$b" 'BEGIN {printf "ratio motes/C f32 %s: %.2f\n", b, r / c}'
done
if [ "${2:-}" = "--write" ]; then for key in $(printf '%s\n' "${!got[@]}" | sort); do echo "$key ${got[$key]}"; done; fi
exit $fail
