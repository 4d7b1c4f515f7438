#!/usr/bin/env bash
# Per-function stack frames (-Z emit-stack-sizes, nightly) of a firmware program, largest first.
# Report only (budgets.sh enforces the painted high-water mark).
#   firmware/stack-sizes.sh [BIN] [TARGET BOARD-FEATURE]
# Default: step-size (the f32 8 x 8 lattice Forward Euler step) on thumbv7em-none-eabihf;
# e.g. `firmware/stack-sizes.sh readme-cloth thumbv6m-none-eabi board-microbit` for the
# README's example on the Cortex-M0.
set -euo pipefail
cd "$(dirname "$0")"
bin="${1:-step-size}" target="${2:-thumbv7em-none-eabihf}" board="${3:-board-mps2-an386}"
rustup +nightly target add "$target" >/dev/null 2>&1 || true
cargo +nightly rustc -q --release --target "$target" --features "$board" --bin "$bin" \
  --target-dir target/stack-sizes -- -Z emit-stack-sizes
readobj=$(find "$(rustc --print sysroot)" -name llvm-readobj | head -n 1)
"$readobj" --stack-sizes "target/stack-sizes/$target/release/$bin" |
  grep -E "^ *(Functions|Size):" | paste - - |
  sed -E 's/.*Functions: \[([^]]*)\].*Size: (0x[0-9a-fA-F]+).*/\2 \1/' |
  while read -r size name; do printf '%6d  %s\n' "$((size))" "$name"; done | sort -rn
