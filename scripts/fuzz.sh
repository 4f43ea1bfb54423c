#!/usr/bin/env bash
# The long fuzz run: every door's fuzz targets (fuzz/src/doors/) for MINUTES in all (default 10), two
# at a time, then the inputs each took and the total. A crash saves its input under
# $CARGO_TARGET_DIR/fuzz-crashes/ and the run fails; commit the input to the door's corpus with the fix.
#   scripts/fuzz.sh [MINUTES]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
./scripts/setup.sh
minutes=${1:-10}
threads=2
cargo build --workspace --all-targets
targets=$(cargo test --workspace --lib -- doors:: --list 2>/dev/null | grep -c ': test$' || true)
targets=$((targets - 1)) # write_seeds is ignored
per_target_ms=$((minutes * 60000 * threads / targets))
crashes="$CARGO_TARGET_DIR/fuzz-crashes"
log="$CARGO_TARGET_DIR/fuzz-$(date +%Y%m%d-%H%M%S).log"
echo "fuzz: $targets targets, $((per_target_ms / 1000)) s each, $threads at a time; log $log"
set +e
AIBMI_FUZZ_CRASHES="$crashes" BOLERO_RANDOM_TEST_TIME_MS=$per_target_ms \
    cargo test --workspace --lib -- doors:: --nocapture --test-threads $threads >"$log" 2>&1
status=$?
set -e
grep -a -E '^door [a-z_]+: [0-9]+ inputs' "$log" | sort | awk '
    { sub(":", "", $2); printf "%-26s %12s inputs %10s opened %12s refused\n", $2, $3, $5, $7; n += $3 }
    END { printf "%-26s %12d inputs\n", "total", n }'
grep -a -E '^door .*(a panic|allocation bound|hung)|^test .* FAILED' "$log" || true
if [ $status -ne 0 ]; then
    echo "fuzz: FAILED (status $status): crashing inputs are in $crashes; see $log" >&2
    exit $status
fi
echo "fuzz: 0 crashes"
