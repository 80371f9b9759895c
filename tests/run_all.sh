#!/usr/bin/env bash
# All the tests: build, package the FMUs and the SSP of the loop (which the Rust master's tests and the
# fmpy tests run), the Rust unit, C-ABI and master tests, then the fmpy tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bash packaging/bootstrap.sh
cargo build --release --workspace
cargo run --release -q -p packaging -- --out dist
cargo test --release --workspace
.venv/bin/python -m pytest tests -q
