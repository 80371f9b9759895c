"""The project's shell scripts run under `set -o pipefail`, where a pipeline into a reader that stops early
(`grep -q`, `head`) fails whenever the writer is still writing when the reader quits: the writer dies of
SIGPIPE and the pipeline's status is its 141. unzip writes its listing line by line, so
`unzip -l X | grep -q Y` failed on a loaded CI machine with the entry there. Such checks read a process
substitution (`grep -q Y <(command)`) or ask the command itself."""

import re
import subprocess

from conftest import ROOT

EARLY_QUITTING_READER = re.compile(r"\|\s*(grep\s+-[a-zA-Z]*q|head\b)")


def tracked_shell_scripts():
    names = subprocess.run(["git", "ls-files", "*.sh", ".ci/run"], cwd=ROOT, check=True, capture_output=True,
                           text=True).stdout.split()
    return [ROOT / name for name in names]


def test_no_pipefail_script_pipes_into_a_reader_that_quits_early():
    scripts = tracked_shell_scripts()
    assert any(path.name == "run_tests.sh" for path in scripts)
    offending = [
        f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
        for path in scripts if "pipefail" in path.read_text()
        for number, line in enumerate(path.read_text().splitlines(), 1)
        if not line.lstrip().startswith("#") and EARLY_QUITTING_READER.search(line)
    ]
    assert not offending, "\n".join(offending)


def test_the_pattern_finds_the_pipelines_that_failed():
    assert EARLY_QUITTING_READER.search('unzip -l "$fmu" | grep -q " binaries/aarch64-linux/" ||')
    assert EARLY_QUITTING_READER.search('rustup target list --installed | grep -qx "$target"')
    assert not EARLY_QUITTING_READER.search('grep -qx "$target" <(rustup target list --installed)')
