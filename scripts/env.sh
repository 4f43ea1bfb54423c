# Sourced by the scripts: one target directory that outlives any clone, so a machine that built once
# rebuilds incrementally.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/aibmi/target}"
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"
