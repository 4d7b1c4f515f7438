#!/usr/bin/env bash
# Exact instruction counts of the lattice Forward Euler sub-step on each emulated board, with
# the QEMU plugin of ../shared/tools/qemu-insncount (built here with gcc). Prints one line per
# board and format: instructions per particle per sub-step (window / (10 sub-steps * 64)).
# Usage: firmware/count.sh PLUGIN.so   (run from the repository root, after building firmware)
set -euo pipefail
plugin=$1
cd "$(dirname "$0")"
boards=("thumbv7em-none-eabihf mps2-an386 cortex-m4" "thumbv7m-none-eabi lm3s6965evb cortex-m3" "thumbv6m-none-eabi microbit cortex-m0")
for b in "${boards[@]}"; do
  set -- $b
  elf=target/$1/release/motes-firmware
  for pair in "bench_begin bench_end f32" "bench_q_begin bench_q_end q16.16"; do
    set -- $b $pair
    s=0x$(nm "$elf" | awk -v n="$4" '$3 == n {print $1}')
    e=0x$(nm "$elf" | awk -v n="$5" '$3 == n {print $1}')
    line=$(qemu-system-arm -cpu "$3" -machine "$2" -nographic -semihosting-config enable=on,target=native \
      -plugin "$plugin,start=$s,end=$e" -d plugin -kernel "$elf" 2>&1 | grep 'insncount:')
    window=$(sed -E 's/.*window=([0-9]+).*/\1/' <<<"$line")
    echo "$2 $6 window $window per-particle-substep $(awk -v w="$window" 'BEGIN {printf "%.1f", w / 640}')"
  done
done
