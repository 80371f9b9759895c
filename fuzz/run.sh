#!/usr/bin/env bash
# Fuzzes FMU-state deserialization of both models and the masters' SSP reader for a fixed budget each
# (seconds, default 60):
#   bash fuzz/run.sh [seconds]
# cargo fuzz passes flags that stable rustc accepts only with RUSTC_BOOTSTRAP=1; the machine has one
# stable toolchain. A crash, abort, hang (10 s per input) or more than 2 GB is a finding: the run fails
# and libFuzzer writes the input under fuzz/artifacts/.
set -euo pipefail
cd "$(dirname "$0")"
seconds="${1:-60}"
command -v cargo-fuzz >/dev/null 2>&1 || cargo install --locked cargo-fuzz@0.13.2
export RUSTC_BOOTSTRAP=1
for target in plant_state controller_state ssp_reader; do
    mkdir -p "corpus/$target"
    status=0
    cargo fuzz run --sanitizer none --release "$target" "corpus/$target" -- \
        -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 >"$target.log" 2>&1 || status=$?
    echo "fuzz $target: exit $status"
    grep -E "^(Done|stat::number_of_executed_units|stat::peak_rss_mb)|panicked|SUMMARY|ERROR" "$target.log" || true
    if [ "$status" -ne 0 ]; then tail -40 "$target.log"; exit "$status"; fi
done
