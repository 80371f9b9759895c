"""The FMI 3.0 archives (dist/fmi3, from the same models as FMI 2's): fmpy's validation, fmpy's own
simulation of each FMU with early return and Event Mode off and on, the C `fmusim` of the Reference FMUs
(../shared/tools/fmusim) on each FMU, the plant's Model Exchange interface, OMSimulator's FMI 3
co-simulation of the loop, and the numbers against the FMI 2 archives'.

The controller declares fixedInternalStepSize = sample_period, mightReturnEarlyFromDoStep and
hasEventMode: with early return allowed, a step of 1e-3 ends at its next sample instant t_k = k * 1e-4."""

import csv
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import DIST, ROOT, catalog

FMI3 = DIST / "fmi3"
H = 1e-4  # the controller's sample period (the paper's)
FMUSIM = ROOT.parent / "shared" / "tools" / "fmusim" / "fmusim"
OMSIMULATOR = ROOT.parent / "shared" / "tools" / "omsimulator" / "bin" / "OMSimulator"
MASTER = ROOT / "target" / "release" / "cosim-master"
MODES = [(False, False), (True, False), (False, True), (True, True)]


def archive(identifier):
    path = FMI3 / f"{identifier}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `cargo run --release -p packaging` first (tests/run_all.sh does)")
    return str(path)


def tool(path):
    if not path.exists():
        pytest.fail(f"{path} is missing: the tests need ../shared/tools (linux64)")
    return str(path)


@pytest.mark.parametrize("identifier", catalog())
def test_fmpy_validates_each_fmi3_archive(identifier):
    assert validate_fmu(archive(identifier)) == []
    md = read_model_description(archive(identifier))
    assert md.fmiVersion == "3.0"
    fmi2 = read_model_description(str(DIST / f"{identifier}.fmu"))
    assert md.instantiationToken != fmi2.guid
    # The same variables under the same value references, plus the independent variable after them.
    assert [(v.name, v.valueReference) for v in md.modelVariables if v.causality != "independent"] == \
        [(v.name, v.valueReference) for v in fmi2.modelVariables]
    time = [v for v in md.modelVariables if v.causality == "independent"]
    assert [(v.name, v.valueReference) for v in time] == [("time", len(fmi2.modelVariables))]


@pytest.mark.parametrize("identifier", catalog())
def test_fmi3_archives_carry_three_platforms_and_fmi2_two(identifier):
    with zipfile.ZipFile(archive(identifier)) as z:
        folders = sorted(n.split("/")[1] for n in z.namelist() if n.startswith("binaries/"))
    assert folders == ["aarch64-linux", "x86_64-linux", "x86_64-windows"], \
        "the packaging says in one line why a platform is missing"
    with zipfile.ZipFile(DIST / f"{identifier}.fmu") as z:
        folders = sorted(n.split("/")[1] for n in z.namelist() if n.startswith("binaries/"))
    assert folders == ["linux64", "win64"], "FMI 2's linux64 means x86_64: no aarch64 there"


def test_controller_declares_its_own_instants():
    cs = read_model_description(archive("FosmcStcController")).coSimulation
    assert float(cs.fixedInternalStepSize) == H and cs.mightReturnEarlyFromDoStep and cs.hasEventMode
    for identifier in ("GyroscopePlant", "GyroscopeExcitation"):
        cs = read_model_description(archive(identifier)).coSimulation
        assert not cs.mightReturnEarlyFromDoStep and not cs.hasEventMode


@pytest.mark.parametrize("early_return, event_mode", MODES)
def test_fmpy_runs_the_controller_and_lands_on_its_instants(early_return, event_mode):
    result = simulate_fmu(archive("FosmcStcController"), stop_time=0.01, output_interval=1e-3,
                          early_return_allowed=early_return, use_event_mode=event_mode, output=["u_x", "x_d"])
    times = np.unique(result["time"])
    if early_return:
        # Every communication point is one of the law's sample instants, and every instant is one.
        assert np.allclose(times, np.arange(101) * H, rtol=0, atol=1e-15)
    else:
        assert np.allclose(times, np.arange(11) * 1e-3, rtol=0, atol=1e-15)
    # x_d = A sin(w t_k) at the points reached: the reference the law samples.
    assert np.allclose(result["x_d"], np.sin(4.17 * result["time"]), rtol=0, atol=1e-12)


@pytest.mark.parametrize("identifier", ["GyroscopePlant", "GyroscopeExcitation"])
@pytest.mark.parametrize("early_return, event_mode", MODES)
def test_fmpy_runs_the_plant_and_excitation_as_their_fmi2_archives(identifier, early_return, event_mode):
    kwargs = dict(stop_time=0.05, output_interval=1e-4)
    fmi3 = simulate_fmu(archive(identifier), early_return_allowed=early_return, use_event_mode=event_mode, **kwargs)
    fmi2 = simulate_fmu(str(DIST / f"{identifier}.fmu"), **kwargs)
    times = fmi3["time"]
    _, first = np.unique(times, return_index=True)  # with Event Mode fmpy records a point twice
    for name in fmi2.dtype.names:
        assert np.array_equal(fmi3[name][first], fmi2[name]), name


