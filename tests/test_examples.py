"""The scripts of examples/ as a user runs them (from another folder, with the project's venv), each
checked against an independent computation: the plant's exact solution, or the native master."""

import csv
import io
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import expm

from conftest import ROOT, catalog, plant_matrices

EXAMPLES = ROOT / "examples"
MASTER = ROOT / "target" / "release" / "cosim-master"


OMSIMULATOR = ROOT.parent / "shared" / "tools" / "omsimulator"


def run_example(name, tmp_path, env=None):
    done = subprocess.run([sys.executable, str(EXAMPLES / name)], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    assert list(tmp_path.iterdir()) == [], "an example leaves nothing in the folder it runs from"
    return done.stdout


def native(*arguments):
    """The native master's trace (CSV on standard output) as columns."""
    text = subprocess.run([str(MASTER), *arguments], capture_output=True, text=True, check=True).stdout
    rows = list(csv.reader(io.StringIO(text)))
    return {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}


def late_rms(trace):
    late = trace["time"] >= 0.5
    return np.sqrt(np.mean(trace["e_x"][late] ** 2 + trace["e_y"][late] ** 2))


def test_every_example_is_tested_and_named_in_the_readme():
    readme = (ROOT / "README.md").read_text()
    source = (ROOT / "tests" / "test_examples.py").read_text()
    for example in sorted(EXAMPLES.glob("*.py")):
        assert f"examples/{example.name}" in readme, example.name
        assert f'"{example.name}"' in source, f"{example.name} has no test"


def test_validate_fmus(tmp_path):
    out = run_example("validate_fmus.py", tmp_path)
    valid = re.findall(r"^(\w+)\.fmu: FMI 2\.0 [A-Z+]+, \d+ variables, valid$", out, re.M)
    assert sorted(valid) == sorted(catalog())


def test_plant_alone_against_the_exact_solution(tmp_path):
    out = run_example("plant_alone.py", tmp_path)
    x, y = (float(v) for v in re.search(r"t = 2\.000: x = (\S+), y = (\S+) ", out).groups())
    A, B = plant_matrices(0.1)
    # z' = A z + B u with u = [1, 0] held and z(0) = 0: the augmented exponential gives z(2) exactly.
    M = np.zeros((6, 6))
    M[:4, :4], M[:4, 4:] = A, B
    z = (expm(2.0 * M) @ np.array([0, 0, 0, 0, 1.0, 0]))[:4]
    assert (x, y) == pytest.approx((z[0], z[1]), abs=1e-6)
    assert abs(y) > 1e-4, "the Coriolis coupling moves y"


def test_closed_loop_own_gains_against_the_native_master(tmp_path):
    out = run_example("closed_loop_own_gains.py", tmp_path)
    rms = float(re.search(r"RMS tracking error over \[0\.5, 1\]: (\S+);", out).group(1))
    trace = native("--ssp", str(ROOT / "dist" / "GyroscopeLoop.ssp"), "--parameter-set", "fosmc_stc",
                   "--parameter-set", "disturbance", "--set", "controller.alpha=0.05", "--set", "controller.beta=10",
                   "--set", "controller.gamma=2000", "--stop", "1")
    assert rms == pytest.approx(late_rms(trace), rel=1e-3)


def test_controller_with_your_plant_against_the_native_master(tmp_path):
    out = run_example("controller_with_your_plant.py", tmp_path)
    found = re.search(r"^(\d+) connections from the SSP; at t = 0\.5: e_x = (\S+), e_y = (\S+)$", out, re.M)
    assert int(found.group(1)) == 6, "x, y, v_x, v_y to the controller, u_x, u_y back"
    # The same loop from the SSP: its excitation gives the plant's own defaults (Omega_z = 0.1, E = 0).
    trace = native("--ssp", str(ROOT / "dist" / "GyroscopeLoop.ssp"), "--parameter-set", "alternative_gains",
                   "--set", f"plant.k_xx={63.955 * 1.05!r}", "--set", f"plant.k_yy={95.92 * 1.05!r}", "--stop", "0.5")
    assert float(found.group(2)) == pytest.approx(trace["e_x"][-1], rel=1e-5)
    assert float(found.group(3)) == pytest.approx(trace["e_y"][-1], rel=1e-5)


def test_parameter_study_against_the_native_master(tmp_path):
    out = run_example("parameter_study.py", tmp_path)
    rows = re.findall(r"^(\S+)\s+(\S+)\s+(\S+)$", out, re.M)
    assert [float(k) for k, _, _ in rows] == [1.0, 5.0, 20.0, 50.0]
    for k_s, rms, u in rows:
        trace = native("--ssp", str(ROOT / "dist" / "GyroscopeLoop.ssp"), "--parameter-set", "fosmc_stc",
                       "--parameter-set", "alternative_gains", "--set", f"controller.K_s={float(k_s)!r}",
                       "--stop", "1")
        assert float(rms) == pytest.approx(late_rms(trace), rel=1e-3)
        assert float(u) == pytest.approx(max(np.max(np.abs(trace["u_x"])), np.max(np.abs(trace["u_y"]))), rel=1e-3)
    assert len({rms for _, rms, _ in rows}) == 4, "K_s reaches the law"


def test_omsimulator_ssp_against_the_native_master(tmp_path):
    if not (OMSIMULATOR / "OMSimulator").exists():
        pytest.fail(f"OMSimulator is not at {OMSIMULATOR}: the example needs ../shared/tools/omsimulator (linux64)")
    out = run_example("omsimulator_ssp.py", tmp_path, env=dict(os.environ, PYTHONPATH=str(OMSIMULATOR)))
    x, y = (float(v) for v in re.search(r"OMSimulator, t = 1: x = (\S+), y = (\S+)$", out, re.M).groups())
    trace = native("--ssp", str(ROOT / "dist" / "GyroscopeLoop.ssp"), "--stop", "1")
    # Printed to 9 decimals; OMSimulator's stepping and memory design differ by 6.6e-10 (test_omsimulator.py).
    assert abs(x - trace["x"][-1]) < 2e-9 and abs(y - trace["y"][-1]) < 2e-9
