#!/usr/bin/env bash
# All the tests: the code's layout and lints (rustfmt, clippy), build, package the FMUs and the SSP of the
# loop (which the Rust master's tests and the fmpy tests run), the Rust unit, C-ABI, property-based and
# master tests, the fmpy tests and the examples, the win64 binaries under Wine and the aarch64-linux ones
# under qemu-user (conformance suites of both FMI faces, and the closed loops identical to x86_64-linux's),
# then valgrind memcheck over 1,000 lives and 100 loads of each FMU.
# Before the tests, the instruction counts of the hot paths against the recorded ones (benchmarks/INSTRUCTIONS.md).
# The long checks (fuzzing, the mutation sample) are tests/run_long.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
bash packaging/bootstrap.sh
cargo fmt --all --check
(cd fuzz && cargo fmt --check)
cargo clippy --workspace --all-targets --release -q -- -D warnings
cargo build --release --workspace
cargo run --release -q -p packaging -- --out dist
cargo run --release -q -p packaging --bin cross-check -- --dist dist --out dist/cross-check
# Instruction counts of the hot paths (callgrind): a count more than 10 % over benchmarks/instructions.json fails.
target/release/instructions --check
cargo test --release --workspace
.venv/bin/python -m pytest tests -q
bash tests/wine/run_tests.sh
bash tests/aarch64/run_tests.sh
valgrind --quiet --leak-check=full --errors-for-leak-kinds=definite --error-exitcode=1 \
    target/release/lifecycle --dist dist
