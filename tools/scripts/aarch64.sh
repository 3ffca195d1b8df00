#!/usr/bin/env bash
# Cross-compiles the pipeline crates for the aircraft computer (aarch64) with Debian's
# rustc-web and runs their tests under qemu-aarch64-static (PLATFORM.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
export RUSTC=/usr/bin/rustc RUSTDOC=/usr/bin/rustdoc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="timeout 600 qemu-aarch64-static"
export CARGO_TARGET_DIR=target-aarch64
cargo test --target aarch64-unknown-linux-gnu -p irfront-core -p irfront-bundle -p irfront-calib
cargo build --target aarch64-unknown-linux-gnu --release -p irfront
echo "aarch64: $(file target-aarch64/aarch64-unknown-linux-gnu/release/irfront 2>/dev/null | cut -d, -f1-2)"
