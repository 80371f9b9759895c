"""dist/GyroscopeLoop.ssp through fmpy: its SSP reader accepts it, its own master runs it, and the
excitation FMU it carries is valid on its own."""

import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd, read_ssv
from fmpy.validation import validate_fmu

from conftest import DIST, require
from cosim import closed_loop
from cosim.closed_loop import Scenario

SSP = DIST / "GyroscopeLoop.ssp"


@pytest.fixture(scope="session")
def ssp():
    return require(SSP)


def test_fmpy_reads_and_validates_the_ssp(ssp):
    ssd = read_ssd(ssp)  # validates against the SSP 1.0 schema, and every bound .ssv too
    assert ssd.version == "1.0" and ssd.name == "GyroscopeLoop"
    assert [(c.name, c.source) for c in ssd.system.elements] == [
        ("plant", "resources/GyroscopePlant.fmu"), ("controller", "resources/FosmcStcController.fmu"),
        ("excitation", "resources/GyroscopeExcitation.fmu")]
    links = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    assert ("plant", "x", "controller", "x") in links and ("controller", "u_y", "plant", "u_y") in links
    assert ("excitation", "Omega_z", "plant", "Omega_z") in links and len(links) == 9
    assert [b.source for b in ssd.system.parameterBindings] == ["resources/paper.ssv"]


def test_every_parameter_set_is_valid_and_names_real_variables(ssp):
    names = closed_loop.parameter_set_names(ssp)
    assert {"paper", "fosmc", "fosmc_stc", "alternative_gains", "plant_plus10", "plant_minus10", "disturbance"} <= set(names)
    variables = {}
    for element in ("plant", "controller", "excitation"):
        variables[element] = set(closed_loop.start_values(ssp, element)) | {"mode", "E_x_shape", "E_y_shape", "Omega_z_shape"}
    for name in names:
        parameters = read_ssv(ssp, resource=f"resources/{name}.ssv").parameters  # schema-validated
        assert parameters, name
        for p in parameters:
            element, variable = p.name.split(".", 1)
            assert variable in variables[element], p.name


def test_the_plus10_set_scales_the_plants_start_values(ssp):
    start = closed_loop.start_values(ssp, "plant")
    plus = closed_loop.parameter_set(ssp, "plant_plus10")
    for name in ("k_xx", "k_yy", "k_xy", "d_xx", "d_yy", "d_xy"):
        assert float(plus[f"plant.{name}"][1]) == start[name] * 1.1


def test_fmpy_simulate_ssp_runs_the_loop(ssp):
    paper = read_ssv(ssp, resource="resources/paper.ssv")
    result = simulate_ssp(ssp, stop_time=0.01, step_size=1e-4, parameter_set=paper)
    # It adds the step to the time and runs while time < stop: 100 steps of 1e-4 sum to just below 0.01,
    # so it takes a 101st step past the stop time (it sets up no stop time, so the FMUs accept it).
    assert result.size == 101
    for name in ("controller.u_x", "plant.x", "excitation.Omega_z"):
        assert np.all(np.isfinite(result[name])), name
    assert np.all(result["excitation.Omega_z"] == 0.1)


def test_the_step_parameter_follows_the_step():
    # The controller refuses a step other than its sample period: this run works only because the
    # runner set sample_period to the step, as the SSP's master annotation asks.
    result = closed_loop.run(Scenario("coarse", ["fosmc"], step=5e-4, stop=0.1))
    assert result["time"].size == 201 and result["diverged_at"] is None


def test_a_diverging_run_is_cut_and_marked():
    result = closed_loop.run(Scenario("explicit", ["fosmc_stc"], stop=0.1, overrides={"controller.implicit_top_order": "false"}))
    assert result["diverged_at"] is not None and result["time"][-1] < 0.1
    rows = np.column_stack([result[c] for c in closed_loop.columns_of(result)])
    beyond = ~np.isfinite(rows) | (np.abs(rows) > closed_loop.DIVERGED)
    assert beyond[-1].any() and not beyond[:-1].any(), "the run stops at the first row that diverges"
    assert result["time"][-1] == result["diverged_at"]


def test_the_excitation_fmu_is_valid_and_its_noise_is_reproducible():
    fmu = require(DIST / "GyroscopeExcitation.fmu")
    assert validate_fmu(fmu) == []
    noise = {"E_x_shape": 4, "E_x_amplitude": 0.2, "E_x_frequency": 20.0, "E_x_seed": 11}
    a = simulate_fmu(fmu, stop_time=5.0, output_interval=1e-2, start_values=noise, output=["E_x", "Omega_z"])
    b = simulate_fmu(fmu, stop_time=5.0, output_interval=1e-2, start_values=noise, output=["E_x", "Omega_z"])
    assert np.array_equal(a["E_x"], b["E_x"]) and np.std(a["E_x"]) > 0.1
    assert np.all(a["Omega_z"] == 0.1)
    with zipfile.ZipFile(fmu) as archive:
        assert "binaries/linux64/GyroscopeExcitation.so" in archive.namelist()
