#!/usr/bin/env bash
# The main job: install what is missing, build the FMUs and the native master, package the FMUs and the
# loop's SSP, then run the closed loop with the paper's parameters (both laws, robustness runs,
# alternative gains, Jacobi and extrapolating masters), the checks, and three sweeps on a Dask
# LocalCluster, writing results/, docs/figures/ and docs/REPRODUCTION.md. Arguments go to cosim.main
# (--full: full-size sweeps; --help for the rest).
set -euo pipefail
cd "$(dirname "$0")/.."
echo "main job: bootstrap and build (on a fresh machine 10 to 15 min: Debian packages, the Rust and win64" \
    "builds), then about 2 min of runs on 2 cores (quick sweeps; --full adds about 4 min); it prints its own" \
    "estimate for this machine once built"
bash packaging/bootstrap.sh
# package-fmus builds the FMUs' cdylibs for each platform; this builds it and the native master the
# sweeps run (both are binaries of the composition root).
cargo build --release -q -p packaging
cargo run --release -q -p packaging -- --out dist
.venv/bin/python -m cosim.main "$@"
