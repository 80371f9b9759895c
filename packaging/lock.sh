#!/usr/bin/env bash
# Regenerates requirements.lock, the hashed lock file packaging/bootstrap.sh installs from
# (pip install --require-hashes), from the direct requirements: requirements.txt and the mutation
# tools' tests/mutation/requirements.txt. Run it after changing either, and commit the lock.
# It resolves for the machine it runs on (CPython 3.11, linux x86_64, as the project's machines).
set -euo pipefail
cd "$(dirname "$0")/.."
tools="$(mktemp -d)"
trap 'rm -rf "$tools"' EXIT
python3 -m venv "$tools"
"$tools/bin/pip" install -q pip-tools==7.4.1
"$tools/bin/pip-compile" -q --generate-hashes --allow-unsafe --strip-extras --no-header --annotate --no-emit-find-links \
    --output-file requirements.lock requirements.txt tests/mutation/requirements.txt
echo "wrote requirements.lock ($(grep -c '==' requirements.lock) packages)"
