#!/usr/bin/env bash
# Mutation testing of cosim/ with mutmut (configured in setup.cfg), the results written to
# target/mutation/python.txt for tests/mutation/report.py:
#   bash tests/mutation/run_python.sh                 # every mutant of cosim/
#   bash tests/mutation/run_python.sh "cosim.gains*"  # the named mutants only
# Needs the packaged FMUs and the native master (bash tests/run_all.sh builds them).
set -euo pipefail
cd "$(dirname "$0")/../.."
.venv/bin/pip install -q -r tests/mutation/requirements.txt
patterns=("$@")
if [ ${#patterns[@]} -eq 0 ]; then
    patterns=("cosim.*")
fi
rm -rf target/mutmut
# mutmut copies single files without their folders: the native master and the report template need theirs first.
mkdir -p target/mutmut/target/release target/mutmut/docs target/mutation
# A mutant that grows a list without end fails on memory (8 GiB of address space) instead of the machine.
(ulimit -v 8388608 && .venv/bin/mutmut run --max-children 2 "${patterns[@]}") >target/mutation/mutmut.log 2>&1 || true
.venv/bin/mutmut results --all true >target/mutation/python.txt.new && mv target/mutation/python.txt.new target/mutation/python.txt
printf '%s\n' "${patterns[@]}" >target/mutation/python.scope
grep -c ": killed" target/mutation/python.txt | sed 's/^/killed: /'
