"""Writes docs/MUTATION.md from the outcomes of `cargo mutants` runs (one output folder per crate) and the
reasons kept in tests/mutation/explained.toml.

Each missed mutant must be explained there: either equivalent (with the reason no test can tell it from
the original), or caught by a named test that was added for it. `--check` fails when a missed mutant has
no explanation, or when a mutant said to be caught by a test was missed in this run.
"""

import argparse
import datetime
import json
import re
import pathlib
import sys
import tomllib

def key(name):
    """A mutant's name without its line and column, which move when code above it changes: the file,
    the replacement and the function say which mutant it is."""
    return re.sub(r"^([^:]+):\d+:\d+:", r"\1:", name)


class Explanations:
    """The explanations of one section of explained.toml, matched to a run's mutants. A name without its
    line and column matches when the run has one mutant of that file, replacement and function; where it
    has several (the same replacement twice in one function), only the full name says which one, and a
    line-less explanation is ambiguous."""

    def __init__(self, section, run_names):
        self.exact = dict(section)
        self.loose = {key(k): v for k, v in section.items()}
        self.shared = set()
        seen = set()
        for name in run_names:
            if key(name) in seen:
                self.shared.add(key(name))
            seen.add(key(name))

    def lookup(self, name):
        """(explanation or None, problem or None) for a mutant of the run."""
        if name in self.exact:
            return self.exact[name], None
        if key(name) in self.loose:
            if key(name) in self.shared:
                return None, f"several mutants are `{key(name)}`: explain each by its full name, with line and column: {name}"
            return self.loose[key(name)], None
        return None, None


SUMMARIES = {"CaughtMutant": "caught", "MissedMutant": "missed", "Unviable": "unviable", "Timeout": "timeout"}


def read_run(folder):
    """(per-outcome mutant names, test packages, start, end) of one crate's mutants.out."""
    data = json.loads((folder / "outcomes.json").read_text())
    names = {kind: [] for kind in SUMMARIES.values()}
    test_packages = set()
    for outcome in data["outcomes"]:
        mutant = outcome["scenario"]
        if not isinstance(mutant, dict) or "Mutant" not in mutant:
            continue  # the baseline
        kind = SUMMARIES.get(outcome["summary"])
        if kind is None:
            raise ValueError(f"{folder}: unknown outcome {outcome['summary']}")
        names[kind].append(mutant["Mutant"]["name"])
        for phase in outcome.get("phase_results", []):
            if phase["phase"] == "Test":
                test_packages.update(a.split("=", 1)[1].split("@")[0] for a in phase["argv"] if a.startswith("--package="))
    return names, sorted(test_packages), data.get("start_time"), data.get("end_time")


def with_rerun(names, rerun_names, scope, regex=None):
    """The outcomes of a run with those of mutants re-tested after a fix (`run.sh --retest CRATE REGEX`) in
    their place. The rerun speaks for every mutant its regex matches: one of the run's that the rerun no
    longer finds is of code since changed, and is dropped."""
    retested = {n for kind in rerun_names.values() for n in kind}
    stale = {n for kind in names.values() for n in kind if regex and re.search(regex, n) and n not in retested}
    merged = {kind: [n for n in kind_names if n not in retested and n not in stale] + rerun_names[kind]
              for kind, kind_names in names.items()}
    gone = f", {len(stale)} of the run's gone with the code they mutated" if stale else ""
    return merged, f"{scope}; {len(retested)} re-tested after a fix{gone}"


def took(start, end):
    """The run's length from cargo mutants' timestamps (RFC 3339, nanoseconds), as minutes."""
    if not (start and end):
        return "?"
    parse = lambda t: datetime.datetime.fromisoformat(re.sub(r"(\.\d{6})\d*", r"\1", t).replace("Z", "+00:00"))
    return f"{(parse(end) - parse(start)).total_seconds() / 60:.0f} min"


def cell(text):
    """Text for a Markdown table cell: a pipe would end the cell."""
    return text.replace("|", "\\|")


