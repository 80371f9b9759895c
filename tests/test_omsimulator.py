"""OMSimulator (../shared/tools/omsimulator, built from its sources) on the project's FMUs and SSP: its
command line and its Python SSP API on dist/GyroscopeLoop.ssp as it is, its C API with the FMUs added by
hand at several fixed steps and with its variable-step master, and the plant's Model Exchange interface
in one of its SC systems with CVode. Every number is against the native master (cosim-master) or the
plant's exact solution; the tolerances are the differences measured here, with a margin.

OMSimulator's fixed-step master steps by fl(t + h) - t and announces no stop time (so the controller
designs its memory for `memory_horizon` samples): its numbers differ from cosim-master's by those two."""

import csv
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import expm

from conftest import DIST, ROOT, plant_matrices

TOOL = ROOT.parent / "shared" / "tools" / "omsimulator"
SSP = DIST / "GyroscopeLoop.ssp"
MASTER = ROOT / "target" / "release" / "cosim-master"
# |x - x_native| and |y - y_native| at the end: measured 6.6e-10 at T = 1 and 5.9e-8 at T = 10 (the
# memory designed for OMSimulator's default horizon of 1e6 samples, against the announced stop's design),
# 2.6e-12 with the horizon set to the run's length (only the stepping differs).
TOLERANCE = {1.0: 2e-9, 10.0: 3e-7}
TOLERANCE_SAME_DESIGN = 1e-11


def tool(*parts):
    path = TOOL.joinpath(*parts)
    if not path.exists():
        pytest.fail(f"OMSimulator is not at {path}: the tests need ../shared/tools/omsimulator (linux64)")
    return path


def run_python(code, cwd):
    """A script in a fresh interpreter with OMSimulator's package on the path (its library keeps global
    state between models, and its log goes to standard output)."""
    env = dict(os.environ, PYTHONPATH=str(tool("OMSimulator").parent))
    done = subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done.stdout


def native_end(stop, *arguments):
    """x, y at the end of cosim-master's run of the SSP."""
    lines = subprocess.run([str(MASTER), "--ssp", str(SSP), "--stop", repr(stop), *arguments], check=True,
                           capture_output=True, text=True).stdout.splitlines()
    header, last = lines[0].split(","), [float(v) for v in lines[-1].split(",")]
    assert last[0] == stop
    return last[header.index("x")], last[header.index("y")]


def result_end(path):
    """time, x, y in the last row of OMSimulator's result file (columns named model.system.element.variable)."""
    rows = list(csv.reader(open(path)))
    header, last = rows[0], [float(v) for v in rows[-1]]
    column = {name.split(".", 2)[-1]: i for i, name in enumerate(header)}
    return last[0], last[column["plant.x"]], last[column["plant.y"]]


