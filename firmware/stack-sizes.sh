#!/usr/bin/env bash
# Per-function stack frames (-Z emit-stack-sizes, nightly) of the step-size program: the f32
# 8 x 8 lattice Forward Euler step, thumbv7em-none-eabihf. Report only (budgets.sh enforces the
# painted high-water mark). Usage: firmware/stack-sizes.sh
set -euo pipefail
cd "$(dirname "$0")"
rustup +nightly target add thumbv7em-none-eabihf >/dev/null 2>&1 || true
cargo +nightly rustc -q --release --target thumbv7em-none-eabihf --features board-mps2-an386 --bin step-size \
  --target-dir target/stack-sizes -- -Z emit-stack-sizes
readobj=$(find "$(rustc --print sysroot)" -name llvm-readobj | head -n 1)
"$readobj" --stack-sizes target/stack-sizes/thumbv7em-none-eabihf/release/step-size |
  grep -E "^ *(Functions|Size):" | paste - - |
  sed -E 's/.*Functions: \[([^]]*)\].*Size: (0x[0-9a-fA-F]+).*/\2 \1/' |
  while read -r size name; do printf '%6d  %s\n' "$((size))" "$name"; done | sort -rn
