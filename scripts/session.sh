#!/usr/bin/env bash
# The main job: a simulated session on the single-machine default manifest. Extra arguments go to
# `aibmi run` (e.g. --duration-s 60, --out DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
./scripts/setup.sh
cargo build --bin aibmi
exec "$CARGO_TARGET_DIR/debug/aibmi" run --manifest deploy/single.toml "$@"
