#!/usr/bin/env bash
# Mutation testing (cargo mutants) of the model crates, the fractional crate and the framework, each
# mutant tested by its own crate's tests and those of the crates built on it; then docs/MUTATION.md.
#   bash tests/mutation/run.sh                  # every mutant of every crate, then cosim/ with mutmut
#                                               # (tests/mutation/run_python.sh): hours on 2 cores
#   bash tests/mutation/run.sh --sample N       # shard 0 of N of each crate, mutated in place, and a fixed
#                                               # set of cosim/'s functions (what CI runs, N = 100); writes
#                                               # target/mutation-sample/MUTATION-sample.md
#   bash tests/mutation/run.sh --only CRATE ... # these crates again (with --sample N: a shard of them),
#                                               # keeping the other crates' results
#   bash tests/mutation/run.sh --retest CRATE REGEX  # the crate's mutants matching REGEX again, after a fix:
#                                               # their outcomes replace those of the crate's last run, and
#                                               # the run's mutants REGEX matches that no longer exist go
# Shards are round-robin (mutant i in shard i % N), so shard 0 of 100 lies within shard 0 of 4.
# docs/MUTATION.md says for each crate whether all its mutants or a shard were run. The run fails when a
# missed mutant is not explained in tests/mutation/explained.toml.
set -euo pipefail
cd "$(dirname "$0")/../.."
shards=""
only=()
retest=""
while [ $# -gt 0 ]; do
    case "$1" in
        --sample) shards="${2:?--sample needs the number of shards}"; shift 2 ;;
        --only) only+=("${2:?--only needs a crate}"); shift 2 ;;
        --retest) retest="${2:?--retest needs a crate}"; retest_re="${3:?--retest needs a regex}"; shift 3 ;;
        *) echo "unknown option $1"; exit 2 ;;
    esac
done
command -v cargo-mutants >/dev/null 2>&1 || cargo install --locked cargo-mutants@27.1.0
# crate: the packages whose tests run for each of its mutants.
targets=(
    "gyroscope-dynamics:gyroscope-dynamics,fmu-plant"
    "fmu-plant:fmu-plant"
    "fmu-controller:fmu-controller"
    "fractional:fractional,fmu-controller"
    "fmi2-framework:fmi2-framework,fmu-plant,fmu-excitation,fmu-controller"
)
out=target/mutation
# The sample's results go apart, so that running the tests leaves the full run's results in place.
if [ -n "$shards" ] && [ ${#only[@]} -eq 0 ]; then out=target/mutation-sample; fi
# cosim/'s fixed sample: every mutant of these functions (mutmut names; run_python.sh runs them).
python_sample=("cosim.metrics.*" "cosim.closed_loop.x_communication_points*" "cosim.closed_loop.x_exchange_order*"
               "cosim.report.x_sweep_values*" "cosim.sweep.x_grid*")
if [ -n "$retest" ]; then
    for target in "${targets[@]}"; do
        [ "${target%%:*}" = "$retest" ] || continue
        args=(--package "$retest" --profile mutants --no-shuffle --timeout-multiplier 3 --jobs 2 --re "$retest_re" -o "$out/$retest.rerun")
        tests="${target#*:}"
        for package in ${tests//,/ }; do args+=(--test-package "$package"); done
        rm -rf "${out:?}/$retest.rerun"
        printf '%s\n' "$retest_re" >"$out/$retest.rerun.regex"
        status=0
        cargo mutants "${args[@]}" >"$out/$retest.rerun.log" 2>&1 || status=$?
        tail -1 "$out/$retest.rerun.log"
        if [ "$status" -ne 0 ] && [ "$status" -ne 2 ] && [ "$status" -ne 3 ]; then exit "$status"; fi
    done
    exec .venv/bin/python tests/mutation/report.py --results "$out" --out docs/MUTATION.md --check
fi
if [ ${#only[@]} -eq 0 ]; then rm -rf "$out"; fi
mkdir -p "$out"
for target in "${targets[@]}"; do
    crate="${target%%:*}"
    tests="${target#*:}"
    if [ ${#only[@]} -gt 0 ] && [[ ! " ${only[*]} " == *" $crate "* ]]; then continue; fi
    rm -rf "${out:?}/$crate" "${out:?}/$crate.rerun" "${out:?}/$crate.rerun.regex"
    args=(--package "$crate" --profile mutants --no-shuffle --timeout-multiplier 3 -o "$out/$crate")
    for package in ${tests//,/ }; do args+=(--test-package "$package"); done
    if [ -n "$shards" ] && [ ${#only[@]} -eq 0 ]; then
        # A clean checkout (CI): build once in target/ for all crates instead of once per copy.
        args+=(--in-place)
    else
        # Two copies build and test two mutants at once: one mutant's tests leave a core idle.
        args+=(--jobs 2)
    fi
    if [ -n "$shards" ]; then
        args+=(--shard "0/$shards" --sharding round-robin)
        echo "shard 0 of $shards" >"$out/$crate.scope"
    else
        echo "all" >"$out/$crate.scope"
    fi
    status=0
    cargo mutants "${args[@]}" >"$out/$crate.log" 2>&1 || status=$?
    # 0: all caught; 2: some missed; 3: some timed out. The report judges those; anything else failed.
    if [ "$status" -ne 0 ] && [ "$status" -ne 2 ] && [ "$status" -ne 3 ]; then
        tail -30 "$out/$crate.log"
        echo "cargo mutants on $crate failed ($status)"
        exit "$status"
    fi
    tail -1 "$out/$crate.log"
done
if [ -n "$shards" ] && [ ${#only[@]} -eq 0 ]; then
    MUTATION_OUT="$out" bash tests/mutation/run_python.sh "${python_sample[@]}"
    .venv/bin/python tests/mutation/report.py --results "$out" --out "$out/MUTATION-sample.md" --check \
        --command "bash tests/mutation/run.sh --sample $shards"
else
    if [ ${#only[@]} -eq 0 ]; then bash tests/mutation/run_python.sh; fi
    .venv/bin/python tests/mutation/report.py --results "$out" --out docs/MUTATION.md --check
fi
