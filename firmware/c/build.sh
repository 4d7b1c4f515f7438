#!/usr/bin/env bash
# Builds the C reference for the Cortex-M4F (hard float) and Cortex-M0 (soft float) boards with
# Debian's gcc-arm-none-eabi at -O2. Usage: firmware/c/build.sh OUTDIR
set -euo pipefail
out=$1; here=$(dirname "$0"); mkdir -p "$out"
arm-none-eabi-gcc -O2 -mthumb -mcpu=cortex-m4 -mfloat-abi=hard -mfpu=fpv4-sp-d16 -nostdlib -ffreestanding \
  -T "$here/link.ld" "$here/lattice.c" -lgcc -o "$out/lattice-m4f.elf"
arm-none-eabi-gcc -O2 -mthumb -mcpu=cortex-m3 -nostdlib -ffreestanding \
  -T "$here/link.ld" "$here/lattice.c" -lgcc -o "$out/lattice-m3.elf"
arm-none-eabi-gcc -O2 -mthumb -mcpu=cortex-m0 -nostdlib -ffreestanding \
  -T "$here/link.ld" "$here/lattice.c" -lgcc -o "$out/lattice-m0.elf"
