"""The numbers of the README and the hand-written docs have a command behind them: each paragraph or list
item that states a measured number names the test or benchmark that measures it, and every file a page
names exists. A measured number is written with its digits (2.5e-3, 0.18 %); settings are round (1e-4, 1 %)
and need no test. The pages the runs write (docs/REPRODUCTION.md, docs/MUTATION.md) carry their own
commands."""
import pathlib
import re

import pytest
from fmpy import read_model_description

from conftest import catalog

ROOT = pathlib.Path(__file__).resolve().parent.parent
WRITTEN_BY_RUNS = {"REPRODUCTION.md", "REPRODUCTION.template.md", "MUTATION.md"}
PAGES = [ROOT / "README.md", ROOT / "ARCHITECTURE.md"] + sorted(
    p for p in (ROOT / "docs").glob("*.md") if p.name not in WRITTEN_BY_RUNS)

MEASURED = re.compile(r"(?<![\w.=])\d\.\d+e-\d+|\d+\.\d+ ?%")
NAMED_FILE = re.compile(r"`([\w./*-]+\.(?:rs|py|md|sh|toml|json))`|\]\(([\w./-]+\.md)\)")
BACKING = re.compile(r"(^|/)(tests?|benches|benchmarks|fuzz)/|/src/(tests|lib)\.rs$|test_\w+\.py$")


def blocks(text):
    """Paragraphs and list items outside code fences and tables."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    current = []
    for line in text.splitlines() + [""]:
        starts_item = line.lstrip().startswith("- ")
        if not line.strip() or line.startswith("|") or line.startswith("#") or starts_item:
            if current:
                yield " ".join(current)
            current = [line.strip()] if starts_item else []
        else:
            current.append(line.strip())


def named_files(block):
    return [a or b for a, b in NAMED_FILE.findall(block)]


def links(block):
    return [b for _, b in NAMED_FILE.findall(block) if b]


# Folders the runs write (ignored by git): the README may name their files before a run made them.
GENERATED = tuple(line.strip("/") + "/" for line in (ROOT / ".gitignore").read_text().split() if line.startswith("/"))


def test_the_pages_are_the_front_door_and_its_topics():
    names = {p.name for p in PAGES}
    assert {"README.md", "ARCHITECTURE.md", "FMUS.md", "LOOP.md", "OTHER_TOOLS.md", "PLATFORMS.md", "SWEEPS.md",
            "FMI_BEHAVIOUR.md", "TESTING.md"} <= names
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 120, "the README is a front door; details go to docs/"
    for page in PAGES[1:]:
        assert page.relative_to(ROOT).as_posix() in readme, f"the README does not lead to {page.name}"
        assert not re.search(r"(?i)^#+ .*\bissue \d", page.read_text(), re.M), f"{page.name}: a heading named by issue"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_named_file_exists(page):
    missing = []
    for block in blocks(page.read_text()):
        for name in named_files(block):
            if name.startswith(GENERATED):
                continue
            if name in links(block):
                # A link is relative to its page.
                found = (page.parent / name).exists()
            else:
                # A file name in code is relative to the checkout; a bare one stands for it in any crate.
                found = any(ROOT.glob(name if "/" in name else f"**/{name}"))
            if not found:
                missing.append(name)
    assert not missing, f"{page.name} names files that do not exist: {missing}"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_measured_number_names_its_test_or_benchmark(page):
    unbacked = []
    for block in blocks(page.read_text()):
        if MEASURED.search(block) and not any(BACKING.search(name) for name in named_files(block)):
            unbacked.append(block[:160])
    assert not unbacked, f"{page.name}: measured numbers without a test or benchmark named beside them:\n" + \
        "\n".join(unbacked)


def test_the_check_sees_an_unbacked_number():
    assert list(blocks("Steps move e by 2.5e-3 over T = 1.\n")) and MEASURED.search("by 2.5e-3 over")
    unbacked = [b for b in blocks("A claim of 1.5e-11.\n\nBacked 1.5e-11 (`packaging/tests/any_master.rs`).\n")
                if not any(BACKING.search(n) for n in named_files(b))]
    assert unbacked == ["A claim of 1.5e-11."]


@pytest.mark.parametrize("model", catalog())
def test_the_docs_variable_tables_are_the_archives_model_descriptions(model):
    """docs/FMUS.md's table of each FMU, row by row, against the modelDescription.xml in its archive as
    fmpy reads it (packaging/tests/docs.rs checks the same page against the Rust tables)."""
    text = (ROOT / "docs" / "FMUS.md").read_text()
    table = text.split(f"<!-- variables of {model} -->", 1)[1].split("<!-- end of variables -->", 1)[0]
    md = read_model_description(str(ROOT / "dist" / f"{model}.fmu"))
    rows = [line for line in table.splitlines() if line.startswith("| `")]
    assert len(rows) == len(md.modelVariables)
    for row, v in zip(rows, md.modelVariables):
        start = v.start if v.start is not None else ""
        expected = (f"| `{v.name}` | {v.valueReference} | {v.causality} | {v.variability} | {v.unit or ''} | "
                    f"{start} | {v.description} |")
        assert row.replace("\\|", "|") == expected
