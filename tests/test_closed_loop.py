"""cosim/closed_loop.py piece by piece, on short runs (the mutation runs use these): the clock against
its closed forms, the SSP readers against the archive's XML read apart, the exchange order on made-up
systems, and every option of `run` and of the command line against the native master (`cosim-master`,
the same algorithm written apart in Rust) to the bit."""

import os
import re
import subprocess
import sys
import types
import xml.etree.ElementTree as ElementTree
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description

from cosim import archive as untrusted
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.ssd import read_ssd

from conftest import ROOT
from cosim import closed_loop
from cosim.closed_loop import Scenario

NATIVE_MASTER = ROOT / "target" / "release" / "cosim-master"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"


def native_run(tmp_path, *arguments, ssp=closed_loop.SSP):
    """The native master's trace, exact (its binary format), as {column: array} and diverged_at."""
    assert NATIVE_MASTER.exists(), "cargo build --release -p packaging first (tests/run_all.sh does)"
    out = tmp_path / "native.bin"
    subprocess.run([str(NATIVE_MASTER), "--ssp", str(ssp), "--format", "binary", "--out", str(out), *arguments],
                   check=True, capture_output=True)
    data = out.read_bytes()
    header, diverged, rows = data.split(b"\n", 2)
    columns = header.decode().split(",")
    values = np.frombuffer(rows, dtype="<f8").reshape(-1, len(columns))
    label, diverged_at = diverged.decode().split(" ")
    assert label == "diverged_at"
    return {c: values[:, i] for i, c in enumerate(columns)}, (None if diverged_at == "-" else float(diverged_at))


def assert_same_trace(result, native):
    assert closed_loop.columns_of(result) == list(native)
    for column in native:
        assert np.array_equal(result[column], native[column]), column


