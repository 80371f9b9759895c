#!/usr/bin/env bash
# The long checks, apart from tests/run_all.sh because their tools build from source on a fresh machine
# (cargo-fuzz, cargo-mutants: several minutes each): a fixed-budget fuzz run of FMU-state
# deserialization (FUZZ_SECONDS per target, default 60), and the fixed mutation sample (shard 0 of 100
# of each crate's mutants and five cosim/ functions; every missed one must be explained, see
# docs/MUTATION.md). Needs what tests/run_all.sh builds and packages.
set -euo pipefail
cd "$(dirname "$0")/.."
bash packaging/bootstrap.sh
cargo run --release -q -p packaging -- --out dist
bash fuzz/run.sh "${FUZZ_SECONDS:-60}"
bash tests/mutation/run.sh --sample 100
