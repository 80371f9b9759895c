#!/usr/bin/env bash
# Installs what the project needs on a fresh machine: system packages (only where missing) and the
# Python venv from the pinned requirements. Safe to run again: it does nothing that is already done.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
command -v cc >/dev/null 2>&1 || need_apt+=(gcc libc6-dev)
python3 -c 'import venv, ensurepip' >/dev/null 2>&1 || need_apt+=(python3-venv)
command -v valgrind >/dev/null 2>&1 || need_apt+=(valgrind)
command -v c++ >/dev/null 2>&1 || need_apt+=(g++)  # libFuzzer, built by cargo fuzz
# The win64 binaries: Debian's mingw-w64 links them; Wine runs the Windows tests.
command -v x86_64-w64-mingw32-gcc >/dev/null 2>&1 || need_apt+=(gcc-mingw-w64-x86-64)
command -v wine >/dev/null 2>&1 || need_apt+=(wine wine64)
if ((${#need_apt[@]})); then
    echo "bootstrap: installing ${need_apt[*]}"
    apt-get update -qq && apt-get install -y -qq "${need_apt[@]}"
fi

if ! rustup target list --installed | grep -qx x86_64-pc-windows-gnu; then
    echo "bootstrap: adding the Rust target x86_64-pc-windows-gnu"
    rustup target add x86_64-pc-windows-gnu
fi

if [[ ! -x .venv/bin/python ]] || ! cmp -s requirements.txt .venv/requirements.installed; then
    echo "bootstrap: creating .venv from requirements.txt"
    python3 -m venv .venv
    .venv/bin/pip install -q --upgrade pip
    .venv/bin/pip install -q -r requirements.txt
    cp requirements.txt .venv/requirements.installed
fi
