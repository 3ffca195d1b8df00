#!/usr/bin/env bash
# The test command of README.md: installs what the tests need, then runs them all.
#   IRFRONT_AARCH64=1   also cross-build for aarch64 and run the core tests under qemu
#   IRFRONT_ARAVIS=1    also stream from Aravis's fake GigE camera and survive its loss
#   IRFRONT_SLOW=1      also run the slow accuracy suites (many seeds, full-size frames)
#   IRFRONT_FUZZ=1      also run every cargo-fuzz target for FUZZ_SECONDS (10) each (nightly)
set -euo pipefail
cd "$(dirname "$0")/../.."
bash tools/scripts/setup.sh
# Disk before each stage, so a run that fills the disk says where.
disk() { echo "   (disk: $(df -h --output=avail . | tail -1 | tr -d ' ') free; target $(du -sh target 2>/dev/null | cut -f1))"; }

echo "== fmt"
cargo fmt --all --check
echo "== clippy"
cargo clippy --workspace --all-targets -- -D warnings
# The camera back-ends link system libraries (libaravis-dev; libclang-dev for the v4l
# bindings), which setup.sh installs; lint them whenever those are present.
if pkg-config --exists aravis-0.8 libusb-1.0 && ls /usr/lib/llvm-*/lib/libclang.so >/dev/null 2>&1; then
  echo "== clippy --features aravis,v4l"
  cargo clippy -p irfront --all-targets --features aravis,v4l -- -D warnings
else
  echo "== clippy --features aravis,v4l: skipped (libaravis-dev or libclang-dev missing)"
fi
echo "== rustdoc (every public item documented, no broken links)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
echo "== the aircraft build links only what flies (no simulator, bench, ground tools or Python caller)"
tree=$(cargo tree -p irfront --no-default-features --features aravis -e normal,build --prefix none)
if echo "$tree" | grep -E "^(irfront-sim|irfront-tools|irfront-testkit|ratatui|plotters|indicatif) "; then
  echo "the aircraft build links the crates above"; exit 1
fi
cargo build -q -p irfront --no-default-features
echo "== tests"
disk
cargo test --workspace

if [ "${IRFRONT_ARAVIS:-0}" = 1 ]; then
  echo "== aravis back-end against the fake GigE Vision camera (private network namespace): stream, camera loss"
  disk
  cargo test -p irfront --features aravis --test aravis_fake
fi

if [ "${IRFRONT_FUZZ:-0}" = 1 ]; then
  if cargo +nightly --version >/dev/null 2>&1; then
    echo "== fuzz (bounded run of every target)"
    disk
    FUZZ_SECONDS="${FUZZ_SECONDS:-10}" bash tools/scripts/fuzz.sh
  else
    echo "== fuzz: skipped (no nightly toolchain on this machine)"
  fi
fi

if [ "${IRFRONT_AARCH64:-0}" = 1 ]; then
  echo "== aarch64 cross build, tests under qemu"
  disk
  bash tools/scripts/aarch64.sh
fi
disk
echo "== all tests passed"
