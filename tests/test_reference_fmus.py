"""A Reference FMU (../shared/tools/reference-fmus, the FMI project's own C FMUs) in the loop, as a user's
own FMU would be: Feedthrough passes the controller's u_x on to the plant. Both project masters run the
changed SSP, and since Feedthrough's output is its input at the same point, the loop must be the
original one bit for bit."""

import re
import shutil
import subprocess
import zipfile

import numpy as np
import pytest

from conftest import DIST, ROOT
from cosim import closed_loop

FEEDTHROUGH = ROOT.parent / "shared" / "tools" / "reference-fmus" / "fmi2" / "Feedthrough.fmu"
MASTER = ROOT / "target" / "release" / "cosim-master"
COMPONENT = """      <ssd:Component name="user" type="application/x-fmu-sharedlibrary" source="resources/Feedthrough.fmu">
        <ssd:Connectors>
          <ssd:Connector name="Float64_continuous_input" kind="input">
            <ssc:Real/>
          </ssd:Connector>
          <ssd:Connector name="Float64_continuous_output" kind="output">
            <ssc:Real/>
          </ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>"""


@pytest.fixture(scope="module")
def with_feedthrough(tmp_path_factory):
    if not FEEDTHROUGH.exists():
        pytest.fail(f"the Reference FMUs are not at {FEEDTHROUGH}: the tests need ../shared/tools/reference-fmus")
    path = tmp_path_factory.mktemp("feedthrough") / "WithFeedthrough.ssp"
    with zipfile.ZipFile(DIST / "GyroscopeLoop.ssp") as source, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as out:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                text = data.decode()
                direct = ('<ssd:Connection startElement="controller" startConnector="u_x" endElement="plant" '
                          'endConnector="u_x"/>')
                assert direct in text
                text = text.replace(direct, '<ssd:Connection startElement="controller" startConnector="u_x" '
                                            'endElement="user" endConnector="Float64_continuous_input"/>\n'
                                            '      <ssd:Connection startElement="user" startConnector='
                                            '"Float64_continuous_output" endElement="plant" endConnector="u_x"/>')
                text = text.replace("    </ssd:Elements>", COMPONENT, 1)
                data = text.encode()
            out.writestr(item, data)
        out.write(FEEDTHROUGH, "resources/Feedthrough.fmu")
    return path


def native(ssp, stop):
    text = subprocess.run([str(MASTER), "--ssp", str(ssp), "--stop", repr(stop), "--parameter-set", "fosmc_stc",
                           "--parameter-set", "disturbance"], check=True, capture_output=True, text=True).stdout
    lines = text.splitlines()
    return lines[0].split(","), lines[1:]


def test_reference_fmu_feedthrough_in_the_native_master(with_feedthrough):
    header, rows = native(with_feedthrough, 0.5)
    original_header, original = native(DIST / "GyroscopeLoop.ssp", 0.5)
    assert "Float64_continuous_output" in header
    keep = [header.index(name) for name in original_header]
    assert [",".join(r.split(",")[i] for i in keep) for r in rows] == original, "the same loop, to the bit"
    through = np.array([[float(v) for v in r.split(",")] for r in rows])
    assert np.array_equal(through[:, header.index("Float64_continuous_output")], through[:, header.index("u_x")])


def test_reference_fmu_feedthrough_in_the_fmpy_runner(with_feedthrough):
    scenario = closed_loop.Scenario("user FMU", ["fosmc_stc", "disturbance"], stop=0.2)
    through = closed_loop.run(scenario, with_feedthrough)
    original = closed_loop.run(scenario)
    for column in ("x", "y", "u_x", "u_y", "e_x"):
        assert np.array_equal(through[column], original[column]), column
    assert np.array_equal(through["Float64_continuous_output"], through["u_x"])
