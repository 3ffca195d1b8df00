#!/usr/bin/env bash
# Cross-compiles for the aircraft computer (aarch64) with Debian's rustc-web: runs the
# pipeline crates' tests under qemu-aarch64-static and builds the release `irfront`
# as it flies (no simulator: `--no-default-features`) with the `aravis` camera back-end, linked against libaravis-dev:arm64 through
# multiarch (PLATFORM.md). Without the :arm64 libraries it builds without the back-end.
set -euo pipefail
cd "$(dirname "$0")/../.."
export RUSTC=/usr/bin/rustc RUSTDOC=/usr/bin/rustdoc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="timeout 600 qemu-aarch64-static"
export CARGO_TARGET_DIR=target-aarch64
# pkg-config for the target only (host build scripts keep the host's libraries).
export PKG_CONFIG_ALLOW_CROSS=1
export PKG_CONFIG_LIBDIR_aarch64_unknown_linux_gnu=/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig
# The many-seed / many-set accuracy suites (IRFRONT_SLOW) run natively in test.sh; under
# qemu (~10× slower) the default suites check that the ARM build computes the same.
env -u IRFRONT_SLOW cargo test --target aarch64-unknown-linux-gnu -p irfront-core -p irfront-bundle -p irfront-calib
if PKG_CONFIG_LIBDIR=$PKG_CONFIG_LIBDIR_aarch64_unknown_linux_gnu pkg-config --exists aravis-0.8 libusb-1.0; then
  cargo build --target aarch64-unknown-linux-gnu --release -p irfront --no-default-features --features aravis
  BIN=target-aarch64/aarch64-unknown-linux-gnu/release/irfront
  echo "aarch64: $(file "$BIN" 2>/dev/null | cut -d, -f1-2)"
  # The binary must link the arm64 libaravis (ldd cannot run it; read its NEEDED list).
  aarch64-linux-gnu-readelf -d "$BIN" | grep -q 'libaravis-0.8' || { echo "aarch64: irfront does not link libaravis"; exit 1; }
  echo "aarch64: irfront built with the aravis back-end"
else
  echo "aarch64: libaravis-dev:arm64 missing; building without the aravis back-end"
  cargo build --target aarch64-unknown-linux-gnu --release -p irfront --no-default-features
  echo "aarch64: $(file target-aarch64/aarch64-unknown-linux-gnu/release/irfront 2>/dev/null | cut -d, -f1-2)"
fi
