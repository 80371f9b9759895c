#!/usr/bin/env bash
# All the tests: the Rust unit and C-ABI tests, then the FMUs packaged and checked with fmpy.
set -euo pipefail
cd "$(dirname "$0")/.."
bash packaging/bootstrap.sh
cargo build --release --workspace
cargo test --release --workspace
cargo run --release -q -p packaging -- --out dist
.venv/bin/python -m pytest tests -q
