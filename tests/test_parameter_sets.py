"""Every parameter set reaches the model, in both masters: a named set of dist/GyroscopeLoop.ssp gives the
trace of its .ssv's values set one by one (`--set` / overrides), bit for bit, and changes the run exactly
when one of its values differs from the FMU's start value; and an SSP whose bound set differs from the
FMUs' start values in every value (the packaged bound set, `paper`, equals them, so a master that dropped
the binding would go unnoticed) runs as those values set by hand, not as the defaults."""

import io
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description

from conftest import DIST, ROOT
from cosim import closed_loop
from cosim.closed_loop import Scenario

SSP = DIST / "GyroscopeLoop.ssp"
MASTER = ROOT / "target" / "release" / "cosim-master"
STOP = "0.2"


def native(*arguments, ssp=SSP):
    return subprocess.run([str(MASTER), "--ssp", str(ssp), "--stop", STOP, *arguments], check=True,
                          capture_output=True, text=True).stdout


def python(ssp=SSP, sets=(), overrides=None):
    result = closed_loop.run(Scenario("sets", list(sets), stop=float(STOP), overrides=overrides or {}), ssp)
    return {k: v for k, v in result.items() if k != "diverged_at"}


def same(a, b):
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def starts():
    """element.variable -> the start value of every parameter of the SSP's FMUs, from their own XML."""
    values = {}
    with zipfile.ZipFile(SSP) as archive:
        for element, model in (("plant", "GyroscopePlant"), ("controller", "FosmcStcController"),
                               ("excitation", "GyroscopeExcitation")):
            md = read_model_description(io.BytesIO(archive.read(f"resources/{model}.fmu")))
            values.update({f"{element}.{v.name}": number(v.start) for v in md.modelVariables
                           if v.causality == "parameter" and v.start is not None and v.type != "String"})
    return values


def number(text):
    """A start or set value as a number (Booleans as 0 and 1)."""
    text = str(text).lower()
    return {"true": 1.0, "false": 0.0}[text] if text in ("true", "false") else float(text)


def flags(values):
    return [f for name, text in values.items() for f in ("--set", f"{name}={text}")]


@pytest.mark.parametrize("name", closed_loop.parameter_set_names(SSP))
def test_a_named_set_is_its_values_set_one_by_one(name):
    values = {n: text for n, (_, text) in closed_loop.parameter_set(SSP, name).items()}
    assert values, f"{name} sets something"
    by_set, by_hand = native("--parameter-set", name), native(*flags(values))
    assert by_set == by_hand, f"{name}: the set and its values by hand differ"
    assert same(python(sets=[name]), python(overrides=values))
    start = starts()
    differs = any(number(text) != start[n] for n, text in values.items())
    assert (by_set != native()) == differs, f"{name} changes the run exactly when it changes a value"


def test_a_bound_set_unlike_the_defaults_reaches_both_masters(tmp_path):
    start = starts()
    bound = {n: text for n, (_, text) in closed_loop.parameter_set(SSP, "paper").items()}
    # Every bound value 5 % off the FMUs' start values (all of the bound set are Real).
    changed = {n: repr(start[n] * 1.05) for n in bound}
    assert all(float(v) != start[n] for n, v in changed.items())
    text = "".join(f'    <ssv:Parameter name="{n}">\n      <ssv:Real value="{v}"/>\n    </ssv:Parameter>\n'
                   for n, v in changed.items())
    ssv = ('<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
           'SystemStructureParameterValues" version="1.0" name="paper">\n  <ssv:Parameters>\n'
           f"{text}  </ssv:Parameters>\n</ssv:ParameterSet>\n")
    variant = tmp_path / "bound.ssp"
    with zipfile.ZipFile(SSP) as source, zipfile.ZipFile(variant, "w", zipfile.ZIP_DEFLATED) as out:
        for item in source.infolist():
            out.writestr(item, ssv.encode() if item.filename == "resources/paper.ssv" else source.read(item.filename))
    bound_run = native(ssp=variant)
    assert bound_run == native(*flags(changed)), "the binding is applied as its values by hand"
    assert bound_run != native(), "and it is not the defaults"
    assert same(python(ssp=variant), python(overrides=changed))
    assert not same(python(ssp=variant), python())


START, END = "<!-- settings of the masters -->", "<!-- end of settings of the masters -->"


def test_the_settings_section_of_the_masters_is_what_these_tests_check():
    """docs/MUTATION.md lists, per master, which test changes which SSP parameter; this test writes the
    list from the cases it and tests/test_sweep_rows.py check, and fails once when it had to rewrite it."""
    from test_sweep_rows import INPUTS, parameters
    rows = {}
    for name in closed_loop.parameter_set_names(SSP):
        for variable in closed_loop.parameter_set(SSP, name):
            rows.setdefault(variable, []).append(f"set `{name}`")
    for study, inputs in INPUTS.items():
        for variable in parameters(study, {name: 0.5 for name in inputs}):
            rows.setdefault(variable, []).append(f"{study} sweep")
    lines = ["", "Through both masters, cosim-master and the Python runner (`tests/test_parameter_sets.py`: each named",
             "set against its values set by hand, and a bound set unlike the defaults; `tests/test_sweep_rows.py`:",
             "each drawn input re-run through the other master and changed alone):", "",
             "| SSP parameter | set by | masters |", "|---|---|---|"]
    lines += [f"| `{v}` | {', '.join(by)} | cosim-master, Python runner |" for v, by in sorted(rows.items())]
    section = "\n".join(lines) + "\n"
    page = ROOT / "docs" / "MUTATION.md"
    text = page.read_text()
    assert START in text and END in text
    a, b = text.index(START) + len(START), text.index(END)
    if text[a:b] != section:
        page.write_text(text[:a] + section + text[b:])
        pytest.fail("docs/MUTATION.md's settings of the masters were out of date and are rewritten: commit the page")
