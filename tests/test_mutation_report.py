"""tests/mutation/report.py on made-up outcomes: counts, explanations matched without line and column,
and --check failing on what is not explained."""

import json
import sys

from conftest import ROOT

sys.path.insert(0, str(ROOT / "tests" / "mutation"))
import report  # noqa: E402


def outcome(name, summary):
    return {"scenario": {"Mutant": {"name": name}}, "summary": summary,
            "phase_results": [{"phase": "Test", "argv": ["cargo", "test", "--package=demo@0.1.0"]}]}


def make_results(tmp_path, outcomes, python_lines=None):
    folder = tmp_path / "results" / "demo" / "mutants.out"
    folder.mkdir(parents=True)
    (folder / "outcomes.json").write_text(json.dumps({
        "outcomes": [{"scenario": "Baseline", "summary": "Success"}] + outcomes,
        "start_time": "2026-12-15T08:26:41.613014722Z", "end_time": "2026-12-15T08:35:01.182411709Z"}))
    (tmp_path / "results" / "demo.scope").write_text("all\n")
    if python_lines is not None:
        (tmp_path / "results" / "python.txt").write_text("\n".join(python_lines) + "\n")
    return tmp_path / "results"


def test_counts_and_explanations(tmp_path):
    results = make_results(tmp_path, [
        outcome("demo/src/lib.rs:10:5: replace f -> bool with true", "CaughtMutant"),
        outcome("demo/src/lib.rs:12:9: replace + with - in g", "MissedMutant"),
        outcome("demo/src/lib.rs:14:1: replace h with ()", "Unviable"),
        outcome("demo/src/lib.rs:20:3: replace * with / in k", "CaughtMutant"),
    ], python_lines=["    cosim.m.x_f__mutmut_1: killed", "    cosim.m.x_f__mutmut_2: survived", "    cosim.r.x_g__mutmut_1: no tests"])
    explained = tmp_path / "explained.toml"
    explained.write_text(
        '[equivalent]\n"demo/src/lib.rs:99:1: replace + with - in g" = "g adds zero"\n'
        '[caught_by]\n"demo/src/lib.rs:1:1: replace * with / in k" = "demo tests::k"\n'
        '[python_equivalent]\n"cosim.m.x_f__mutmut_2" = "same value"\n'
        '[python_untested]\n"cosim.r" = "a writer"\n')
    out = tmp_path / "MUTATION.md"
    assert report.main(["--results", str(results), "--explained", str(explained), "--out", str(out), "--check"]) == 0
    text = out.read_text()
    assert "| demo | all | 4 | 2 | 1 | 1 | 0 | 8 min | demo |" in text
    assert "g adds zero" in text and "`demo tests::k`" in text
    assert "| cosim.m | 1 | 1 | 0 | 0 | 0 |" in text and "a writer" in text


def test_check_fails_on_what_is_not_explained(tmp_path, capsys):
    results = make_results(tmp_path, [outcome("demo/src/lib.rs:12:9: replace + with - in g", "MissedMutant")],
                           python_lines=["    cosim.m.x_f__mutmut_2: survived"])
    explained = tmp_path / "explained.toml"
    explained.write_text('[caught_by]\n"demo/src/lib.rs:12:9: replace + with - in g" = "demo tests::g"\n')
    assert report.main(["--results", str(results), "--explained", str(explained), "--out", str(tmp_path / "m.md"), "--check"]) == 1
    errors = capsys.readouterr().err
    assert "missed and not explained" in errors and "said to be caught by demo tests::g" in errors
    assert "survived and not explained: cosim.m.x_f__mutmut_2" in errors


def test_a_replacement_twice_in_one_function_needs_the_full_name(tmp_path, capsys):
    twice = ["demo/src/lib.rs:12:9: replace > with >= in g", "demo/src/lib.rs:15:3: replace > with >= in g"]
    results = make_results(tmp_path, [outcome(twice[0], "MissedMutant"), outcome(twice[1], "CaughtMutant")])
    explained = tmp_path / "explained.toml"
    explained.write_text('[equivalent]\n"demo/src/lib.rs:1:1: replace > with >= in g" = "meant for one of them"\n')
    args = ["--results", str(results), "--explained", str(explained), "--out", str(tmp_path / "m.md"), "--check"]
    assert report.main(args) == 1
    assert "explain each by its full name" in capsys.readouterr().err
    explained.write_text(f'[equivalent]\n"{twice[0]}" = "the first"\n')
    assert report.main(args) == 0
    assert "the first" in (tmp_path / "m.md").read_text()


