#!/usr/bin/env bash
# All the tests: build, package the FMUs and the SSP of the loop (which the Rust master's tests and the
# fmpy tests run), the Rust unit, C-ABI, property-based and master tests, the fmpy tests, the win64
# binaries under Wine (conformance suites, and the closed loop identical to linux64's), then the
# memory checks: valgrind memcheck over 1,000 lives and 100 loads of each FMU, and a fixed-budget fuzz
# run of FMU-state deserialization (FUZZ_SECONDS per target, default 60), and the fixed mutation sample
# (shard 0 of 100 of each crate's mutants; every missed one must be explained, see docs/MUTATION.md).
set -euo pipefail
cd "$(dirname "$0")/.."
bash packaging/bootstrap.sh
cargo build --release --workspace
cargo run --release -q -p packaging -- --out dist
cargo run --release -q -p packaging --bin cross-check -- --dist dist --out dist/cross-check
cargo test --release --workspace
.venv/bin/python -m pytest tests -q
bash tests/wine/run_tests.sh
valgrind --quiet --leak-check=full --errors-for-leak-kinds=definite --error-exitcode=1 \
    target/release/lifecycle --dist dist
bash fuzz/run.sh "${FUZZ_SECONDS:-60}"
bash tests/mutation/run.sh --sample 100
