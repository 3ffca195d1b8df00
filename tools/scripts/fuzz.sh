#!/usr/bin/env bash
# Runs every cargo-fuzz target in fuzz/ for a bounded time (nightly toolchain).
#   tools/scripts/fuzz.sh            short run: FUZZ_SECONDS (20) per target, for CI
#   tools/scripts/fuzz.sh long       FUZZ_SECONDS (600) per target
#   tools/scripts/fuzz.sh TARGET...  only those targets
# Installs cargo-fuzz when missing. Corpora persist in fuzz/corpus/<target> (seeded from
# fuzz/seeds/<target>); a crash leaves its input in fuzz/artifacts/<target>/ and fails
# the run: turn it into a regression test (fuzz/README.md) before fixing it.
# Build output goes to $CARGO_TARGET_DIR (default fuzz/target).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
cd "$ROOT/fuzz"

MODE=short
if [ "${1:-}" = long ]; then MODE=long; shift; fi
SECS=${FUZZ_SECONDS:-$([ $MODE = long ] && echo 600 || echo 20)}
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
  TARGETS=(pgm tiff rig_toml frames_csv plates_csv mavlink_command flight_toml mcap_log)
fi

command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
cargo +nightly fuzz build -O

fail=0
for t in "${TARGETS[@]}"; do
  mkdir -p "corpus/$t"
  [ -d "seeds/$t" ] && cp -n seeds/"$t"/* "corpus/$t/" 2>/dev/null || true
  echo "fuzz: $t for ${SECS} s"
  # -rss_limit_mb: an input that makes a reader allocate beyond a rig's frame fails.
  # irfront-log may decompress a chunk of up to 1 GiB (log::guard::MAX_CHUNK_UNCOMPRESSED);
  # every other reader is held to a rig's frame.
  rss=1024 malloc=256
  [ "$t" = mcap_log ] && rss=2560 malloc=1100
  if ! cargo +nightly fuzz run -O "$t" "corpus/$t" -- \
      -max_total_time="$SECS" -rss_limit_mb=$rss -malloc_limit_mb=$malloc -max_len=65536 \
      -print_final_stats=1 2>"$t.fuzz.log"; then
    echo "fuzz: $t FAILED (crash input in fuzz/artifacts/$t/):"
    grep -E "ERROR|panicked|SUMMARY" "$t.fuzz.log" | head -5
    fail=1
  else
    grep -E "stat::number_of_executed_units|cov:" "$t.fuzz.log" | tail -1 || true
  fi
done
exit $fail
