#!/usr/bin/env bash
# The main job: a simulated study day (`aibmi session`) on the embedded single-machine default: open loop,
# decoder training, decorrelated block, center-out blocks with CLDA, evaluation blocks; prints and writes
# metrics.json. Extra arguments go to `aibmi session` (e.g. --seed 2, --days 5, --out DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
./scripts/setup.sh
# the very build the test command makes (same crates, same features): the two commands share it, and
# neither rebuilds what the other built
cargo build --workspace --all-targets
exec "$CARGO_TARGET_DIR/debug/aibmi" session "$@"