def test_a_retest_replaces_the_outcomes_of_its_mutants(tmp_path):
    fixed = "demo/src/lib.rs:12:9: replace + with - in g"
    results = make_results(tmp_path, [outcome(fixed, "MissedMutant"), outcome("demo/src/lib.rs:20:3: replace * with / in k", "CaughtMutant")])
    rerun = results / "demo.rerun" / "mutants.out"
    rerun.mkdir(parents=True)
    (rerun / "outcomes.json").write_text(json.dumps({"outcomes": [outcome(fixed, "CaughtMutant")]}))
    explained = tmp_path / "explained.toml"
    explained.write_text(f'[caught_by]\n"{fixed}" = "demo tests::g"\n')
    out = tmp_path / "m.md"
    assert report.main(["--results", str(results), "--explained", str(explained), "--out", str(out), "--check"]) == 0
    text = out.read_text()
    assert "| demo | all; 1 re-tested after a fix | 2 | 2 | 0 |" in text and "`demo tests::g`" in text


def test_a_retest_drops_the_mutants_its_regex_matches_that_no_longer_exist(tmp_path):
    gone = "demo/src/lib.rs:12:9: replace < with > in g"
    kept = "demo/src/lib.rs:30:1: replace < with > in h"
    results = make_results(tmp_path, [outcome(gone, "MissedMutant"), outcome(kept, "CaughtMutant")])
    rerun = results / "demo.rerun" / "mutants.out"
    rerun.mkdir(parents=True)
    (rerun / "outcomes.json").write_text(json.dumps({"outcomes": []}))
    out = tmp_path / "m.md"
    args = ["--results", str(results), "--explained", str(tmp_path / "none.toml"), "--out", str(out), "--check"]
    (tmp_path / "none.toml").write_text("")
    assert report.main(args) == 1, "without the regex the old miss stands"
    (results / "demo.rerun.regex").write_text("in g$\n")
    assert report.main(args) == 0
    assert "| demo | all; 0 re-tested after a fix, 1 of the run's gone with the code they mutated | 1 | 1 | 0 |" in out.read_text()


def test_a_python_rerun_replaces_the_outcomes_of_the_mutants_it_checked(tmp_path):
    results = make_results(tmp_path, [], python_lines=[
        "    cosim.m.x_f__mutmut_1: survived", "    cosim.m.x_f__mutmut_2: survived", "    cosim.n.x_g__mutmut_1: killed"])
    (results / "python.scope").write_text("cosim.*\n")
    (results / "python.seconds").write_text("1200\n")
    (results / "python.rerun.txt").write_text(
        "    cosim.m.x_f__mutmut_1: killed\n    cosim.m.x_f__mutmut_2: survived\n    cosim.n.x_g__mutmut_1: not checked\n")
    (results / "python.rerun.scope").write_text("cosim.m.*\n")
    (results / "python.rerun.seconds").write_text("300\n")
    modules, patterns, took = report.read_python(results)
    assert modules == {"cosim.m": {"killed": ["cosim.m.x_f__mutmut_1"], "survived": ["cosim.m.x_f__mutmut_2"]},
                       "cosim.n": {"killed": ["cosim.n.x_g__mutmut_1"]}}, "a mutant the rerun did not check keeps its outcome"
    assert patterns == ["cosim.*"]
    assert took == "20 min; then the 2 mutants matching `cosim.m.*` re-run after tests were added, 5 min"
    # A second rerun comes after the first (and the tenth after the second).
    for k, status in ((2, "killed"), (10, "survived")):
        (results / f"python.rerun{k}.txt").write_text(f"    cosim.m.x_f__mutmut_2: {status}\n")
        (results / f"python.rerun{k}.scope").write_text("cosim.m.x_f*\n")
        (results / f"python.rerun{k}.seconds").write_text("60\n")
    modules, _, took = report.read_python(results)
    assert modules["cosim.m"]["survived"] == ["cosim.m.x_f__mutmut_2"] and took.count("re-run after") == 3


def test_a_report_written_over_the_page_keeps_its_settings_section(tmp_path):
    """The settings section is written by the tests that check every setting, not by the mutation report."""
    results = make_results(tmp_path, [outcome("demo/src/lib.rs:10:5: replace f -> bool with true", "CaughtMutant")])
    out = tmp_path / "MUTATION.md"
    settings = "## Settings\n\n<!-- settings of the FMUs -->\n| a row |\n<!-- end of settings of the FMUs -->\n"
    out.write_text("# An older report\n\n| demo | all | 9 |\n\n" + settings)
    assert report.main(["--results", str(results), "--explained", str(tmp_path / "none.toml"), "--out", str(out)]) == 0
    text = out.read_text()
    assert text.endswith(settings) and "An older report" not in text and "| demo | all | 1 |" in text
    out.write_text("# No section\n")
    assert report.main(["--results", str(results), "--explained", str(tmp_path / "none.toml"), "--out", str(out)]) == 0
    assert "## Settings" not in out.read_text()
