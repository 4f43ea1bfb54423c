#!/usr/bin/env bash
# Installs what AI-BMI needs on this machine beyond the Rust toolchain: the Python packages the test
# fixtures and reference checks use (numpy, scipy, pyedflib, MNE, pylsl with its liblsl), the
# network-namespace tools the LSL test uses, and OpenCV with clang (the camera and vision
# detector). Safe to run again: it only installs what is missing.
set -euo pipefail

log() { printf '[setup] %s\n' "$*" >&2; }

need_apt=()
command -v unshare >/dev/null 2>&1 || need_apt+=(util-linux)
command -v ip >/dev/null 2>&1 || need_apt+=(iproute2)
command -v python3 >/dev/null 2>&1 || need_apt+=(python3 python3-pip)
# OpenCV (the camera and the vision detector) and the clang the opencv crate generates its bindings with.
[ -e /usr/include/opencv4/opencv2/core.hpp ] || need_apt+=(libopencv-dev)
command -v clang >/dev/null 2>&1 || need_apt+=(clang)
ls /usr/lib/llvm-*/lib/libclang.so* >/dev/null 2>&1 || need_apt+=(libclang-dev)
if [ ${#need_apt[@]} -gt 0 ]; then
    log "installing system packages: ${need_apt[*]}"
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need_apt[@]}"
fi

# Python packages for fixtures and reference checks (never needed at run time).
if ! python3 -c "import numpy, scipy, pyedflib, mne, pylsl" >/dev/null 2>&1; then
    log "installing Python packages: numpy scipy pyedflib mne pylsl"
    python3 -m pip install --quiet --disable-pip-version-check \
        "numpy>=1.26" "scipy>=1.11" "pyedflib>=0.1.38" "mne>=1.6" "pylsl>=1.16" \
        || python3 -m pip install --quiet --disable-pip-version-check --break-system-packages \
        "numpy>=1.26" "scipy>=1.11" "pyedflib>=0.1.38" "mne>=1.6" "pylsl>=1.16"
fi
log "ready"
