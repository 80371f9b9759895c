#!/usr/bin/env bash
# The aarch64-linux binaries of the FMI 3 archives under qemu-user, driven by aarch64 builds of the
# project's own hosts:
#   1. the C-ABI conformance suites of each FMU, FMI 2 and FMI 3 faces (its tests/c_abi.rs, cross-built,
#      run by qemu-aarch64: the runner of .cargo/config.toml);
#   2. the closed loop from dist/fmi3/GyroscopeLoop.ssp (its aarch64-linux binaries) by the aarch64
#      cosim-master, whose trace at T = 1 must be the x86_64 run's byte for byte, with and without early
#      return, and with the balanced memory design (memory = 4).
# Needs the packaged archives and what packaging/bootstrap.sh installs; without them it fails, saying why.
set -euo pipefail
cd "$(dirname "$0")/../.."
target=aarch64-unknown-linux-gnu
for tool in aarch64-linux-gnu-gcc qemu-aarch64; do
    command -v "$tool" >/dev/null || { echo "aarch64 tests: $tool is missing (packaging/bootstrap.sh installs it)" >&2; exit 1; }
done
grep -qx "$target" <(rustup target list --installed) ||
    { echo "aarch64 tests: the Rust target $target is missing (packaging/bootstrap.sh adds it)" >&2; exit 1; }
for fmu in dist/fmi3/*.fmu; do
    unzip -Z1 "$fmu" "binaries/aarch64-linux/*" >/dev/null 2>&1 ||
        { echo "aarch64 tests: $fmu carries no aarch64-linux binary (see the packaging's output)" >&2; exit 1; }
done
mapfile -t packages < <(cargo run --release -q -p packaging -- --list | awk '{print "-p"; print $2}')
((${#packages[@]})) || { echo "package-fmus --list named no FMU" >&2; exit 1; }
cargo test --release --target "$target" "${packages[@]}" --test c_abi
cargo build --release --target "$target" -p packaging --bin cosim-master
cargo build --release -p packaging --bin cosim-master
out=target/aarch64/traces
mkdir -p "$out"
for case in "--step 1e-4" "--step 1e-3 --early-return" "--step 1e-4 --set controller.memory=4"; do
    name="$(echo "$case" | tr -d ' -')"
    # shellcheck disable=SC2086
    target/release/cosim-master --ssp dist/fmi3/GyroscopeLoop.ssp $case --stop 1 --out "$out/$name.x86_64.csv" >/dev/null
    # shellcheck disable=SC2086
    qemu-aarch64 -L /usr/aarch64-linux-gnu "target/$target/release/cosim-master" --ssp dist/fmi3/GyroscopeLoop.ssp \
        $case --stop 1 --out "$out/$name.aarch64.csv" >/dev/null
    if ! cmp -s "$out/$name.x86_64.csv" "$out/$name.aarch64.csv"; then
        echo "the FMI 3 closed loop ($case) differs between x86_64-linux and aarch64-linux:"
        cmp "$out/$name.x86_64.csv" "$out/$name.aarch64.csv" || true
        exit 1
    fi
    echo "FMI 3 closed loop ($case), T = 1: x86_64-linux and aarch64-linux traces identical ($(wc -l <"$out/$name.x86_64.csv") rows)"
done
