"""The README's numbers have a command behind them: each paragraph or list item that states a measured
number names the test or benchmark that measures it, and every file the README names exists. A measured
number is written with its digits (2.5e-3, 0.18 %); settings are round (1e-4, 1 %) and need no test."""
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()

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


# Folders the runs write (ignored by git): the README may name their files before a run made them.
GENERATED = tuple(line.strip("/") + "/" for line in (ROOT / ".gitignore").read_text().split() if line.startswith("/"))


def test_every_named_file_exists():
    missing = []
    for block in blocks(README):
        for name in named_files(block):
            if name.startswith(GENERATED):
                continue
            # A bare file name stands for that file in any crate.
            if not any(ROOT.glob(name if "/" in name else f"**/{name}")):
                missing.append(name)
    assert not missing, f"the README names files that do not exist: {missing}"


def test_every_measured_number_names_its_test_or_benchmark():
    unbacked = []
    for block in blocks(README):
        if MEASURED.search(block) and not any(BACKING.search(name) for name in named_files(block)):
            unbacked.append(block[:160])
    assert not unbacked, "measured numbers without a test or benchmark named beside them:\n" + "\n".join(unbacked)


def test_the_check_sees_an_unbacked_number():
    assert list(blocks("Steps move e by 2.5e-3 over T = 1.\n")) and MEASURED.search("by 2.5e-3 over")
    unbacked = [b for b in blocks("A claim of 1.5e-11.\n\nBacked 1.5e-11 (`packaging/tests/any_master.rs`).\n")
                if not any(BACKING.search(n) for n in named_files(b))]
    assert unbacked == ["A claim of 1.5e-11."]