def test_fmpy_runs_the_plant_in_model_exchange_as_fmi2():
    kwargs = dict(stop_time=0.05, output_interval=1e-4, fmi_type="ModelExchange", solver="CVode")
    fmi3 = simulate_fmu(archive("GyroscopePlant"), **kwargs)
    fmi2 = simulate_fmu(str(DIST / "GyroscopePlant.fmu"), **kwargs)
    for name in fmi2.dtype.names:
        assert np.allclose(fmi3[name], fmi2[name], rtol=0, atol=1e-9), name


def fmusim(fmu, *options, tmp_path):
    out = tmp_path / "out.csv"
    done = subprocess.run([tool(FMUSIM), *options, "--log-level", "warning", "--output-file", str(out), fmu],
                          capture_output=True, text=True, timeout=300)
    rows = list(csv.reader(open(out))) if out.exists() else []
    return done, rows


@pytest.mark.parametrize("identifier", catalog())
@pytest.mark.parametrize("early_return, event_mode", MODES)
def test_fmusim_runs_each_fmu_at_its_default_step(identifier, early_return, event_mode, tmp_path):
    flags = (["--early-return-allowed"] if early_return else []) + (["--event-mode-used"] if event_mode else [])
    done, rows = fmusim(archive(identifier), "--interface-type", "cs", "--stop-time", "0.01", *flags,
                        tmp_path=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    assert float(rows[-1][0]) == pytest.approx(0.01, abs=1e-12)


def test_fmusim_steps_coarser_than_the_controller_only_with_early_return(tmp_path):
    fmu = archive("FosmcStcController")
    options = ["--interface-type", "cs", "--stop-time", "0.01", "--output-interval", "1e-3"]
    done, rows = fmusim(fmu, *options, "--early-return-allowed", tmp_path=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    times = np.array([float(r[0]) for r in rows[1:]])
    assert np.allclose(times, np.arange(101) * H, rtol=0, atol=1e-15), times
    # Without early return the step passes nine instants with the inputs held: the FMU says so with
    # fmi3Warning, as its FMI 2 face does, and fmusim (like OMSimulator) stops at a status other than OK.
    done, _ = fmusim(fmu, *options, tmp_path=tmp_path)
    assert done.returncode != 0
    assert "9 of them with the measurement held" in done.stdout + done.stderr


def test_fmusim_runs_the_plant_in_model_exchange_as_fmi2(tmp_path):
    """fmusim's CVode on both faces of the plant: the same trace, value for value."""
    options = ["--interface-type", "me", "--stop-time", "0.01", "--output-interval", "1e-4", "--solver", "cvode",
               "--tolerance", "1e-10"]
    traces = []
    for fmu in (archive("GyroscopePlant"), str(DIST / "GyroscopePlant.fmu")):
        folder = tmp_path / str(len(traces))
        folder.mkdir()
        done, rows = fmusim(fmu, *options, tmp_path=folder)
        assert done.returncode == 0, done.stdout + done.stderr
        traces.append(rows)
    assert len(traces[0]) == 102 and traces[0] == traces[1]


def test_omsimulator_runs_the_fmi3_loop_as_the_native_master(tmp_path):
    """OMSimulator imports FMI 3 co-simulation without early return or Event Mode: at the SSD's step, the
    sample period, it runs the loop; against cosim-master on the same SSP (OMSimulator announces no stop
    time, so the controller's memory is designed for its horizon: the difference test_omsimulator.py
    measures for FMI 2)."""
    ssp = FMI3 / "GyroscopeLoop.ssp"
    done = subprocess.run([tool(OMSIMULATOR), "--stopTime=1", "--resultFile=r.csv", str(ssp)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and "0 errors" in done.stdout, done.stdout[-3000:] + done.stderr[-3000:]
    rows = list(csv.reader(open(tmp_path / "r.csv")))
    column = {name.split(".", 2)[-1]: i for i, name in enumerate(rows[0])}
    last = [float(v) for v in rows[-1]]
    native = subprocess.run([str(MASTER), "--ssp", str(ssp), "--stop", "1"], check=True, capture_output=True,
                            text=True).stdout.splitlines()
    header, end = native[0].split(","), [float(v) for v in native[-1].split(",")]
    assert last[0] == 1.0
    for name in ("x", "y"):
        assert abs(last[column[f"plant.{name}"]] - end[header.index(name)]) < 2e-9, name


def test_fmpy_runs_the_excitation_in_model_exchange_with_its_time_event():
    """The excitation has no continuous states in Model Exchange: its outputs are functions of time, and a
    step's time is a time event (fmi3UpdateDiscreteStates gives it), which fmpy lands on."""
    values = {"E_x_shape": 2, "E_x_amplitude": 1.5, "E_x_start_time": 0.00505, "Omega_z_shape": 3,
              "Omega_z_amplitude": 0.2, "Omega_z_frequency": 100.0}
    md = read_model_description(archive("GyroscopeExcitation"))
    assert md.modelExchange is not None and md.numberOfContinuousStates == 0
    result = simulate_fmu(archive("GyroscopeExcitation"), fmi_type="ModelExchange", stop_time=0.01,
                          output_interval=1e-3, start_values=values)
    t = result["time"]
    assert 0.00505 in t, "the time event is a point of the result"
    assert np.array_equal(result["E_x"], np.where(t >= 0.00505, 1.5, 0.0))
    assert np.allclose(result["Omega_z"], 0.1 + 0.2 * np.sin(100.0 * t), rtol=0, atol=1e-15)
    # Its FMI 2 archive, published before, offers co-simulation only.
    assert read_model_description(str(DIST / "GyroscopeExcitation.fmu")).modelExchange is None

