#!/usr/bin/env bash
# The win64 FMUs under Wine, driven by Windows builds of the project's own hosts:
#   1. the C-ABI conformance suite of each FMU (its tests/c_abi.rs, cross-built, run by tests/wine/run.sh);
#   2. the closed loop from dist/GyroscopeLoop.ssp (its win64 binaries) by the Windows cosim-master,
#      whose trace at T = 1 must be the native run's byte for byte; and the FMI 3 loop from
#      dist/fmi3/GyroscopeLoop.ssp (its x86_64-windows binaries), with and without early return, likewise;
#      with the balanced memory design (memory = 4) too.
# Needs the packaged archives (cargo run -p packaging) and what packaging/bootstrap.sh installs.
set -euo pipefail
cd "$(dirname "$0")/../.."
target=x86_64-pc-windows-gnu
export CARGO_TARGET_X86_64_PC_WINDOWS_GNU_RUNNER="$PWD/tests/wine/run.sh"
# The FMU crates, from the catalog (package-fmus --list: identifier, package, archive).
mapfile -t packages < <(cargo run --release -q -p packaging -- --list | awk '{print "-p"; print $2}')
((${#packages[@]})) || { echo "package-fmus --list named no FMU" >&2; exit 1; }
cargo test --release --target "$target" "${packages[@]}" --test c_abi
cargo build --release --target "$target" -p packaging --bin cosim-master
cargo build --release -p packaging --bin cosim-master
out=target/wine/traces
mkdir -p "$out"
# A case: parameter sets, and settings as ELEMENT.VARIABLE=VALUE (memory = 4: the balanced design, whose
# eigendecomposition must give the same bits on Windows too).
for case in "paper" "fosmc_stc disturbance" "fosmc alternative_gains" "paper controller.memory=4"; do
    args=()
    for word in $case; do
        if [[ $word == *=* ]]; then args+=(--set "$word"); else args+=(--parameter-set "$word"); fi
    done
    name="${case// /+}"
    target/release/cosim-master "${args[@]}" --stop 1 --out "$out/$name.linux64.csv" >/dev/null
    tests/wine/run.sh "target/$target/release/cosim-master.exe" "${args[@]}" --stop 1 --out "$out/$name.win64.csv" >/dev/null
    if ! cmp -s "$out/$name.linux64.csv" "$out/$name.win64.csv"; then
        echo "the closed loop ($case) differs between linux64 and win64:"
        cmp "$out/$name.linux64.csv" "$out/$name.win64.csv" || true
        exit 1
    fi
    echo "closed loop ($case), T = 1: linux64 and win64 traces identical ($(wc -l <"$out/$name.linux64.csv") rows)"
done
for case in "--step 1e-4" "--step 1e-3 --early-return" "--step 1e-4 --set controller.memory=4"; do
    name="fmi3$(echo "$case" | tr -d ' -')"
    # shellcheck disable=SC2086
    target/release/cosim-master --ssp dist/fmi3/GyroscopeLoop.ssp $case --stop 1 --out "$out/$name.x86_64-linux.csv" >/dev/null
    # shellcheck disable=SC2086
    tests/wine/run.sh "target/$target/release/cosim-master.exe" --ssp dist/fmi3/GyroscopeLoop.ssp $case --stop 1 \
        --out "$out/$name.x86_64-windows.csv" >/dev/null
    if ! cmp -s "$out/$name.x86_64-linux.csv" "$out/$name.x86_64-windows.csv"; then
        echo "the FMI 3 closed loop ($case) differs between x86_64-linux and x86_64-windows:"
        cmp "$out/$name.x86_64-linux.csv" "$out/$name.x86_64-windows.csv" || true
        exit 1
    fi
    echo "FMI 3 closed loop ($case), T = 1: x86_64-linux and x86_64-windows traces identical ($(wc -l <"$out/$name.x86_64-linux.csv") rows)"
done