@pytest.mark.parametrize("stop", [1.0, 10.0])
def test_omsimulator_command_line_runs_the_ssp_as_it_is(stop, tmp_path):
    done = subprocess.run([str(tool("bin", "OMSimulator")), f"--stopTime={stop:g}", "--resultFile=r.csv", str(SSP)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "0 errors" in done.stdout
    t, x, y = result_end(tmp_path / "r.csv")
    # The step is the SSD's (OMSimulator's own annotation): 1e-4, so 2 rows a step in its result file.
    times = np.array([float(r[0]) for r in list(csv.reader(open(tmp_path / "r.csv")))[1:]])
    assert np.max(np.diff(times)) == pytest.approx(1e-4, rel=1e-9)
    xn, yn = native_end(stop)
    assert t == stop and abs(x - xn) < TOLERANCE[stop] and abs(y - yn) < TOLERANCE[stop], (x - xn, y - yn)


def test_omsimulator_command_line_applies_the_ssds_parameter_binding(tmp_path):
    """The SSD binds resources/paper.ssv; a copy of the archive whose bound set has another K_s and
    another Omega_z runs as cosim-master runs it with those values, not as the FMUs' defaults."""
    import zipfile
    changed = tmp_path / "changed.ssp"
    with zipfile.ZipFile(SSP) as source, zipfile.ZipFile(changed, "w", zipfile.ZIP_DEFLATED) as out:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "resources/paper.ssv":
                text = data.decode()
                assert 'name="controller.K_s"' in text and 'name="excitation.Omega_z_offset"' in text
                text = text.replace('<ssv:Parameter name="controller.K_s">\n      <ssv:Real value="10"',
                                    '<ssv:Parameter name="controller.K_s">\n      <ssv:Real value="20"')
                text = text.replace('<ssv:Parameter name="excitation.Omega_z_offset">\n      <ssv:Real value="0.1"',
                                    '<ssv:Parameter name="excitation.Omega_z_offset">\n      <ssv:Real value="0.12"')
                assert 'value="20"' in text and 'value="0.12"' in text, text
                data = text.encode()
            out.writestr(item, data)
    done = subprocess.run([str(tool("bin", "OMSimulator")), "--stopTime=0.5", "--resultFile=r.csv", str(changed)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:]
    _, x, y = result_end(tmp_path / "r.csv")
    bound = native_end(0.5, "--set", "controller.K_s=20", "--set", "excitation.Omega_z_offset=0.12")
    default = native_end(0.5)
    assert abs(x - bound[0]) < TOLERANCE[1.0] and abs(y - bound[1]) < TOLERANCE[1.0]
    assert abs(x - default[0]) > 1e3 * TOLERANCE[1.0], "the binding changes the run"


SSP_API = """
from OMSimulator import SSP, Capi
model = SSP({ssp!r}).instantiate()
model.setFixedStepSize({step!r})      # the one call it needs: the SSP API reads no master annotation
model.setStopTime({stop!r})
model.setResultFile("")
{horizon}
model.initialize()
model.simulate()
print("end", Capi.getReal("model.root.plant.x")[0], Capi.getReal("model.root.plant.y")[0])
model.terminate()
model.delete()
"""


def api_end(tmp_path, stop, horizon=""):
    out = run_python(SSP_API.format(ssp=str(SSP), step=1e-4, stop=stop, horizon=horizon), tmp_path)
    line = [line for line in out.splitlines() if line.startswith("end ")][-1]
    return [float(v) for v in line.split()[1:]]


@pytest.mark.parametrize("stop", [1.0, 10.0])
def test_omsimulator_ssp_api_runs_the_ssp_with_set_fixed_step_size(stop, tmp_path):
    x, y = api_end(tmp_path, stop)
    xn, yn = native_end(stop)
    assert abs(x - xn) < TOLERANCE[stop] and abs(y - yn) < TOLERANCE[stop], (x - xn, y - yn)


def test_omsimulator_with_the_run_length_as_memory_horizon_equals_the_native_master(tmp_path):
    """Without a stop time the controller designs its memory for memory_horizon samples; set to the run's
    length, only OMSimulator's fl(t + h) - t stepping is left."""
    horizon = 'Capi.setInteger("model.root.controller.memory_horizon", 10000)'
    x, y = api_end(tmp_path, 1.0, horizon)
    xn, yn = native_end(1.0)
    assert abs(x - xn) < TOLERANCE_SAME_DESIGN and abs(y - yn) < TOLERANCE_SAME_DESIGN, (x - xn, y - yn)


def test_omsimulator_ssp_api_at_its_default_step_stops_at_the_controllers_warning(tmp_path):
    """Forgetting setFixedStepSize: OMSimulator's default step of 1e-3 takes 10 samples per exchange; the
    controller's first such step returns fmi2Warning saying what to set, and OMSimulator, which treats any
    status but OK from fmi2DoStep as a failure, stops there (measured) instead of diverging at t = 0.103."""
    code = SSP_API.format(ssp=str(SSP), step=1e-4, stop=1.0, horizon="").replace(
        "model.setFixedStepSize(0.0001)", "pass")
    env = dict(os.environ, PYTHONPATH=str(tool("OMSimulator").parent))
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode != 0
    assert "logStatusWarning: fmi2DoStep: the step from 0 by 0.001 takes 10 samples of sample_period = 0.0001" \
        in done.stdout
    assert "set sample_period to the communication step" in done.stdout


C_API_LOOP = """
from OMSimulator import Capi as oms
oms.newModel("m")
assert oms.addSystem("m.root", 1).value == 0            # oms_system_wc: a co-simulation system
for name, fmu in {fmus!r}:
    assert oms.addSubModel("m.root." + name, fmu).value == 0
for start, end in {connections!r}:
    assert oms.addConnection("m.root." + start, "m.root." + end).value == 0
{master}
oms.setStopTime("m", {stop!r})
oms.setResultFile("m", "")
assert oms.instantiate("m").value == 0
{parameters}
assert oms.initialize("m").value == 0
assert oms.simulate("m").value == 0
print("end", oms.getReal("m.root.plant.x")[0], oms.getReal("m.root.plant.y")[0])
oms.terminate("m")
oms.delete("m")
"""

FMUS = [("plant", str(DIST / "GyroscopePlant.fmu")), ("controller", str(DIST / "FosmcStcController.fmu")),
        ("excitation", str(DIST / "GyroscopeExcitation.fmu"))]
CONNECTIONS = ([(f"plant.{q}", f"controller.{q}") for q in ("x", "y", "v_x", "v_y")]
               + [(f"controller.{u}", f"plant.{u}") for u in ("u_x", "u_y")]
               + [(f"excitation.{s}", f"plant.{s}") for s in ("Omega_z", "E_x", "E_y")])


def c_api_end(tmp_path, master, stop, parameters=()):
    # The SSP's bound set, the paper's parameters, is the FMUs' start values: nothing to set for it.
    setting = "\n".join(f'assert oms.setReal("m.root.{n}", {v!r}).value == 0' for n, v in parameters)
    out = run_python(C_API_LOOP.format(fmus=FMUS, connections=CONNECTIONS, master=master, stop=stop,
                                       parameters=setting), tmp_path)
    line = [line for line in out.splitlines() if line.startswith("end ")][-1]
    return [float(v) for v in line.split()[1:]]


@pytest.mark.parametrize("stop", [0.5, 1.0, 5.0])
@pytest.mark.parametrize("step", [1e-4, 5e-5, 2e-4])
def test_omsimulator_c_api_fixed_step_master_with_the_fmus_added_by_hand(step, stop, tmp_path):
    """Steps of 1e-4 (the sample period), 5e-5 (two per sample) and 2e-4 with sample_period set to it."""
    parameters = [("controller.sample_period", step)] if step > 1e-4 else []
    x, y = c_api_end(tmp_path, f'assert oms.setFixedStepSize("m.root", {step!r}).value == 0', stop, parameters)
    xn, yn = native_end(stop, "--step", repr(max(step, 1e-4)))
    # Measured: 7.4e-11 (T = 0.5), 7.5e-10 (T = 1) and 2.8e-8 (T = 5) for every step; the memory design for
    # OMSimulator's default horizon, as at the SSP's step.
    bound = {0.5: 5e-10, 1.0: 2e-9, 5.0: 1e-7}[stop]
    assert abs(x - xn) < bound and abs(y - yn) < bound, (x - xn, y - yn)


def test_omsimulator_c_api_variable_step_master(tmp_path):
    """OMSimulator's variable-step master (oms-mav, solver 7) with steps up to the sample period: it steps
    off the controller's grid, so each sample holds the measurement of the exchange before it, and the
    loop is a little different (measured between runs: 1.2e-5 to 2.9e-4 in x, 4.8e-5 to 5.6e-4 in y at t = 1,
    as its step control settles differently); larger steps would take several samples
    per exchange, whose warning OMSimulator takes for a failure."""
    master = ('assert oms.setSolver("m.root", 7).value == 0\n'
              'assert oms.setVariableStepSize("m.root", 1e-4, 1e-5, 1e-4).value == 0')
    x, y = c_api_end(tmp_path, master, 1.0)
    xn, yn = native_end(1.0)
    assert np.isfinite([x, y]).all()
    assert 1e-6 < abs(x - xn) < 2e-3 and abs(y - yn) < 2e-3, (x - xn, y - yn)


def test_omsimulator_plant_as_model_exchange_in_an_sc_system_with_cvode(tmp_path):
    code = f"""
from OMSimulator import Capi as oms
oms.newModel("me")
assert oms.addSystem("me.root", 2).value == 0            # oms_system_sc: Model Exchange FMUs and a solver
assert oms.addSubModel("me.root.plant", {str(DIST / "GyroscopePlant.fmu")!r}).value == 0
assert oms.setSolver("me.root", 3).value == 0            # CVode
assert oms.setTolerance("me.root", 1e-10).value == 0
oms.setStopTime("me", 2.0)
oms.setResultFile("me", "")
assert oms.instantiate("me").value == 0
for name, value in (("x0", 0.0), ("y0", 0.0), ("u_x", 1.0), ("Omega_z", 0.1)):
    assert oms.setReal("me.root.plant." + name, value).value == 0
assert oms.initialize("me").value == 0
assert oms.simulate("me").value == 0
print("end", oms.getReal("me.root.plant.x")[0], oms.getReal("me.root.plant.y")[0])
oms.terminate("me")
oms.delete("me")
"""
    out = run_python(code, tmp_path)
    x, y = [float(v) for v in [line for line in out.splitlines() if line.startswith("end ")][-1].split()[1:]]
    A, B = plant_matrices(0.1)
    M = np.zeros((6, 6))
    M[:4, :4], M[:4, 4:] = A, B
    z = (expm(2.0 * M) @ np.array([0, 0, 0, 0, 1.0, 0]))[:4]
    assert abs(x - z[0]) < 1e-9 and abs(y - z[1]) < 1e-9, (x - z[0], y - z[1])
