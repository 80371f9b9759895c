#!/usr/bin/env bash
# Mutation testing of cosim/ with mutmut (configured in setup.cfg), the results written to
# $MUTATION_OUT/python.txt (default target/mutation) for tests/mutation/report.py:
#   bash tests/mutation/run_python.sh                    # every mutant of cosim/
#   bash tests/mutation/run_python.sh "cosim.gains*"     # the named mutants only
#   bash tests/mutation/run_python.sh --rerun "cosim.sweep.*"   # those again after tests were added: their
#                                                        # outcomes replace the last run's (python.rerun*.txt,
#                                                        # applied in the order they ran)
# Needs the packaged FMUs and the native master (bash tests/run_all.sh builds them).
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${MUTATION_OUT:-target/mutation}"
name=python
if [ "${1:-}" = "--rerun" ]; then
    shift
    [ $# -gt 0 ] || { echo "--rerun needs the patterns of the mutants to run again"; exit 2; }
    name=python.rerun
    k=2
    while [ -e "$out/$name.txt" ]; do name="python.rerun$k"; k=$((k + 1)); done
else
    rm -f "$out"/python.rerun*
fi
# mutmut comes with the project's venv (requirements.lock, installed by packaging/bootstrap.sh).
patterns=("$@")
if [ ${#patterns[@]} -eq 0 ]; then
    patterns=("cosim.*")
fi
rm -rf target/mutmut
# mutmut copies single files without their folders: the native master and the report template need theirs first.
mkdir -p target/mutmut/target/release target/mutmut/docs "$out"
started=$(date +%s)
# A mutant that grows a list without end fails on memory (8 GiB of address space) instead of the machine.
(ulimit -v 8388608 && .venv/bin/mutmut run --max-children 2 "${patterns[@]}") >"$out/$name.log" 2>&1 || true
.venv/bin/mutmut results --all true >"$out/$name.txt.new" && mv "$out/$name.txt.new" "$out/$name.txt"
printf '%s\n' "${patterns[@]}" >"$out/$name.scope"
echo $(( $(date +%s) - started )) >"$out/$name.seconds"
grep -c ": killed" "$out/$name.txt" | sed 's/^/killed: /'