def write(results, explained, command, sample):
    lines = ["# Mutation testing", "",
             f"Written by `{command}` from the outcomes of `cargo mutants` (version pinned in "
             "`tests/mutation/run.sh`); do not edit by hand.", ""]
    if sample:
        lines += [f"**This is a sample run** ({sample}), not the whole set of mutants.", ""]
    lines += ["The column \"run\" says whether every mutant of the crate was tested (`all`) or a fixed shard of",
              "them (`--shard k/n` of cargo mutants: every n-th mutant in their listed order), as",
              "`bash tests/mutation/run.sh --only CRATE --sample N` runs it.", "",
              "| crate | run | mutants | caught | missed | unviable | timed out | took | tests run for each mutant |",
              "|---|---|---|---|---|---|---|---|---|"]
    problems = []
    explained_missed, explained_caught = [], []
    for crate, (names, packages, start, end, scope) in results.items():
        total = sum(len(v) for v in names.values())
        lines.append(f"| {crate} | {scope} | {total} | {len(names['caught'])} | {len(names['missed'])} | {len(names['unviable'])} | "
                     f"{len(names['timeout'])} | {took(start, end)} | {', '.join(packages)} |")
        run_names = [n for kind in names.values() for n in kind]
        equivalent = Explanations(explained.get("equivalent", {}), run_names)
        caught_by = Explanations(explained.get("caught_by", {}), run_names)
        for name in names["missed"]:
            reason, problem = equivalent.lookup(name)
            test, _ = caught_by.lookup(name)
            if test is not None:
                problems.append(f"said to be caught by {test}, but missed: {name}")
            if reason is None:
                problems.append(problem or f"missed and not explained: {name}")
            explained_missed.append((crate, name, reason or "**not explained**"))
        for name in names["caught"]:
            test, _ = caught_by.lookup(name)
            if test is not None:
                explained_caught.append((crate, name, test))
    lines += ["", "## Missed mutants", ""]
    if explained_missed:
        lines += ["Each is equivalent to the original for every input the FMU accepts; the reason says why.", "",
                  "| crate | mutant | why no test can catch it |", "|---|---|---|"]
        lines += [f"| {c} | `{n}` | {cell(r)} |" for c, n, r in explained_missed]
    else:
        lines.append("None.")
    lines += ["", "## Mutants an earlier run missed, and the test added that catches each", "",
              "Each was missed by a run of this command before the named test existed, and is caught by the run",
              "above (where the run is a shard, those outside it are not listed).", ""]
    if explained_caught:
        lines += ["| crate | mutant | caught by |", "|---|---|---|"]
        lines += [f"| {c} | `{n}` | `{t}` |" for c, n, t in explained_caught]
    else:
        lines.append("None in this run.")
    lines.append("")
    return "\n".join(lines), problems


def _statuses(path):
    """{mutant name: status} of `mutmut results --all true`."""
    statuses = {}
    for line in path.read_text().splitlines():
        if ": " in line:
            name, status = line.strip().rsplit(": ", 1)
            statuses[name] = status
    return statuses


def _took(path):
    return f"{int(path.read_text()) / 60:.0f} min" if path.exists() else "?"


def read_python(results):
    """{module: {status: [mutant names]}} from `mutmut results --all true`, the patterns run, and how long
    it took. Each rerun (`run_python.sh --rerun PATTERN...`, after tests were added), in the order they
    ran, replaces the outcomes of the mutants it checked."""
    path = results / "python.txt"
    if not path.exists():
        return None, [], "?"
    statuses = _statuses(path)
    scope = results / "python.scope"
    patterns = scope.read_text().split() if scope.exists() else []
    took = _took(results / "python.seconds")
    reruns = sorted(results.glob("python.rerun*.txt"), key=lambda p: int(p.stem.removeprefix("python.rerun") or 1))
    for rerun in reruns:
        checked = {n: s for n, s in _statuses(rerun).items() if s != "not checked"}
        statuses.update(checked)
        again = rerun.with_suffix(".scope").read_text().split()
        took += (f"; then the {len(checked)} mutants matching {', '.join(f'`{p}`' for p in again)} re-run after "
                 f"tests were added, {_took(rerun.with_suffix('.seconds'))}")
    modules = {}
    for name, status in statuses.items():
        modules.setdefault(name.rsplit(".", 1)[0], {}).setdefault(status, []).append(name)
    return modules, patterns, took


