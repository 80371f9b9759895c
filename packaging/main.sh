#!/usr/bin/env bash
# The main job: build and package both FMUs, then run the closed loop with the paper's parameters
# (both laws, robustness runs, alternative gains, Jacobi master, extrapolating master) and three sweeps on a
# Dask LocalCluster (fabricated parts with both gain sets, a gain study), writing results/, docs/figures/ and
# docs/REPRODUCTION.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bash packaging/bootstrap.sh
cargo run --release -q -p packaging -- --out dist
.venv/bin/python -m cosim.main "$@"
