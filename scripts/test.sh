#!/usr/bin/env bash
# The test command: installs what is missing, checks formatting, builds once (the dev profile, optimised),
# runs clippy with warnings as errors, and runs every test of the workspace.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
./scripts/setup.sh
start=$(date +%s)
cargo fmt --all --check
cargo build --workspace --all-targets
built=$(date +%s)
cargo clippy --workspace --all-targets -- -D warnings
linted=$(date +%s)
cargo test --workspace --no-fail-fast
end=$(date +%s)
echo "build: $((built - start)) s, clippy: $((linted - built)) s, tests: $((end - linted)) s, total: $((end - start)) s"