def write_python(modules, patterns, explained, took="?"):
    """The cosim/ section: per module the counts by status, every survivor with its reason, and the
    modules without tests with the reason."""
    equivalent = explained.get("python_equivalent", {})
    untested = explained.get("python_untested", {})
    statuses = ["killed", "survived", "no tests", "timeout", "not checked"]
    lines = ["", "## cosim/ (Python, mutmut)", "",
             f"`bash tests/mutation/run_python.sh` (mutmut, configured in `setup.cfg`) ran the mutants matching "
             f"{', '.join(f'`{p}`' for p in patterns) or 'every pattern'} (it took {took}); \"not checked\" are those "
             "outside them.", "",
             "| module | " + " | ".join(statuses) + " |", "|---|" + "---|" * len(statuses)]
    problems = []
    for module, by_status in sorted(modules.items()):
        lines.append(f"| {module} | " + " | ".join(str(len(by_status.get(s, []))) for s in statuses) + " |")
    survivors = [(m, n) for m, by in sorted(modules.items()) for n in by.get("survived", []) + by.get("timeout", [])]
    lines += ["", "Surviving mutants (show one with `.venv/bin/mutmut show NAME`):", ""]
    if survivors:
        lines += ["| mutant | why no test can catch it |", "|---|---|"]
        for _, name in survivors:
            reason = equivalent.get(name)
            if reason is None:
                problems.append(f"survived and not explained: {name}")
            lines.append(f"| `{name}` | {cell(reason or '**not explained**')} |")
    else:
        lines.append("None.")
    lines += ["", "Code not mutated at all (`setup.cfg`, or a `# pragma: no mutate` in the code), and why:", ""]
    lines += [f"- {what}: {why}" for what, why in explained.get("python_not_mutated", {}).items()] or ["- nothing"]
    lines += ["", "Mutants in code no test reaches, by module:", ""]
    for module, by_status in sorted(modules.items()):
        if by_status.get("no tests"):
            reason = untested.get(module)
            if reason is None:
                problems.append(f"module without tests and without a reason: {module}")
            lines.append(f"- `{module}` ({len(by_status['no tests'])} mutants): {reason or '**not explained**'}")
    return lines, problems


SETTINGS_START = "## Settings"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=pathlib.Path, required=True, help="folder with one <crate>/mutants.out per crate")
    parser.add_argument("--explained", type=pathlib.Path, default=pathlib.Path(__file__).with_name("explained.toml"))
    parser.add_argument("--out", type=pathlib.Path, help="the Markdown file to write (default: print)")
    parser.add_argument("--command", default="bash tests/mutation/run.sh")
    parser.add_argument("--sample", default="", help="describe the sample if this is not the full run")
    parser.add_argument("--check", action="store_true", help="fail on unexplained missed mutants")
    args = parser.parse_args(argv)
    results = {}
    for folder in sorted(args.results.iterdir()):
        if folder.name.endswith(".rerun"):
            continue
        if (folder / "mutants.out" / "outcomes.json").exists():
            scope_file = args.results / f"{folder.name}.scope"
            scope = scope_file.read_text().strip() if scope_file.exists() else "unknown"
            names, packages, start, end = read_run(folder / "mutants.out")
            rerun = args.results / f"{folder.name}.rerun" / "mutants.out"
            if (rerun / "outcomes.json").exists():
                regex_file = args.results / f"{folder.name}.rerun.regex"
                regex = regex_file.read_text().strip() if regex_file.exists() else None
                names, scope = with_rerun(names, read_run(rerun)[0], scope, regex)
            results[folder.name] = (names, packages, start, end, scope)
    if not results and not (args.results / "python.txt").exists():
        parser.error(f"no <crate>/mutants.out/outcomes.json or python.txt under {args.results}")
    explained = tomllib.loads(args.explained.read_text()) if args.explained.exists() else {}
    text, problems = write(results, explained, args.command, args.sample)
    modules, patterns, took = read_python(args.results)
    if modules is not None:
        python_lines, python_problems = write_python(modules, patterns, explained, took)
        text += "\n".join(python_lines) + "\n"
        problems += python_problems
    # The section "Settings" is written by the tests that check every setting (packaging/tests/settings.rs,
    # tests/test_parameter_sets.py): a report written over the page keeps it.
    if args.out and args.out.exists() and SETTINGS_START in args.out.read_text():
        old = args.out.read_text()
        text += "\n" + old[old.index(SETTINGS_START):]
    if args.out:
        args.out.write_text(text)
    else:
        print(text)
    for p in problems:
        print(p, file=sys.stderr)
    return 1 if (args.check and problems) else 0


if __name__ == "__main__":
    sys.exit(main())