def rewritten_ssp(tmp_path, old, new, member="SystemStructure.ssd"):
    """A copy of the SSP with one piece of one of its files replaced."""
    copy = tmp_path / f"changed-{len(list(tmp_path.glob('changed-*.ssp')))}.ssp"
    with zipfile.ZipFile(closed_loop.SSP) as source, zipfile.ZipFile(copy, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == member:
                text = data.decode()
                assert re.search(old, text, re.S), old
                data = re.sub(old, new, text, count=1, flags=re.S).encode()
            target.writestr(item, data)
    return copy


# The clock

def test_the_grid_clock_is_start_plus_k_steps():
    assert closed_loop.communication_points(0.0, 1.0, 0.1, "grid") == [k * 0.1 for k in range(11)]
    assert closed_loop.communication_points(2.0, 3.0, 0.25, "grid") == [2.0, 2.25, 2.5, 2.75, 3.0]
    # The number of steps is the nearest integer to the span over the step.
    assert closed_loop.communication_points(0.0, 1.0, 0.3, "grid") == [0.0, 0.3, 0.6, 0.8999999999999999]
    assert closed_loop.communication_points(0.0, 1.0, 0.4, "grid") == [0.0, 0.4, 0.8]


def test_the_summing_clock_adds_the_step_and_clamps_the_last_one_to_the_stop():
    # Ten additions of 0.1 give 0.9999999999999999, one ulp short of 1: an eleventh step of 1.1e-16 follows.
    points = closed_loop.communication_points(0.0, 1.0, 0.1, "summed")
    assert len(points) == 12 and points[10] == 0.9999999999999999 and points[11] == 1.0
    assert closed_loop.communication_points(0.0, 0.25, 0.1, "summed") == [0.0, 0.1, 0.2, 0.25]
    assert closed_loop.communication_points(1.0, 1.5, 0.25, "summed") == [1.0, 1.25, 1.5]


def test_an_unknown_clock_is_refused():
    with pytest.raises(ValueError, match="'sundial' is neither"):
        closed_loop.communication_points(0.0, 1.0, 0.1, "sundial")


# The SSP readers

def test_the_experiment_is_the_ssds_default_experiment_and_master_annotation():
    ssd = zipfile.ZipFile(closed_loop.SSP).read("SystemStructure.ssd").decode()
    stop = float(re.search(r'<ssd:DefaultExperiment [^>]*stopTime="([^"]+)"', ssd).group(1))
    step = float(re.search(r'<Master [^>]*stepSize="([^"]+)"', ssd).group(1))
    parameter = re.search(r'<Master [^>]*stepParameter="([^"]+)"', ssd).group(1)
    assert closed_loop.read_experiment(closed_loop.SSP) == closed_loop.Experiment(0.0, stop, step, parameter)
    assert (stop, step, parameter) == (10.0, 1e-4, "controller.sample_period")


def test_an_experiment_starts_where_the_ssd_says_and_at_zero_without_a_start(tmp_path):
    later = rewritten_ssp(tmp_path, 'startTime="0"', 'startTime="0.5"')
    assert closed_loop.read_experiment(later).start == 0.5
    unstated = rewritten_ssp(tmp_path, 'startTime="0" ', "")
    assert closed_loop.read_experiment(unstated).start == 0.0


def test_an_experiment_without_the_master_annotation_or_with_another_algorithm_is_refused(tmp_path):
    other = rewritten_ssp(tmp_path, 'type="org.gyroscope-fmus.master"', 'type="org.example.other"')
    with pytest.raises(ValueError, match="no org.gyroscope-fmus.master annotation"):
        closed_loop.read_experiment(other)
    jacobi = rewritten_ssp(tmp_path, 'algorithm="GaussSeidel"', 'algorithm="Jacobi"')
    with pytest.raises(ValueError, match="master algorithm Jacobi is not GaussSeidel"):
        closed_loop.read_experiment(jacobi)


def ssv(name):
    """A parameter set read with ElementTree: {name: (type, value)}."""
    root = ElementTree.fromstring(zipfile.ZipFile(closed_loop.SSP).read(f"resources/{name}.ssv"))
    return {p.get("name"): (p[0].tag.replace(SSV, ""), p[0].get("value")) for p in root.iter(f"{SSV}Parameter")}


def test_parameter_sets_are_the_ssv_files():
    names = sorted(n.split("/")[1].removesuffix(".ssv") for n in zipfile.ZipFile(closed_loop.SSP).namelist() if n.endswith(".ssv"))
    assert closed_loop.parameter_set_names(closed_loop.SSP) == names
    assert {"paper", "fosmc", "fosmc_stc", "alternative_gains", "disturbance"} <= set(names)
    for name in names:
        assert closed_loop.parameter_set(closed_loop.SSP, name) == ssv(name), name
    assert closed_loop.parameter_set(closed_loop.SSP, "alternative_gains") == {
        "controller.alpha": ("Real", "0.05"), "controller.beta": ("Real", "10"), "controller.gamma": ("Real", "2000")}


def test_an_unknown_parameter_set_names_those_there_are():
    with pytest.raises(ValueError, match=r"no parameter set 'nominal' in .*\(it has: alternative_gains, disturbance, fosmc, "):
        closed_loop.parameter_set(closed_loop.SSP, "nominal")


def test_the_controllers_parameters_are_the_papers_then_the_sets_in_order():
    paper = {k.split(".", 1)[1]: float(v) for k, (_, v) in ssv("paper").items() if k.startswith("controller.")}
    assert closed_loop.controller_parameters(closed_loop.SSP) == paper
    assert "k_2" in paper and not any(k.startswith("plant.") for k in ssv("alternative_gains"))
    alternative = closed_loop.controller_parameters(closed_loop.SSP, "alternative_gains")
    assert alternative == {**paper, "alpha": 0.05, "beta": 10.0, "gamma": 2000.0}
    # A later set overrides an earlier one; sets of other elements change nothing.
    assert closed_loop.controller_parameters(closed_loop.SSP, "alternative_gains", "plant_plus10") == alternative


def test_a_dotted_variable_name_belongs_to_the_element_before_the_first_dot(tmp_path):
    dotted = rewritten_ssp(tmp_path, "  </ssv:Parameters>", """  <ssv:Parameter name="controller.gain.x"><ssv:Real value="3"/></ssv:Parameter>
  </ssv:Parameters>""", member="resources/alternative_gains.ssv")
    assert closed_loop.controller_parameters(dotted, "alternative_gains")["gain.x"] == 3.0
    with pytest.raises(ValueError, match=r"^controller has no variable 'gain\.x'$"):
        closed_loop.run(Scenario("dotted", stop=0.001, overrides={"controller.gain.x": "1"}))


def test_start_values_are_the_model_descriptions_real_starts():
    ssd = read_ssd(str(closed_loop.SSP))
    directory = extract(str(closed_loop.SSP))
    for component in ssd.system.elements:
        md = read_model_description(f"{directory}/{component.source}")
        expected = {v.name: float(v.start) for v in md.modelVariables if v.type == "Real" and v.start is not None}
        assert closed_loop.start_values(closed_loop.SSP, component.name) == expected, component.name
    assert closed_loop.start_values(closed_loop.SSP, "plant")["k_xx"] == 63.955


# The exchange order

def system(names, feedthrough, links):
    """Made-up elements: feedthrough {element: inputs with direct feedthrough}; links (from, to, input)."""
    elements = {n: types.SimpleNamespace(feeds_through=lambda i, n=n: i in feedthrough.get(n, ())) for n in names}
    connections = [types.SimpleNamespace(startElement=a, endElement=b, endConnector=i) for a, b, i in links]
    return names, connections, elements


def test_an_element_with_feedthrough_comes_after_the_element_feeding_it():
    loop = system(["controller", "plant"], {"controller": {"x"}}, [("plant", "controller", "x"), ("controller", "plant", "u")])
    assert closed_loop.exchange_order(*loop) == ["plant", "controller"]
    chain = system(["c", "b", "a"], {"b": {"in"}, "c": {"in"}}, [("a", "b", "in"), ("b", "c", "in")])
    assert closed_loop.exchange_order(*chain) == ["a", "b", "c"]


def test_without_feedthrough_the_order_is_the_ssps():
    loop = system(["controller", "plant"], {}, [("plant", "controller", "x"), ("controller", "plant", "u")])
    assert closed_loop.exchange_order(*loop) == ["controller", "plant"]
    # Feedthrough on an input the connection does not feed does not count.
    other = system(["b", "a"], {"b": {"other"}}, [("a", "b", "in")])
    assert closed_loop.exchange_order(*other) == ["b", "a"]


def test_a_loop_through_feedthrough_is_an_algebraic_loop():
    loop = system(["a", "b"], {"a": {"in"}, "b": {"in"}}, [("a", "b", "in"), ("b", "a", "in")])
    with pytest.raises(ValueError, match=r"^the connections close a loop through direct feedthrough \(an algebraic loop\)$"):
        closed_loop.exchange_order(*loop)


def loaded_elements(tmp_path, names=None):
    """Elements of the packaged SSP as run() makes them: each FMU unpacked into a folder of its own, loaded."""
    ssd = read_ssd(str(closed_loop.SSP))
    log = closed_loop.Log()
    elements = {}
    with untrusted.open_archive(closed_loop.SSP) as ssp:
        for c in ssd.system.elements:
            if names is None or c.name in names:
                (tmp_path / c.name).mkdir()
                elements[c.name] = closed_loop.Element(c, ssp, tmp_path / c.name, untrusted.LIMITS)
                elements[c.name].load(log)
    return ssd, elements


def test_the_loops_order_puts_the_controller_after_the_plant(tmp_path):
    ssd, elements = loaded_elements(tmp_path)
    try:
        names = [c.name for c in ssd.system.elements]
        assert elements["controller"].feeds_through("x") and not elements["plant"].feeds_through("u_x")
        order = closed_loop.exchange_order(names, ssd.system.connections, elements)
        assert order.index("plant") < order.index("controller")
    finally:
        for element in elements.values():
            element.close()


# Assignments

def test_assign_sets_each_type_and_refuses_what_it_cannot_set(tmp_path):
    _, elements = loaded_elements(tmp_path, ["controller"])
    element = elements["controller"]
    try:
        s = element.slave
        assert s.instanceName == "controller", "each FMU is instantiated under its element's name"
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        vr = {n: v.valueReference for n, v in element.variables.items()}
        assert element.variables["mode"].type == "Enumeration"
        element.assign("alpha", "0.25")
        assert s.getReal([vr["alpha"]]) == [0.25]
        element.assign("mode", "1")
        assert s.getInteger([vr["mode"]]) == [1]
        # No FMU of the loop has an Integer variable; one set as such goes through fmi2SetInteger too.
        element.variables["mode"] = types.SimpleNamespace(type="Integer", valueReference=vr["mode"])
        element.assign("mode", "2")
        assert s.getInteger([vr["mode"]]) == [2]
        for text, value in (("false", False), ("True", True), ("0", False), ("1", True), (False, False), (True, True)):
            element.assign("implicit_top_order", text)
            assert s.getBoolean([vr["implicit_top_order"]]) == [value], text
        with pytest.raises(ValueError, match="controller has no variable 'alpah'"):
            element.assign("alpah", "1")
        element.variables["alpha"] = types.SimpleNamespace(type="String", valueReference=vr["alpha"])
        with pytest.raises(ValueError, match="controller.alpha is of type String, which this runner does not set"):
            element.assign("alpha", "x")
    finally:
        element.close()
    assert element.slave is None, "closing frees the instance"


def test_a_failing_status_names_the_call():
    closed_loop._check(0, "plant fmi2DoStep")
    with pytest.raises(RuntimeError, match="plant fmi2DoStep returned status 3"):
        closed_loop._check(3, "plant fmi2DoStep")


# Runs against the native master

@pytest.mark.parametrize("arguments, scenario", [
    ([], Scenario("bound sets only")),
    (["--parameter-set", "fosmc_stc", "--parameter-set", "disturbance"], Scenario("sets", ["fosmc_stc", "disturbance"])),
    (["--parameter-set", "fosmc", "--parameter-set", "disturbance"], Scenario("FOSMC", ["fosmc", "disturbance"])),
    (["--parameter-set", "fosmc_stc", "--set", "controller.k_2=5", "--set", "excitation.Omega_z_offset=0.7"],
     Scenario("overrides", ["fosmc_stc"], overrides={"controller.k_2": "5", "excitation.Omega_z_offset": "0.7"})),
    (["--parameter-set", "fosmc", "--step", "0.0005"], Scenario("coarse", ["fosmc"], step=5e-4)),
    (["--parameter-set", "fosmc_stc", "--parameter-set", "disturbance", "--jacobi"], Scenario("jacobi", ["fosmc_stc", "disturbance"], jacobi=True)),
], ids=lambda v: v.name if isinstance(v, Scenario) else None)
def test_a_short_run_is_the_native_masters_to_the_bit(tmp_path, arguments, scenario):
    stop = 0.02
    scenario.stop = stop
    result = closed_loop.run(scenario)
    native, diverged_at = native_run(tmp_path, "--stop", str(stop), *arguments)
    step = scenario.step or 1e-4
    assert result["diverged_at"] is None and diverged_at is None
    assert np.array_equal(result["time"], np.array([k * step for k in range(round(stop / step) + 1)]))
    assert_same_trace(result, native)


def test_the_overrides_and_sets_reach_the_fmus():
    result = closed_loop.run(Scenario("overrides", ["fosmc_stc", "disturbance"], stop=0.002,
                                      overrides={"excitation.Omega_z_offset": "0.7"}))
    assert np.all(result["Omega_z"] == 0.7)
    assert np.max(np.abs(result["E_x"])) > 0, "the disturbance set switches E on"
    assert np.all(closed_loop.run(Scenario("nominal", stop=0.002))["E_x"] == 0)


def test_the_step_and_stop_default_to_the_ssps_experiment():
    result = closed_loop.run(Scenario("coarse to the SSP's stop", ["fosmc"], step=0.05))
    assert result["diverged_at"] is None and result["time"][-1] == 10.0 and len(result["time"]) == 201
    fine = closed_loop.run(Scenario("the SSP's step", ["fosmc"], stop=0.001))
    assert np.array_equal(fine["time"], np.array([k * 1e-4 for k in range(11)]))


def test_a_summing_clock_steps_as_it_counts_and_the_last_step_is_what_is_left():
    """The summing clock's short last step (0.5 h) taken by every element: the run ends on the stop time,
    and the rows before it are those of the grid run up to the summing drift."""
    summed = closed_loop.run(Scenario("summed", ["fosmc_stc"], step=1e-3, stop=0.0105, clock="summed", announce_stop=False))
    assert summed["diverged_at"] is None
    assert np.array_equal(summed["time"], np.array(closed_loop.communication_points(0.0, 0.0105, 1e-3, "summed")))
    assert summed["time"][-1] == 0.0105 and summed["time"][-2] < 0.0105 - 4e-4
    grid = closed_loop.run(Scenario("grid", ["fosmc_stc"], step=1e-3, stop=0.01))
    assert np.max(np.abs(summed["x"][:-1] - grid["x"])) < 1e-12
    # The plant took the short step: its state moved on from the grid's last row, by about half a step's worth.
    assert summed["x"][-1] != grid["x"][-1]
    half = closed_loop.run(Scenario("grid", ["fosmc_stc"], step=5e-4, stop=0.0105))
    assert abs(summed["x"][-1] - half["x"][-1]) < 0.1 * abs(summed["x"][-1] - grid["x"][-1])


def test_the_stop_time_is_announced_unless_the_scenario_says_not(monkeypatch):
    announced = []
    original = FMU2Slave.setupExperiment

    def recording(self, tolerance=None, startTime=0.0, stopTime=None):
        announced.append(stopTime)
        return original(self, tolerance=tolerance, startTime=startTime, stopTime=stopTime)

    monkeypatch.setattr(FMU2Slave, "setupExperiment", recording)
    closed_loop.run(Scenario("announced", stop=0.001))
    assert announced == [0.001] * 3
    announced.clear()
    closed_loop.run(Scenario("unannounced", stop=0.001, announce_stop=False))
    assert announced == [None] * 3


def test_a_run_reports_its_progress_in_twentieths():
    fractions = []
    closed_loop.run(Scenario("progress", stop=0.01), progress=fractions.append)
    assert fractions == [k / 100 for k in range(0, 101, 5)] + [1.0]
    fractions.clear()
    closed_loop.run(Scenario("short", stop=0.001), progress=fractions.append)
    assert fractions == [k / 10 for k in range(11)] + [1.0]
    fractions.clear()
    closed_loop.run(Scenario("thirty steps", stop=0.003), progress=fractions.append)
    assert fractions == [k / 30 for k in range(31)] + [1.0], "under 40 steps, every step"
    fractions.clear()
    closed_loop.run(Scenario("one step", stop=1e-4), progress=fractions.append)
    assert fractions == [0.0, 1.0, 1.0]


def test_a_diverging_run_is_the_native_masters_up_to_where_both_stop(tmp_path):
    explicit = {"controller.implicit_top_order": "false"}
    result = closed_loop.run(Scenario("explicit", ["fosmc_stc"], stop=0.1, overrides=explicit))
    native, diverged_at = native_run(tmp_path, "--stop", "0.1", "--parameter-set", "fosmc_stc",
                                     "--set", "controller.implicit_top_order=false")
    assert result["diverged_at"] is not None and result["diverged_at"] == diverged_at
    assert_same_trace(result, native)
    # The row that leaves the bound is kept, and only that one.
    rows = np.column_stack([result[c] for c in closed_loop.columns_of(result)])
    assert np.max(np.abs(rows[-1])) > closed_loop.DIVERGED or not np.all(np.isfinite(rows[-1]))
    assert np.all(np.isfinite(rows[:-1])) and np.max(np.abs(rows[:-1])) <= closed_loop.DIVERGED


def recording_extractions(monkeypatch):
    """The folders closed_loop unpacks archives into, recorded as it makes them."""
    extracted = []
    original = untrusted.private_folder
    monkeypatch.setattr(untrusted, "private_folder", lambda purpose: extracted.append(original(purpose)) or extracted[-1])
    return extracted


def test_a_run_leaves_no_extracted_files(monkeypatch):
    extracted = recording_extractions(monkeypatch)
    closed_loop.run(Scenario("tidy", stop=0.001))
    assert len(extracted) == 3 and not any(os.path.exists(d) for d in extracted)


def test_a_run_that_fails_before_it_starts_says_why_and_frees_its_fmus(monkeypatch):
    extracted = recording_extractions(monkeypatch)
    with pytest.raises(ValueError, match="plant has no variable 'k_zz'"):
        closed_loop.run(Scenario("misspelt", stop=0.001, overrides={"plant.k_zz": "1"}))
    assert len(extracted) == 3 and not any(os.path.exists(d) for d in extracted)


def test_columns_are_named_by_output_and_by_element_where_names_repeat():
    result = {"time": np.zeros(1), "x": np.zeros(1), "diverged_at": None}
    assert closed_loop.columns_of(result) == ["time", "x"]
    names = closed_loop.columns_of(closed_loop.run(Scenario("columns", stop=0.001)))
    assert names[0] == "time" and len(names) == len(set(names))


# The command line

def test_the_command_line_writes_the_run_as_csv(tmp_path, capsys):
    out = tmp_path / "run.csv"
    closed_loop.main(["--parameter-set", "fosmc_stc", "--parameter-set", "disturbance", "--set", "controller.k_2=5",
                      "--step", "5e-4", "--stop", "0.01", "--jacobi", "--extrapolate", "--out", str(out)])
    data = np.genfromtxt(out, delimiter=",", names=True)
    expected = closed_loop.run(Scenario("same", ["fosmc_stc", "disturbance"], 5e-4, 0.01, True, {"controller.k_2": "5"},
                                        extrapolate=True))
    assert list(data.dtype.names) == closed_loop.columns_of(expected)
    for column in data.dtype.names:
        assert np.array_equal(data[column], expected[column]), column
    held = closed_loop.run(Scenario("held", ["fosmc_stc", "disturbance"], 5e-4, 0.01, True, {"controller.k_2": "5"}))
    assert not np.array_equal(data["x"], held["x"]), "--extrapolate reaches the run"
    # Progress in place on standard error (20 steps: each of them, then done), and nothing on standard output.
    said = capsys.readouterr()
    assert said.err == "".join(f"\r{100 * k / 20:5.1f} %" for k in range(21)) + "\r100.0 %\n" and said.out == ""


def test_the_command_line_lists_the_sets_refuses_no_output_and_says_where_a_run_diverged(tmp_path, capsys):
    closed_loop.main(["--list"])
    assert capsys.readouterr().out.split() == closed_loop.parameter_set_names(closed_loop.SSP)
    with pytest.raises(SystemExit):
        closed_loop.main(["--stop", "0.01"])
    assert capsys.readouterr().err.splitlines()[-1].endswith(" error: --out is required")
    out = tmp_path / "diverged.csv"
    closed_loop.main(["--parameter-set", "fosmc_stc", "--set", "controller.implicit_top_order=false", "--stop", "0.1",
                      "--out", str(out)])
    assert re.search(r"stopped at t = 0\.0\d+: a value left the finite numbers or exceeded 1e\+12", capsys.readouterr().err)
    assert np.genfromtxt(out, delimiter=",", names=True)["time"][-1] < 0.1


def test_the_command_line_runs_another_ssp(tmp_path, capsys):
    later = rewritten_ssp(tmp_path, 'startTime="0" stopTime="10"', 'startTime="0.5" stopTime="0.51"')
    out = tmp_path / "later.csv"
    closed_loop.main(["--ssp", str(later), "--stop", "0.502", "--out", str(out)])
    data = np.genfromtxt(out, delimiter=",", names=True)
    expected = closed_loop.run(Scenario("later", stop=0.502), later)
    assert data.size == 21 and data["time"][0] == 0.5 and np.array_equal(data["u_x"], expected["u_x"])
    assert "stopped at" not in capsys.readouterr().err


def test_the_command_line_runs_as_a_module(tmp_path):
    out = tmp_path / "module.csv"
    subprocess.run([sys.executable, "-m", "cosim.closed_loop", "--stop", "0.001", "--out", str(out)], check=True,
                   cwd=ROOT, capture_output=True)
    assert np.genfromtxt(out, delimiter=",", names=True).size == 11


# Failures, start times, orders and names

@pytest.mark.parametrize("call", ["fmi2SetReal", "fmi2GetReal", "fmi2DoStep", "fmi2SetRealInputDerivatives"])
def test_a_refused_call_stops_the_run_naming_the_element_and_the_call(monkeypatch, call):
    original = closed_loop.Element.load

    def refusing(self, log):
        original(self, log)
        if self.name == "plant":
            setattr(self.slave, call, lambda *arguments: 3)

    monkeypatch.setattr(closed_loop.Element, "load", refusing)
    with pytest.raises(RuntimeError, match=f"^plant {call} returned status 3$"):
        closed_loop.run(Scenario("refused", stop=0.001, extrapolate=True))


def test_a_run_starts_at_the_ssps_start_time_as_the_native_master_does(tmp_path, monkeypatch):
    later = rewritten_ssp(tmp_path, 'startTime="0"', 'startTime="0.5"')
    started = []
    original = FMU2Slave.setupExperiment
    monkeypatch.setattr(FMU2Slave, "setupExperiment",
                        lambda self, **kwargs: started.append(kwargs["startTime"]) or original(self, **kwargs))
    result = closed_loop.run(Scenario("later", ["fosmc_stc"], stop=0.51), later)
    assert started == [0.5] * 3
    assert result["time"][0] == 0.5 and len(result["time"]) == 101
    native, _ = native_run(tmp_path, "--stop", "0.51", "--parameter-set", "fosmc_stc", ssp=later)
    assert_same_trace(result, native)


def test_every_fmu_is_terminated_after_a_run_and_none_that_was_not_initialized(monkeypatch):
    terminated = []
    original = FMU2Slave.terminate
    monkeypatch.setattr(FMU2Slave, "terminate", lambda self: terminated.append(self.instanceName) or original(self))
    closed_loop.run(Scenario("whole", stop=0.001))
    assert sorted(terminated) == ["controller", "excitation", "plant"]
    terminated.clear()
    with pytest.raises(ValueError):
        closed_loop.run(Scenario("misspelt", stop=0.001, overrides={"plant.k_zz": "1"}))
    assert terminated == []


def test_the_ssps_element_order_does_not_change_an_extrapolating_run(tmp_path):
    """With the excitation listed first, the plant's E and Omega_z come from an element visited before it
    and are set (with their slopes) before the plant's outputs are read; the run is the same to the bit."""
    excitation = r'(      <ssd:Component name="excitation".*?</ssd:Component>\n)'
    ssd = zipfile.ZipFile(closed_loop.SSP).read("SystemStructure.ssd").decode()
    block = re.search(excitation, ssd, re.S).group(1)
    reordered = rewritten_ssp(tmp_path, r"(    <ssd:Elements>\n)(.*?)" + re.escape(block), lambda m: m.group(1) + block + m.group(2))
    names = [c.name for c in read_ssd(str(reordered)).system.elements]
    assert names == ["excitation", "plant", "controller"]
    scenario = Scenario("extrapolated", ["fosmc_stc", "disturbance"], stop=0.01, extrapolate=True)
    first = closed_loop.run(scenario, reordered)
    usual = closed_loop.run(scenario)
    for column in ("x", "y", "v_x", "v_y", "u_x", "u_y", "E_x", "E_y"):
        assert np.array_equal(first[column], usual[column]), column
    held = closed_loop.run(Scenario("held", ["fosmc_stc", "disturbance"], stop=0.01), reordered)
    assert not np.array_equal(first["x"], held["x"])


def test_outputs_of_the_same_name_are_told_apart_by_their_element(tmp_path):
    """A second, unconnected plant: its outputs x, y, v_x, v_y repeat the first's, so both are named by
    element, as the native master names them; the others keep their own names."""
    twin = rewritten_ssp(tmp_path, r'(      <ssd:Component name="plant".*?</ssd:Component>\n)',
                         lambda m: m.group(1) + m.group(1).replace('name="plant"', 'name="twin"'))
    result = closed_loop.run(Scenario("twin", stop=0.001), twin)
    columns = closed_loop.columns_of(result)
    assert {"plant.x", "twin.x", "plant.v_y", "twin.v_y", "u_x", "E_x", "Omega_z"} <= set(columns)
    assert "x" not in columns
    native, _ = native_run(tmp_path, "--stop", "0.001", ssp=twin)
    assert_same_trace(result, native)


def test_the_csv_is_plain_text_with_every_digit(tmp_path):
    result = closed_loop.run(Scenario("csv", ["fosmc_stc", "disturbance"], stop=0.001))
    path = tmp_path / "trace.csv"
    closed_loop.write_csv(result, path)
    lines = path.read_text().splitlines()
    columns = closed_loop.columns_of(result)
    assert lines[0] == ",".join(columns)
    for k, line in enumerate(lines[1:]):
        assert line == ",".join(f"{result[c][k]:.17g}" for c in columns)
    assert len(lines) == 12


def test_every_parameter_binding_of_the_ssd_applies(tmp_path):
    both = rewritten_ssp(tmp_path, '      <ssd:ParameterBinding source="resources/paper.ssv"/>',
                         '      <ssd:ParameterBinding source="resources/disturbance.ssv"/>\n'
                         '      <ssd:ParameterBinding source="resources/paper.ssv"/>')
    bound = closed_loop.run(Scenario("both bound", ["fosmc_stc"], stop=0.01), both)
    given = closed_loop.run(Scenario("given", ["fosmc_stc", "disturbance"], stop=0.01))
    assert np.max(np.abs(bound["E_x"])) > 0
    for column in ("x", "u_x", "E_x", "E_y"):
        assert np.array_equal(bound[column], given[column]), column
